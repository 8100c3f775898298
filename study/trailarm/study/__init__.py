"""The trailarm application on top of the generic master (:mod:`trailarm.cosim`).

* :mod:`trailarm.study.cases` -- the paper's road cases, actuators and ride signals;
* :mod:`trailarm.study.ride` -- ISO 2631-1 frequency weightings and ride metrics;
* :mod:`trailarm.study.project` -- the project build: FMUs, SSP packages with computed controller parameters;
* :mod:`trailarm.study.inprocess` -- the same closed loops without FMI (reference for bitwise tests);
* :mod:`trailarm.study.report`, :mod:`trailarm.study.plots` -- the ride report and its figures;
* :mod:`trailarm.study.cli` -- the ``trailarm`` command.

Depends on the master, the plant, the controller and the FMU build; nothing depends on it.
"""
