"""The FMU faces: one thin :class:`~trailarm.fmus.layer.TrailarmSlave` per FMU over a plain-Python model.

* :mod:`.quarter_car` -- ``QuarterCar.fmu`` over ``trailarm.plant.quarter_car.QuarterCar``;
* :mod:`.vehicle` -- ``Vehicle.fmu`` over ``trailarm.plant.vehicle.Vehicle``;
* :mod:`.vehicle_exudyn` -- ``VehicleExudyn.fmu`` over ``trailarm.plant.exudyn_vehicle.ExudynVehicle``;
* :mod:`.alq_controller` -- ``AlqController.fmu`` over ``trailarm.controller.channel.AlqChannel``;
* :mod:`.six_wheel` (what the two vehicle faces share) and :mod:`.plant_vars` (the plant variable tables).

Each face class is named after its FMU's model identifier. Faces import only relatively: ``trailarm.fmus.build``
copies each face with the modules it reaches into a bundle ``<Name>_impl`` that mirrors the package, and generates
the script pythonfmu packs. This package imports nothing itself, so a bundle holds only what its face needs.
"""
