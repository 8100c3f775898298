"""Plant models of the trailing-arm vehicle (plain Python/numpy, no FMI).

* :mod:`.quarter_car` -- nonlinear trailing-arm quarter car with hydropneumatic strut (plant-spec §2);
* :mod:`.vehicle` -- the 9-DOF six-wheel vehicle (plant-spec §3);
* :mod:`.elements`, :mod:`.geometry`, :mod:`.params`, :mod:`.vehicle_params` -- force elements, arm kinematics and
  the validated default parameter sets (plant-spec §2.1, §2.2, §4.2);
* :mod:`.realism` -- sensor, actuator and plant-variation models (issue 10);
* :mod:`.roads` -- the paper's road inputs (eqs. 11-13) and ISO 8608 random roads;
* :mod:`.exudyn_vehicle` -- the same vehicle in the Exudyn engine (optional dependency; import it from there: it is
  not re-exported here, so the models that do not need it are bundled into the FMUs without it).

Modules use relative imports only: the FMU build copies this package under another name into each FMU.

Example::

    from trailarm.plant import QuarterCar, QuarterCarParams, make_road

    car = QuarterCar(QuarterCarParams(), road=make_road("bump", h=0.04))
"""

from ..constants import ARM_CORNERS, CORNERS
from .elements import StrutVolumeError
from .params import ArmParams, QuarterCarParams, StrutDesign, StrutParams, TyreParams
from .quarter_car import QuarterCar, linearize, static_equilibrium, transfer_function
from .realism import Realism
from .roads import V_REF, BumpRoad, FlatRoad, ISO8608Road, RampRoad, Road, SineRoad, axle_delays, make_road
from .vehicle import Vehicle
from .vehicle_params import RearCornerParams, VehicleDesign, VehicleParams, design_vehicle

__all__ = [
    "ARM_CORNERS", "CORNERS", "V_REF",
    "QuarterCar", "Vehicle",
    "ArmParams", "QuarterCarParams", "StrutDesign", "StrutParams", "TyreParams",
    "RearCornerParams", "VehicleDesign", "VehicleParams", "design_vehicle",
    "Realism", "StrutVolumeError",
    "Road", "BumpRoad", "FlatRoad", "ISO8608Road", "RampRoad", "SineRoad", "axle_delays", "make_road",
    "linearize", "static_equilibrium", "transfer_function",
]
