"""The FMU layer of trailarm (imports nothing itself: the FMU build bundles this package's __init__ into each FMU).

* :mod:`.layer` -- :class:`~trailarm.fmus.layer.TrailarmSlave`, the pythonfmu base every face derives from;
* :mod:`.faces` -- one face per FMU (QuarterCar, Vehicle, VehicleExudyn, AlqController);
* :mod:`.envelope`, :mod:`.exit_guard` -- the plant envelope watch and the pythonfmu 0.7.0 exit-path fix;
* :mod:`.build` -- ``build_project_fmus`` / ``build_face_fmu`` / ``build_fmu`` (validated FMUs);
  :mod:`.native_build` -- the native (C) controller FMU.
"""
