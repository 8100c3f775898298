"""The master's algorithms on test systems with a known answer (issue 20, docs/master-algorithms.md).

* the native test FMUs (TsMass, TsLoopGain): state save/restore gives the same bits, input derivatives interpolate;
* the two-mass oscillator cut at the coupling spring (force-displacement, displacement-displacement) against its
  exact solution: Jacobi and Gauss-Seidel converge at order 1, Jacobi with input extrapolation and the iterative
  algorithm (interpolated inputs) at order 2 (slopes +-0.2, from ``trailarm master-bench --quick``);
* the algebraic loop: ``iterative`` (Aitken) converges to <= 1e-10 RMS residual in <= 6 iterations per step on
  average and matches the closed form to <= 1e-8; a clear error when it does not converge and when an FMU cannot
  roll back;
* multirate: every component at the base step is bit for bit the built-in loops; a component at 5 ms equals that
  FMU stepped alone with 5 ms steps and held inputs, bit for bit;
* ``trailarm reference`` / ``compare``: Gauss-Seidel at 1 ms equals the in-process reference bit for bit on the
  quarter car and the vehicle; compare's metrics on a hand-made case; bad input.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from tests.isolated import BUILD_SSP, REPO
from trailarm.cosim.master import Master, simulate
from trailarm.cosim.recorder import Recorder, Results
from trailarm.cosim.ssp import SspError


# ---------------------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def ts_fmus() -> dict[str, Path]:
    """TsMass, TsLoopGain and TsMassNoRollback built once per source version into a temp folder."""
    from trailarm.fmus import testsys_build

    digest = hashlib.sha256()
    for path in (testsys_build.SOURCE, testsys_build.VARS, Path(testsys_build.__file__)):
        digest.update(path.read_bytes())
    out = Path(tempfile.gettempdir()) / f"trailarm-ts-fmus-{os.getuid()}-{digest.hexdigest()[:16]}"
    names = {"TsMass": "TsMass", "TsLoopGain": "TsLoopGain", "TsMassNoRollback": "TsMassNoRollback"}
    if not all((out / f"{n}.fmu").is_file() for n in names):
        stage = Path(tempfile.mkdtemp(prefix="trailarm-ts-build-"))
        testsys_build.build_test_fmus(stage)
        testsys_build.build_test_fmu("TsMass", stage, rollback=False)
        try:
            stage.rename(out)
        except OSError:
            shutil.rmtree(stage, ignore_errors=True)
    return {n: out / f"{n}.fmu" for n in names}


@pytest.fixture(scope="session")
def ts_ssps(ts_fmus, tmp_path_factory) -> dict[str, Path]:
    from trailarm.study.testsystems import NAMES, write_test_ssp

    d = tmp_path_factory.mktemp("ts_ssp")
    return {n: write_test_ssp(n, ts_fmus, d / f"{n}.ssp") for n in NAMES}


@pytest.fixture(scope="session")
def quick_bench(tmp_path_factory):
    from trailarm.study.cli import main

    out = tmp_path_factory.mktemp("master_bench")
    rc = main(["master-bench", "--quick", "--out", str(out), "--libcosim", "off"])
    return rc, out, json.loads((out / "master_bench.json").read_text())


# ---------------------------------------------------------------------------------------------- the FMUs
def _slave(path: Path, tmp: Path, name: str = "s"):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp / name)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def test_fmu_state_restore_repeats_the_step_bit_for_bit_and_derivatives_interpolate(ts_fmus, tmp_path):
    slave, vr = _slave(ts_fmus["TsMass"], tmp_path)
    try:
        slave.setupExperiment(startTime=0.0)
        slave.setReal([vr["k"], vr["x0"], vr["kc"]], [4.0, 0.1, 10.0])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        state = slave.getFMUstate()
        slave.setReal([vr["x_in"]], [0.01])
        slave.setRealInputDerivatives([vr["x_in"]], [1], [0.5])
        slave.doStep(0.0, 0.01)
        first = slave.getReal([vr["x"], vr["v"], vr["F"], vr["x_in"]])
        assert first[3] == 0.01 + 0.5 * 0.01  # the input holds its interpolated end value after the step
        slave.setFMUstate(state)
        from fmpy.fmi1 import FMICallException

        with pytest.raises(FMICallException):  # the FMU's time was restored: the step at t=0.01 must be refused now
            slave.doStep(0.01, 0.01)
        slave.setFMUstate(state)
        slave.setReal([vr["x_in"]], [0.01])
        slave.setRealInputDerivatives([vr["x_in"]], [1], [0.5])
        slave.doStep(0.0, 0.01)
        assert slave.getReal([vr["x"], vr["v"], vr["F"], vr["x_in"]]) == first
        slave.setFMUstate(state)
        slave.setReal([vr["x_in"]], [0.01])
        slave.doStep(0.0, 0.01)  # held input: a different trajectory
        assert slave.getReal([vr["x"], vr["v"]]) != first[:2]
        slave.freeFMUstate(state)
    finally:
        slave.terminate()
        slave.freeInstance()


# ---------------------------------------------------------------------------------------------- convergence order
def test_master_bench_quick_observed_orders_match_theory_on_the_oscillators(quick_bench):
    rc, out, summary = quick_bench
    assert rc == 0, summary["checks"]
    assert (out / "master_bench.csv").is_file() and (out / "master_bench.png").stat().st_size > 10_000
    checks = {(c["system"], c["algorithm"]): c for c in summary["checks"]}
    theory = {"jacobi": 1.0, "gauss-seidel": 1.0, "jacobi-extrapolated": 2.0, "iterative": 2.0}
    for system in ("twomass_fd", "twomass_dd"):
        for algo, order in theory.items():
            observed = checks[(system, algo)]["observed"]
            assert abs(observed - order) <= 0.2, (system, algo, observed)
    rows = [r for r in summary["rows"] if r["system"] == "twomass_fd" and r["step"] == 0.01]
    err = {r["algorithm"]: r["error"] for r in rows}
    assert err["iterative"] < err["jacobi-extrapolated"] < err["gauss-seidel"] < err["jacobi"]
    loop_it = [r for r in summary["rows"] if r["system"] == "algebraic_loop" and r["algorithm"] == "iterative"]
    assert all(r["error"] < 1e-8 for r in loop_it)


# ---------------------------------------------------------------------------------------------- algebraic loop
def test_iterative_solves_the_algebraic_loop(ts_ssps):
    from trailarm.study.testsystems import exact_loop

    messages = []
    res = simulate(ts_ssps["algebraic_loop"], algorithm="iterative", step_size=0.01, stop_time=2.0,
                   algorithm_options={"relaxation": "aitken", "rtol": 0.0, "atol": 1e-10}, log=messages.append)
    assert res.status == "completed", res.error
    stats = res.meta["algorithm_stats"]
    assert res.meta["algebraic_loops"]  # it is one
    assert stats["residual_max"] <= 1e-10
    assert stats["iterations_mean"] <= 6, stats
    ref = exact_loop(res.time)
    for name in ("g1.y", "g2.y"):
        assert np.max(np.abs(res[name] - ref[name])) <= 1e-8, name
    assert np.ptp(ref["g1.y"]) > 1.0  # a real signal
    # the built-in Gauss-Seidel sees one step of delay on the loop: far from the solution
    gs = simulate(ts_ssps["algebraic_loop"], algorithm="gauss-seidel", step_size=0.01, stop_time=2.0)
    assert np.max(np.abs(gs["g1.y"] - ref["g1.y"])) > 1e-3
    # rollback book-keeping: every iteration but the first of a step rolled every FMU back
    assert stats["do_steps"] == 2 * stats["iterations"]
    assert stats["rollbacks"] == stats["iterations"] - stats["steps"] > 0


def test_iterative_that_does_not_converge_stops_with_a_clear_error(ts_ssps):
    res = simulate(ts_ssps["algebraic_loop"], algorithm="iterative", step_size=0.01, stop_time=0.1,
                   algorithm_options={"relaxation": "none", "max_iterations": 3})
    assert res.status == "stopped"
    assert "did not converge in 3 iterations" in res.error and "--relaxation aitken" in res.error
    assert "t=0.0 s" in res.error


def test_iterative_refuses_an_fmu_that_cannot_roll_back(ts_fmus, tmp_path):
    from trailarm.study.cli import main
    from trailarm.study.testsystems import write_test_ssp

    fmus = {"TsMass": ts_fmus["TsMassNoRollback"], "TsLoopGain": ts_fmus["TsLoopGain"]}
    path = write_test_ssp("twomass_dd", fmus, tmp_path / "norollback.ssp")
    with pytest.raises(SspError, match=r"component 'body1' .*canGetAndSetFMUstate=\"false\""):
        Master(path, algorithm="iterative")
    assert simulate(path, algorithm="jacobi", stop_time=0.1).status == "completed"  # fine without rollback
    assert main(["simulate", str(path), "--algorithm", "iterative", "--stop-time", "0.1", "--quiet"]) == 2
    assert main(["simulate", str(path), "--algorithm", "jacobi", "--rtol", "1e-6", "--quiet"]) == 2


@pytest.mark.parametrize("options,match", [({"rtol": -1.0}, "--rtol"), ({"relaxation": "newton"}, "relaxation"),
                                           ({"max_iterations": 0}, "--max-iterations"),
                                           ({"rtol": 0.0, "atol": 0.0}, "never converge")])
def test_iterative_option_errors(ts_ssps, options, match):
    with pytest.raises(SspError, match=match):
        Master(ts_ssps["twomass_fd"], algorithm="iterative", algorithm_options=options)


# ---------------------------------------------------------------------------------------------- multirate
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_multirate_with_every_component_at_the_base_step_is_bit_for_bit_the_built_in_loop(ts_ssps, algorithm):
    names = ["body1.x", "body1.v", "body2.x", "body2.F", "body2.x_in"]
    base = simulate(ts_ssps["twomass_fd"], algorithm=algorithm, stop_time=1.0, observers=[Recorder(names)])
    multi = simulate(ts_ssps["twomass_fd"], algorithm=algorithm, stop_time=1.0, observers=[Recorder(names)],
                     algorithm_options={"component_steps": {"body1": 0.001, "body2": 0.001}})
    assert multi.meta["algorithm_stats"]["algorithm"] == f"multirate {algorithm}"
    for n in names:
        np.testing.assert_array_equal(multi[n], base[n], err_msg=n)


def test_a_component_at_5_ms_equals_the_fmu_stepped_alone_with_held_inputs(ts_ssps, ts_fmus, tmp_path):
    from trailarm.study.testsystems import OSCILLATOR

    names = ["body2.x", "body2.v", "body2.F", "body2.x_in", "body2.v_in", "body1.x"]
    res = simulate(ts_ssps["twomass_fd"], algorithm="gauss-seidel", stop_time=0.5, observers=[Recorder(names)],
                   algorithm_options={"component_steps": {"body2": 0.005}})
    assert res.status == "completed"
    # body2's inputs: those transferred at its step starts n = 5k (in the bus from sample 5k+1 on)
    x_in, v_in = res["body2.x_in"][1::5], res["body2.v_in"][1::5]
    np.testing.assert_array_equal(res["body2.x_in"][1:].reshape(-1, 5), np.repeat(x_in, 5).reshape(-1, 5))
    slave, vr = _slave(ts_fmus["TsMass"], tmp_path, "alone")
    try:
        slave.setupExperiment(startTime=0.0)
        slave.setReal([vr["m"], vr["kc"], vr["dc"]], [OSCILLATOR["m2"], OSCILLATOR["kc"], OSCILLATOR["dc"]])
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        alone = []
        for k in range(len(x_in)):
            slave.setReal([vr["x_in"], vr["v_in"]], [x_in[k], v_in[k]])
            slave.doStep(k * 0.005, 0.005)
            alone.append(slave.getReal([vr["x"], vr["v"], vr["F"]]))
    finally:
        slave.terminate()
        slave.freeInstance()
    alone = np.array(alone)
    for j, n in enumerate(("body2.x", "body2.v", "body2.F")):
        np.testing.assert_array_equal(res[n][5::5], alone[:, j], err_msg=n)
        np.testing.assert_array_equal(res[n][1:5], np.full(4, res[n][0]), err_msg=n)  # held: never the future
    assert np.ptp(res["body1.x"]) > 0.05


def test_multirate_and_extrapolation_errors(ts_ssps):
    with pytest.raises(SspError, match="integer multiple"):
        Master(ts_ssps["twomass_fd"], algorithm_options={"component_steps": {"body2": 0.0025}})
    with pytest.raises(SspError, match="no component 'nobody'"):
        Master(ts_ssps["twomass_fd"], algorithm_options={"component_steps": {"nobody": 0.005}})
    with pytest.raises(SspError, match="--algorithm jacobi"):
        Master(ts_ssps["twomass_fd"], algorithm="gauss-seidel", algorithm_options={"extrapolate": True})
    with pytest.raises(SspError, match="not available with --algorithm iterative"):
        Master(ts_ssps["twomass_fd"], algorithm="iterative", algorithm_options={"component_steps": {"body2": 0.005}})


# ---------------------------------------------------------------------------------------------- reference, compare
def _cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    """The CLI in a fresh process (pythonfmu FMUs are loaded: one interpreter per run, fmi-notes §1.3)."""
    return subprocess.run([sys.executable, "-m", "trailarm", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)


@pytest.mark.parametrize("name,signals", [
    ("quarter_car", ["plant.arm_angle", "plant.acc_body", "plant.tau_applied", "controller.tau_cmd"]),
    ("vehicle", ["vehicle.acc_heave", "vehicle.acc_driver", "vehicle.a_FL", "vehicle.tau_app_ML"])])
def test_gauss_seidel_at_1_ms_equals_the_reference_bit_for_bit(name, signals, tmp_path):
    ssp = BUILD_SSP / f"{name}.ssp"
    if not ssp.is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    ref, res = tmp_path / "ref.csv", tmp_path / "res.csv"
    p = _cli("reference", str(ssp), "--stop-time", "1.0", "--output", str(ref))
    assert p.returncode == 0, p.stderr
    assert json.loads(Path(f"{ref}.json").read_text())["reference"]["method"] == "in-process"
    p = _cli("simulate", str(ssp), "--stop-time", "1.0", "--algorithm", "gauss-seidel", "--quiet", "--record",
             *signals, "--output", str(res))
    assert p.returncode == 0, p.stderr
    p = _cli("compare", str(res), str(ref), "--tol", "0", "--json", str(tmp_path / "cmp.json"))
    assert p.returncode == 0, p.stdout + p.stderr
    report = json.loads((tmp_path / "cmp.json").read_text())
    assert set(report["signals"]) == set(signals)
    assert all(s["bitwise_equal"] and s["max"] == 0.0 for s in report["signals"].values())
    # the multirate loop with the plant at the base step: the same bits (the multirate target)
    plant = "plant" if name == "quarter_car" else "vehicle"
    p = _cli("simulate", str(ssp), "--stop-time", "1.0", "--component-step", f"{plant}=0.001", "--quiet",
             "--record", *signals, "--output", str(res))
    assert p.returncode == 0, p.stderr
    assert json.loads(Path(f"{res}.json").read_text())["algorithm_stats"]["algorithm"] == "multirate gauss-seidel"
    assert _cli("compare", str(res), str(ref), "--tol", "0").returncode == 0
    # Jacobi (one step of delay per coupling) is measurably off the reference, and --tol says so
    p = _cli("simulate", str(ssp), "--stop-time", "1.0", "--algorithm", "jacobi", "--quiet", "--record", *signals,
             "--output", str(res))
    assert p.returncode == 0, p.stderr
    p = _cli("compare", str(res), str(ref), "--tol", "1e-9")
    assert p.returncode == 1 and "OVER" in p.stderr


def test_compare_metrics_on_a_hand_made_case(tmp_path):
    from trailarm.study.cli import main

    t = np.arange(0, 1.001, 0.1)
    ref = Results(t, {"a.y": np.sin(t), "a.z": np.zeros_like(t)}, {}, {}, types={"a.y": "Real", "a.z": "Real"})
    e = np.zeros_like(t)
    e[7] = 0.02
    res = Results(t, {"a.y": np.sin(t) + e, "a.z": np.zeros_like(t)}, {}, {}, types={"a.y": "Real", "a.z": "Real"})
    ref.to_csv(tmp_path / "ref.csv")
    res.to_csv(tmp_path / "res.csv")
    out = tmp_path / "cmp.json"
    assert main(["compare", str(tmp_path / "res.csv"), str(tmp_path / "ref.csv"), "--json", str(out)]) == 0
    rep = json.loads(out.read_text())["signals"]
    rng = np.sin(1.0) - np.sin(0.0)
    assert rep["a.y"]["max"] == pytest.approx(0.02) and rep["a.y"]["t_max"] == pytest.approx(0.7)
    assert rep["a.y"]["nmax"] == pytest.approx(0.02 / rng)
    assert rep["a.y"]["rms"] == pytest.approx(0.02 / np.sqrt(len(t)))
    assert rep["a.z"]["bitwise_equal"] and rep["a.z"]["max"] == 0.0
    assert main(["compare", str(tmp_path / "res.csv"), str(tmp_path / "ref.csv"), "--tol", "0.05"]) == 0
    assert main(["compare", str(tmp_path / "res.csv"), str(tmp_path / "ref.csv"), "--tol", "0.01"]) == 1
    assert main(["compare", str(tmp_path / "res.csv"), str(tmp_path / "nothere.csv")]) == 2
    assert main(["compare", str(tmp_path / "res.csv"), str(tmp_path / "ref.csv"), "--signals", "a.w"]) == 2


def test_reference_exact_and_iterative_agree_on_the_oscillator(ts_ssps, tmp_path):
    from trailarm.study.reference import make_reference

    exact_res, how = make_reference(ts_ssps["twomass_dd"], stop_time=1.0)
    assert how["method"] == "exact"
    it_res, how = make_reference(ts_ssps["twomass_dd"], stop_time=1.0, method="iterative", refine=4)
    assert how["method"] == "iterative" and how["fine_step"] == 0.00025
    assert np.array_equal(it_res.time, exact_res.time)
    err = max(np.max(np.abs(it_res[n] - exact_res[n])) for n in ("body1.x", "body2.x"))
    assert err < 1e-6, err  # second order at h = 0.25 ms: (h w)^2-ish, far below any master's coupling error
    with pytest.raises(ValueError, match="drop --param"):
        make_reference(ts_ssps["twomass_dd"], stop_time=1.0, method="exact", params={"body1.m": "2"})


def test_component_steps_from_the_ssd_annotation(ts_ssps, tmp_path):
    import zipfile

    from lxml import etree

    from trailarm.cosim.ssp import MASTER_ANNOTATION

    src = ts_ssps["twomass_fd"]
    with zipfile.ZipFile(src) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    root = etree.fromstring(members["SystemStructure.ssd"])
    ssd, ssc = "http://ssp-standard.org/SSP1/SystemStructureDescription", "http://ssp-standard.org/SSP1/SystemStructureCommon"
    de = root.find(f"{{{ssd}}}DefaultExperiment")
    anns = de.find(f"{{{ssd}}}Annotations")
    a = etree.SubElement(anns, f"{{{ssc}}}Annotation", type=MASTER_ANNOTATION)
    etree.SubElement(a, "{urn:trailarm:test}Master", componentSteps="body2=0.005")
    members["SystemStructure.ssd"] = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    path = tmp_path / "annotated.ssp"
    with zipfile.ZipFile(path, "w") as zf:
        for n, data in members.items():
            zf.writestr(n, data)
    names = ["body2.x", "body1.x"]
    from_ssd = simulate(path, stop_time=0.2, observers=[Recorder(names)])
    assert from_ssd.meta["algorithm_stats"]["component_steps"]["body2"] == pytest.approx(0.005)
    from_flag = simulate(src, stop_time=0.2, observers=[Recorder(names)],
                         algorithm_options={"component_steps": {"body2": 0.005}})
    for n in names:
        np.testing.assert_array_equal(from_ssd[n], from_flag[n])
    overridden = simulate(path, stop_time=0.2, observers=[Recorder(names)],
                          algorithm_options={"component_steps": {"body2": 0.001}})
    np.testing.assert_array_equal(overridden["body2.x"], simulate(src, stop_time=0.2,
                                                                  observers=[Recorder(names)])["body2.x"])


def test_cli_iterative_run_reference_and_compare_on_the_loop(ts_ssps, tmp_path):
    from trailarm.study.cli import main

    res, ref = tmp_path / "loop.csv", tmp_path / "ref.csv"
    assert main(["simulate", str(ts_ssps["algebraic_loop"]), "--algorithm", "iterative", "--relaxation", "aitken",
                 "--atol", "1e-12", "--rtol", "0", "--stop-time", "1", "--quiet", "--output", str(res)]) == 0
    side = json.loads(Path(f"{res}.json").read_text())
    assert side["algorithm"] == "iterative" and side["algorithm_stats"]["iterations_mean"] <= 6
    assert main(["reference", str(ts_ssps["algebraic_loop"]), "--stop-time", "1", "--output", str(ref)]) == 0
    assert json.loads(Path(f"{ref}.json").read_text())["reference"]["method"] == "exact"
    assert main(["compare", str(res), str(ref), "--tol", "1e-9"]) == 0
    gs = tmp_path / "gs.csv"
    assert main(["simulate", str(ts_ssps["algebraic_loop"]), "--stop-time", "1", "--quiet", "--output", str(gs)]) == 0
    assert main(["compare", str(gs), str(ref), "--tol", "1e-9"]) == 1
    assert main(["simulate", str(ts_ssps["algebraic_loop"]), "--component-step", "g1=0.0015", "--quiet"]) == 2


def test_iterative_with_held_inputs_is_the_implicit_hold_first_order(make_ssp):
    """FMUs without canInterpolateInputs (the pythonfmu Tst oscillator of test_master.py): held at the iterate, the
    coupling is first order; rollback through pythonfmu's state save/restore."""
    from tests.test_master import exact_oscillator

    path = make_ssp({"wall": "TstWallMass", "coupled": "TstCoupledMass"},
                    ["wall.x -> coupled.x1", "coupled.F -> wall.F"], stop_time=2.0, name="oscillator.ssp")
    errors = []
    for h in (0.02, 0.01, 0.005):
        res = simulate(path, algorithm="iterative", step_size=h, params={"wall.step": h, "coupled.step": h},
                       observers=[Recorder(["wall.x"])], algorithm_options={"rtol": 1e-10, "atol": 1e-12})
        assert res.status == "completed", res.error
        assert res.meta["algorithm_stats"]["interpolated_inputs"] == []
        assert res.meta["algorithm_stats"]["rollbacks"] > 0
        errors.append(np.max(np.abs(res["wall.x"] - exact_oscillator(res.time))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 1.0) <= 0.2), (errors, orders)


