"""The project's build: FMUs into ``build/fmus/``, SSP packages into ``build/ssp/`` (what ``trailarm build`` runs).

SSP sources live in ``ssp/<system>/`` (``SystemStructure.ssd`` + ``resources/*.ssv``). The build packs each with the
FMUs it references and appends to the controller parameter sets the values that must be *computed*, never typed:
the initial plant model ``theta0_*`` of each ALQ channel, from the linearised quarter car of that corner
(plant-spec §2.5, :func:`controller.design.theta0_from_quarter_car`). The packed ``.ssv`` says which entries were
computed. Packages are written atomically (temporary file, then rename).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lxml import etree

from trailarm.cosim.ssp import SSD_NS, SSV_NS
from trailarm.study.errors import MissingInputError, UsageError
from trailarm.study.paths import SSP_SOURCES


def corner_quarter_car(wheel_load: float):
    """The quarter car of a vehicle corner with static wheel load ``wheel_load`` [N] (default vehicle geometry).

    The body share is what makes the static tyre load equal the corner's load: ``M_q = F/g - m_arm - m_w``.
    """
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.vehicle_params import VehicleParams

    vp = VehicleParams()
    m_q = wheel_load / vp.g - vp.arm.m_arm - vp.arm.m_w
    return QuarterCarParams(M_q=m_q, arm=vp.arm, strut=vp.strut, tyre=vp.tyre, g=vp.g)


def channel_model(qc_params) -> dict[str, float]:
    """``theta0_b0, theta0_a1, theta0_a0`` of an ALQ channel for the given quarter car (plant linearisation)."""
    from trailarm.controller.design import theta0_from_quarter_car

    theta = theta0_from_quarter_car(qc_params)
    return {"theta0_b0": float(theta[0]), "theta0_a1": float(theta[1]), "theta0_a0": float(theta[2])}


@dataclass(frozen=True)
class DerivedSystem:
    """An SSP system built from another system's ``SystemStructure.ssd`` with some FMUs swapped (one source).

    Everything else -- connectors, connections, parameter bindings, the default experiment, the parameter sets
    ``ssp/<base>/resources`` and the computed values -- is the base system's, so the two cannot drift apart.
    """

    base: str
    fmus: dict[str, str]  # FMU file name in the base system -> FMU file name in the derived system
    name: str  # SSD / system name
    description: str  # system description


#: SSP systems derived from another one (``build/ssp/<key>.ssp``); they have no folder under ``ssp/``
DERIVED_SYSTEMS: dict[str, DerivedSystem] = {
    "vehicle_native": DerivedSystem(
        base="vehicle", fmus={"AlqController.fmu": "AlqControllerNative.fmu"}, name="VehicleAlqNative",
        description="9-DOF 6x6 vehicle (vehicle) and four native adaptive LQ channels (ctrl_FL, ctrl_FR, ctrl_ML, "
                    "ctrl_MR)"),
    # no Python at all (issue 19): the native plant and the native controller
    "quarter_car_all_native": DerivedSystem(
        base="quarter_car", fmus={"QuarterCar.fmu": "QuarterCarNative.fmu",
                                  "AlqController.fmu": "AlqControllerNative.fmu"},
        name="QuarterCarAlqAllNative",
        description="trailing-arm quarter car (QuarterCarNative) and a native adaptive LQ channel: no Python needed"),
    "vehicle_all_native": DerivedSystem(
        base="vehicle", fmus={"Vehicle.fmu": "VehicleNative.fmu", "AlqController.fmu": "AlqControllerNative.fmu"},
        name="VehicleAlqAllNative",
        description="9-DOF 6x6 vehicle (VehicleNative) and four native adaptive LQ channels (ctrl_FL, ctrl_FR, "
                    "ctrl_ML, ctrl_MR): no Python needed"),
    # the swap (issue 14): the same system with the plant rebuilt in Exudyn; its theta0 come from OUR plant
    "vehicle_exudyn": DerivedSystem(
        base="vehicle", fmus={"Vehicle.fmu": "VehicleExudyn.fmu"}, name="VehicleExudynAlq",
        description="the 6x6 vehicle rebuilt in the Exudyn multibody engine (vehicle, VehicleExudyn.fmu) and four "
                    "adaptive LQ channels (ctrl_FL, ctrl_FR, ctrl_ML, ctrl_MR) as tuned on our plant"),
}


def computed_parameters() -> dict[str, dict[str, dict[str, float]]]:
    """system folder -> packed .ssv name -> computed parameter values."""
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.vehicle_params import VehicleParams, static_wheel_loads

    front, mid, _rear = static_wheel_loads(VehicleParams())
    return {
        "quarter_car": {"controller.ssv": channel_model(QuarterCarParams())},
        "vehicle": {
            "controller_front.ssv": channel_model(corner_quarter_car(front)),
            "controller_mid.ssv": channel_model(corner_quarter_car(mid)),
        },
    }


def merge_ssv(source: Path, extra: dict[str, float], note: str) -> bytes:
    """The source ``.ssv`` with ``extra`` Real parameters appended (replacing same-named entries) and a note."""
    tree = etree.parse(str(source))
    root = tree.getroot()
    params = root.find(f"{{{SSV_NS}}}Parameters")
    if params is None:
        raise UsageError(f"{source}: no ssv:Parameters element")
    for p in list(params):
        if p.get("name") in extra:
            params.remove(p)
    params.append(etree.Comment(f" computed by trailarm build: {note} "))
    for name, value in extra.items():
        p = etree.SubElement(params, f"{{{SSV_NS}}}Parameter", name=name)
        etree.SubElement(p, f"{{{SSV_NS}}}Real", value=repr(float(value)))
    return etree.tostring(tree, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def derived_ssd(name: str) -> bytes:
    """The ``SystemStructure.ssd`` of the derived system ``name`` (:data:`DERIVED_SYSTEMS`): the base system's SSD
    with the FMU sources swapped and the system renamed, nothing else changed."""
    d = DERIVED_SYSTEMS[name]
    tree = etree.parse(str(SSP_SOURCES / d.base / "SystemStructure.ssd"))
    root = tree.getroot()
    swapped = 0
    for comp in root.iter(f"{{{SSD_NS}}}Component"):
        src = comp.get("source", "")
        fmu = src.rsplit("/", 1)[-1]
        if fmu in d.fmus:
            comp.set("source", src[: len(src) - len(fmu)] + d.fmus[fmu])
            swapped += 1
    if not swapped:
        raise UsageError(f"SSP {name}: ssp/{d.base}/SystemStructure.ssd has no component with source "
                         f"{sorted(d.fmus)}; update study/project.py DERIVED_SYSTEMS")
    root.set("name", d.name)
    system = root.find(f"{{{SSD_NS}}}System")
    system.set("name", d.name)
    system.set("description", d.description)
    swaps = ", ".join(f"{a} -> {b}" for a, b in d.fmus.items())
    note = (f" {d.description}. Derived by `trailarm build` (study/project.py DERIVED_SYSTEMS) from "
            f"ssp/{d.base}/SystemStructure.ssd with {swaps}; everything else (connections, parameter sets "
            f"ssp/{d.base}/resources, default experiment) is that system's. Edit the base system, not this file. ")
    for node in list(root.itersiblings(preceding=True)):
        if node.tag is etree.Comment:
            node.text = note
            break
    else:
        root.addprevious(etree.Comment(note))
    return etree.tostring(tree, xml_declaration=True, encoding="UTF-8").replace(b"--><ssd:", b"-->\n<ssd:") + b"\n"


def build_ssp(name: str, fmu_dir: Path, out_dir: Path) -> Path:
    """Pack ``ssp/<name>/`` (or the derived system ``name``) with its FMUs and computed parameters into
    ``out_dir/<name>.ssp``."""
    from trailarm.cosim.ssp import load_system, write_ssp

    if name in DERIVED_SYSTEMS:
        ssd = derived_ssd(name)
        shared = DERIVED_SYSTEMS[name].base
    else:
        ssd = (SSP_SOURCES / name / "SystemStructure.ssd").read_bytes()
        shared = name
    root = etree.fromstring(ssd)
    resources: dict[str, Path | bytes] = {}
    for comp in root.iter(f"{{{SSD_NS}}}Component"):
        source = comp.get("source")
        fmu = fmu_dir / Path(source).name
        if not fmu.is_file():
            raise MissingInputError(f"SSP {name}: component {comp.get('name')!r} needs {fmu}; build the FMUs first "
                                    f"(trailarm build)")
        resources[source] = fmu
    computed = computed_parameters().get(shared, {})
    for ssv in sorted((SSP_SOURCES / shared / "resources").glob("*.ssv")):
        arc = f"resources/{ssv.name}"
        if ssv.name in computed:
            resources[arc] = merge_ssv(ssv, computed[ssv.name], "initial plant model theta0 from the plant "
                                       "linearisation (plant-spec 2.5, controller/design.py)")
        else:
            resources[arc] = ssv
    out_dir.mkdir(parents=True, exist_ok=True)
    path = write_ssp(out_dir / f"{name}.ssp", ssd, resources)
    load_system(path)  # full validation against the packed FMUs
    return path


def build_all(build_dir: Path, fmus_only: bool = False, names: list[str] | None = None, log=print) -> None:
    """Build and validate the FMUs and (unless ``fmus_only``) every SSP of ``ssp/``."""
    from trailarm.fmus.build import build_project_fmus

    build_dir = Path(build_dir)
    build_project_fmus(build_dir / "fmus", names, log=log)
    from trailarm.cosim.native_step import compile_library  # the master's C step (issue 19; optional at run time)

    log(f"compiled {compile_library(build_dir / 'lib')}")
    if fmus_only:
        return
    names = sorted(p.name for p in SSP_SOURCES.iterdir() if (p / "SystemStructure.ssd").is_file())
    for name in [*names, *DERIVED_SYSTEMS]:
        path = build_ssp(name, build_dir / "fmus", build_dir / "ssp")
        log(f"packed and validated {path}")
    from trailarm.study.testsystems import build_test_systems

    build_test_systems(build_dir / "fmus", build_dir / "ssp", log=log)  # master test systems (issue 20)


__all__ = ["DERIVED_SYSTEMS", "DerivedSystem", "build_all", "build_ssp", "channel_model",
           "computed_parameters",
           "corner_quarter_car", "derived_ssd", "merge_ssv"]
