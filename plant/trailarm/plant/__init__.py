"""Plant models of the trailing-arm vehicle (plain Python/numpy, no FMI).

* :mod:`.quarter_car` -- nonlinear trailing-arm quarter car with hydropneumatic strut (plant-spec §2);
* :mod:`.vehicle` -- the 9-DOF six-wheel vehicle (plant-spec §3);
* :mod:`.elements`, :mod:`.geometry`, :mod:`.params` -- force elements, arm kinematics and the
  validated default parameter set shared by both (plant-spec §2.1, §2.2, §4.2);
* :mod:`.roads` -- the paper's road inputs (eqs. 11-13) and ISO 8608 random roads.

Modules use relative imports only: the FMU build copies this package under another name into each FMU.
"""