def test_the_ssd_annotation_selects_the_iterative_algorithm(make_ssp):
    from trailarm.cosim.ssp import ParameterBinding, ParameterValue, load_system

    path = make_ssp({"g1": "TstGain", "g2": "TstGain"}, ["g1.y -> g2.u", "g2.y -> g1.u"], stop_time=0.005,
                    algorithm="iterative",
                    bindings={"g1": [ParameterBinding({"k": ParameterValue(0.5, "Real")})],
                              "g2": [ParameterBinding({"k": ParameterValue(0.5, "Real")})]})
    assert load_system(path).algorithm == "iterative"
    res = simulate(path)
    assert res.status == "completed" and res.meta["algorithm"] == "iterative"
    assert res.meta["algorithm_stats"]["iterations"] >= res.meta["n_steps"]


@pytest.mark.parametrize("name", ["TsMass", "TsLoopGain", "TsMassNoRollback"])
def test_the_test_fmus_step_and_exit_cleanly_in_a_c_host(ts_fmus, name, tmp_path):
    """The plain C host of tests/test_c_host.py (no Python in the process), 2000 steps of 1 ms, three runs."""
    import shutil as _shutil

    from tests.test_c_host import _unzip

    cc = _shutil.which("cc") or _shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    exe = tmp_path / "fmu_host"
    subprocess.run([cc, "-O1", "-Wall", "-o", str(exe), str(REPO / "tests" / "hosts" / "fmu_host.c"), "-ldl"],
                   check=True)
    folder, guid = _unzip(ts_fmus[name], tmp_path / name)
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME")}
    for run in range(3):
        proc = subprocess.run([str(exe), str(folder), name, guid, "2000"], capture_output=True, text=True, env=env,
                              timeout=60)
        assert proc.returncode == 0, f"run {run}: rc {proc.returncode}\n{proc.stdout}\n{proc.stderr[-3000:]}"
        assert "steps=2000 status=OK" in proc.stdout
