"""The co-simulation master against analytic answers, with the ``Tst*`` test FMUs (tests/fmu_sources).

* a two-mass oscillator split across two FMUs (force/displacement coupling) converges to its exact solution at
  order 1 in h under Jacobi and Gauss-Seidel (each FMU integrates exactly for a held input, so the only error is the
  zero-order-hold coupling);
* a pure delay chain shows one step of delay per Jacobi coupling and none under Gauss-Seidel in order;
* mock components: initialization order through feedthrough chains, algebraic loops, discard/fatal handling with
  partial results, several instances of one FMU, LinearTransformation, parameter precedence, integer time;
* recorder, CSV + JSON sidecar, observers, and parity with libcosim (Jacobi, 1e-12).
"""

from __future__ import annotations

import io
import json
import re

import numpy as np
import pytest

from tests.isolated import run_libcosim
from trailarm.cosim.fmi import CosimError
from trailarm.cosim.master import Master, algebraic_loops, simulate
from trailarm.cosim.recorder import ProgressBar, Recorder, Results, StepHook
from trailarm.cosim.ssp import Connection, ParameterBinding, load_system, ssv_xml

ALGOS = ("jacobi", "gauss-seidel")


# ---------------------------------------------------------------------------------------------- systems
@pytest.fixture
def oscillator(make_ssp):
    """wall (m1 on spring k1 to a wall; force in) <-> coupled (m2 on spring kc to m1; displacement in, force out)."""
    return make_ssp({"wall": "TstWallMass", "coupled": "TstCoupledMass"},
                    ["wall.x -> coupled.x1", "coupled.F -> wall.F"], stop_time=2.0, name="oscillator.ssp")


def exact_oscillator(t, m1=1.0, k1=4.0, m2=1.0, kc=2.0, x1=1.0):
    """x1(t) of m1 x1'' = -k1 x1 + kc (x2 - x1), m2 x2'' = -kc (x2 - x1), x1(0)=x1, rest 0 (matrix exponential)."""
    from scipy.linalg import expm

    a = np.array([[0, 1, 0, 0], [-(k1 + kc) / m1, 0, kc / m1, 0], [0, 0, 0, 1], [kc / m2, 0, -kc / m2, 0]], float)
    x0 = np.array([x1, 0.0, 0.0, 0.0])
    return np.array([(expm(a * ti) @ x0)[0] for ti in t])


@pytest.fixture
def chain(make_ssp):
    """src -> p1 -> p2 (pure pass-throughs): the delay chain."""
    return make_ssp({"src": "TstSource", "p1": "TstPass", "p2": "TstPass"},
                    ["src.y -> p1.u", "p1.y -> p2.u", "src.count -> p1.ui", "src.flag -> p1.ub"],
                    stop_time=0.02, name="chain.ssp")


# ---------------------------------------------------------------------------------------------- algorithms
@pytest.mark.parametrize("algorithm", ALGOS)
def test_oscillator_converges_to_exact_solution_at_order_one(oscillator, algorithm):
    errors = []
    steps = (0.02, 0.01, 0.005)
    for h in steps:
        res = simulate(oscillator, algorithm=algorithm, step_size=h,
                       params={"wall.step": h, "coupled.step": h}, observers=[Recorder(["wall.x"])])
        assert res.status == "completed", res.error
        assert res.time[-1] == pytest.approx(2.0, abs=1e-12) and len(res.time) == round(2.0 / h) + 1
        errors.append(np.max(np.abs(res["wall.x"] - exact_oscillator(res.time))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 0.9) & (orders < 1.1)), (errors, orders)
    assert errors[-1] < 0.03, errors


def test_gauss_seidel_runs_the_feedthrough_component_first(oscillator):
    # coupled.F depends instantly on coupled.x1 and feeds wall: coupled must run first, whatever the SSD order
    with Master(oscillator, algorithm="gauss-seidel") as m:
        assert m.base_order == ["wall", "coupled"]
        assert m.order == ["coupled", "wall"]
        assert any("'coupled' runs before 'wall'" in note for note in m.order_notes)


def test_delay_chain_one_step_per_jacobi_coupling_zero_under_gauss_seidel(chain):
    jac = simulate(chain, algorithm="jacobi")
    gs = simulate(chain, algorithm="gauss-seidel")
    n = np.arange(21, dtype=float)
    for res in (jac, gs):
        np.testing.assert_array_equal(res["src.y"], n)
    np.testing.assert_array_equal(jac["p1.y"], np.maximum(n - 1, 0))
    np.testing.assert_array_equal(jac["p2.y"], np.maximum(n - 2, 0))
    np.testing.assert_array_equal(gs["p1.y"], n)
    np.testing.assert_array_equal(gs["p2.y"], n)
    # Integer and Boolean connections: same semantics, typed results
    np.testing.assert_array_equal(gs["p1.yi"], n.astype(int))
    np.testing.assert_array_equal(jac["p1.yi"], np.maximum(n - 1, 0).astype(int))
    assert gs["p1.yi"].dtype == np.int64 and gs["p1.yb"].dtype == np.bool_
    np.testing.assert_array_equal(gs["p1.yb"], n.astype(int) % 2 == 1)


def test_gauss_seidel_order_is_only_adjusted_for_feedthrough(make_ssp):
    # SSD order p2, p1, src: p1 feeds p2 through a feedthrough output, so p1 moves before p2; src has no inputs,
    # so nothing forces it forward and p1 sees it one step late (documented rule)
    path = make_ssp({"p2": "TstPass", "p1": "TstPass", "src": "TstSource"}, ["src.y -> p1.u", "p1.y -> p2.u"],
                    stop_time=0.01)
    res = simulate(path, algorithm="gauss-seidel")
    assert res.meta["order"] == ["p1", "p2", "src"]
    n = np.arange(11, dtype=float)
    np.testing.assert_array_equal(res["p1.y"], np.maximum(n - 1, 0))
    np.testing.assert_array_equal(res["p2.y"], res["p1.y"])
    # the annotation's order is the base order
    path = make_ssp({"p2": "TstPass", "p1": "TstPass", "src": "TstSource"}, ["src.y -> p1.u", "p1.y -> p2.u"],
                    stop_time=0.01, order=["src", "p2", "p1"], name="ordered.ssp")
    res = simulate(path, algorithm="gauss-seidel")
    assert res.meta["order"] == ["src", "p1", "p2"]
    np.testing.assert_array_equal(res["p2.y"], n)


# ---------------------------------------------------------------------------------------------- initialization
@pytest.mark.parametrize("algorithm", ALGOS)
def test_initial_values_propagate_through_a_feedthrough_chain_in_reverse_ssd_order(make_ssp, algorithm):
    path = make_ssp({"g2": "TstGain", "g1": "TstGain", "src": "TstSource"}, ["src.y -> g1.u", "g1.y -> g2.u"],
                    stop_time=0.003, bindings={"g2": [ParameterBinding({"k": _real(3.0)})],
                                                "src": [ParameterBinding({"offset": _real(1.5)})]})
    with Master(path, algorithm=algorithm) as m:
        m.initialize()
        assert m.get("g1.y") == 3.0 and m.get("g2.y") == 9.0  # k1 = 2 (start), k2 = 3 (binding)
        assert m.order == ["g1", "g2", "src"]
        res = m.run()
    assert res["g1.y"][0] == 3.0 and res["g2.y"][0] == 9.0
    assert res.meta["init_sweeps"][0] <= 3


def test_algebraic_loop_is_named_and_iterated_to_its_fixed_point(make_ssp):
    path = make_ssp({"g1": "TstGain", "g2": "TstGain"}, ["g1.y -> g2.u", "g2.y -> g1.u"], stop_time=0.002,
                    bindings={"g1": [ParameterBinding({"k": _real(0.5), "u": _real(1.0)})],
                              "g2": [ParameterBinding({"k": _real(0.5)})]})
    system = load_system(path)
    assert algebraic_loops(system) == [["g1.u", "g1.y", "g2.u", "g2.y"]]
    messages = []
    res = simulate(system, log=messages.append)
    assert res.status == "completed"
    assert res.meta["algebraic_loops"] == ["g1.u -> g1.y -> g2.u -> g2.y -> g1.u"]
    assert any("algebraic loop" in msg and "converged" in msg for msg in messages)
    assert abs(res["g1.y"][0]) < 1e-10  # the fixed point of y1 = 0.25 y1


def test_parameters_and_start_values_are_applied_before_initialization(make_ssp, tst_fmus):
    # precedence: component .ssv < later inline binding < system binding < override
    files = {"resources/p.ssv": ssv_xml({"a": 1.0, "b": 1.0, "c": 1.0, "d": 1.0, "n": 7, "flag": True,
                                         "label": "hello"}),
             "resources/q.ssv": ssv_xml({"b": 1.0})}
    path = make_ssp({"p": "TstParams", "q": "TstParams"}, [], stop_time=0.002, resources=files,
                    bindings={"p": [ParameterBinding(source="resources/p.ssv"),
                                    ParameterBinding({"b": _real(2.0), "c": _real(2.0), "d": _real(2.0)})],
                              "q": [ParameterBinding({"b": _real(2.0)}), ParameterBinding(source="resources/q.ssv")]},
                    system_bindings=[ParameterBinding({"c": _real(3.0), "d": _real(3.0)}, prefix="p.")])
    res = simulate(path, params={"p.d": "4.5", "q.a": 9.0})
    row = {name: res[name][0] for name in res.names}
    assert (row["p.a_out"], row["p.b_out"], row["p.c_out"], row["p.d_out"]) == (1.0, 2.0, 3.0, 4.5)
    assert row["p.a_enter"] == 1.0  # seen at fmi2EnterInitializationMode
    assert (row["p.n_out"], row["p.flag_out"], row["p.label_len"]) == (7, True, 5)
    assert (row["q.a_out"], row["q.b_out"], row["q.a_enter"]) == (9.0, 1.0, 9.0)  # later binding wins
    assert res.meta["parameters"]["p.d"] == 4.5 and res.meta["parameter_origins"]["p.d"] == "override"
    assert res.meta["parameter_origins"]["p.c"].startswith("system")


# ---------------------------------------------------------------------------------------------- transfers
def test_linear_transformation_and_shared_fmu_instances(make_ssp):
    path = make_ssp({"src": "TstSource", "g1": "TstGain", "g2": "TstGain"},
                    [("src.y", "g1.u", 10.0, 0.5), "src.y -> g2.u"], stop_time=0.005,
                    bindings={"g2": [ParameterBinding({"k": _real(5.0)})]})
    for algorithm in ALGOS:
        with Master(path, algorithm=algorithm) as m:
            m.initialize()
            assert len(m._archives) == 2  # TstGain extracted once for both instances
            assert m._slots["g1"].instance.archive is m._slots["g2"].instance.archive
            res = m.run()
        n = np.arange(6, dtype=float)
        lag = n if algorithm == "gauss-seidel" else np.maximum(n - 1, 0)
        np.testing.assert_array_equal(res["g1.y"], 2.0 * (10.0 * lag + 0.5))
        np.testing.assert_array_equal(res["g2.y"], 5.0 * lag)


def test_time_is_an_integer_step_count(make_ssp):
    path = make_ssp({"src": "TstSource"}, [], start_time=0.1, stop_time=1.1)
    res = simulate(path, observers=[Recorder(["src.t_comm", "src.count"])])
    n = np.arange(1001)
    exact = 0.1 + n * 1e-3
    np.testing.assert_array_equal(res.time, exact)
    # after step n the FMU saw currentCommunicationPoint t0 + (n-1)*h, bit for bit
    np.testing.assert_array_equal(res["src.t_comm"][1:], exact[:-1])
    accumulated = np.cumsum(np.r_[0.1, np.full(1000, 1e-3)])
    assert np.any(accumulated != exact)  # accumulating t += h would have drifted
    assert res.meta["end_time"] == exact[-1] and res.meta["n_steps"] == 1000
    # beyond the SSD's stopTime, off the grid: the first grid point at or after the requested time
    longer = simulate(path, stop_time=1.2505, observers=[Recorder(["src.count"])])
    assert longer.status == "completed" and longer.meta["n_steps"] == 1151
    assert longer.time[-1] == 0.1 + 1151 * 1e-3


# ---------------------------------------------------------------------------------------------- failures
@pytest.mark.parametrize("algorithm", ALGOS)
def test_discard_stops_cleanly_and_keeps_results(make_ssp, tmp_path, algorithm):
    path = make_ssp({"src": "TstSource", "p": "TstPass"}, ["src.y -> p.u"], stop_time=1.0,
                    bindings={"src": [ParameterBinding({"discard_at": _int(5)})]})
    csv = tmp_path / f"{algorithm}.csv"
    res = simulate(path, algorithm=algorithm, observers=[Recorder(path=csv, chunk=2)])
    assert res.status == "stopped"
    np.testing.assert_array_equal(res["src.y"], np.arange(6.0))  # t0 .. t5 kept
    err = res.exception
    assert isinstance(err, CosimError)
    assert (err.component, err.function, err.step, err.time) == ("src", "fmi2DoStep", 5, 0.005)
    # a failed model step is fmi2Error (the pythonfmu status adapter; pythonfmu alone reports fmi2Discard)
    for text in ("component 'src'", "fmi2DoStep", "fmi2Error", "t=0.005", "scripted discard at step 5"):
        assert text in res.error, res.error
    side = json.loads((tmp_path / f"{algorithm}.csv.json").read_text())
    assert side["status"] == "stopped" and "scripted discard" in side["error"]
    assert len(csv.read_text().splitlines()) == 1 + 6
    with pytest.raises(CosimError, match="scripted discard"):
        res.raise_for_status()


def test_fatal_stops_and_nothing_more_is_called_on_that_fmu(make_ssp):
    path = make_ssp({"src": "TstSource", "src2": "TstSource", "p": "TstPass"}, ["src.y -> p.u"], stop_time=1.0,
                    bindings={"src": [ParameterBinding({"fatal_at": _int(3)})]})
    with Master(path, algorithm="gauss-seidel") as m:
        res = m.run()
        states = {inst.name: inst.state for inst in m._instances}
        assert any("scripted fatal error at step 3" in rec.message for rec in m.fmu_messages("src"))
    assert res.status == "stopped" and len(res.time) == 4
    assert "fmi2Fatal" in res.error and "scripted fatal error at step 3" in res.error
    # fmi2Fatal: no further call on any instance of that FMU (FMI 2.0 §2.1.3); the others are freed
    assert states == {"src": "fatal", "src2": "fatal", "p": "freed"}


def test_invalid_parameters_fail_initialization_with_the_fmu_message(make_ssp):
    path = make_ssp({"src": "TstSource", "g": "TstGain"}, ["src.y -> g.u"], stop_time=0.01,
                    bindings={"g": [ParameterBinding({"k": _real(-1.0)})]})
    with Master(path) as m, pytest.raises(CosimError) as info:
        m.run()
    err = info.value
    assert err.component == "g" and err.function == "fmi2ExitInitializationMode"
    assert "k must be > 0 (got -1.0)" in str(err)
    assert m.error is err and all(inst.state in ("freed", "fatal") for inst in m._instances)


# ---------------------------------------------------------------------------------------------- observers
def test_recorder_decimation_streaming_and_csv_round_trip(chain, tmp_path):
    mem = simulate(chain, observers=[Recorder(["src.y", "p1.yi", "p1.yb", "p1.u"], decimation=3)])
    np.testing.assert_array_equal(mem.steps, np.arange(0, 21, 3))
    np.testing.assert_array_equal(mem.time, np.arange(0, 21, 3) * 1e-3)
    np.testing.assert_array_equal(mem["p1.u"], mem["src.y"])  # GS: the input set in the step that ends at the row
    streamed = simulate(chain, observers=[Recorder(["src.y", "p1.yi", "p1.yb", "p1.u"], decimation=3,
                                                   path=tmp_path / "s.csv", chunk=2)])
    assert (tmp_path / "s.csv").read_text().splitlines()[0] == "time,src.y,p1.yi,p1.yb,p1.u"
    for name in mem.names:
        np.testing.assert_array_equal(streamed[name], mem[name])
        assert streamed[name].dtype == mem[name].dtype
    text = (tmp_path / "s.csv").read_text()
    streamed.to_csv(tmp_path / "s.csv")  # re-exporting streamed results onto their own file is harmless
    assert (tmp_path / "s.csv").read_text() == text
    out = mem.to_csv(tmp_path / "mem.csv")
    lines = out.read_text().splitlines()
    assert lines[0] == "time,src.y,p1.yi,p1.yb,p1.u" and lines[2] == "0.003,3.0,3,1,3.0"
    side = json.loads((tmp_path / "mem.csv.json").read_text())
    for key in ("units", "parameters", "git_revision", "step_size", "algorithm", "wall_time", "real_time_factor",
                "status"):
        assert key in side
    assert side["step_size"] == 1e-3 and side["algorithm"] == "gauss-seidel" and side["status"] == "completed"
    # trailarm.version.revision(): the commit, "+dirty" for a tree with local changes, "unknown" outside a checkout
    assert re.fullmatch(r"[0-9a-f]{40}(\+dirty)?|unknown", side["git_revision"]), side["git_revision"]
    back = Results.from_csv(out)
    np.testing.assert_array_equal(back.time, mem.time)
    assert back["p1.yb"].dtype == np.bool_ and back.units["p1.u"] == "m"


def test_step_hook_progress_bar_and_manipulation(make_ssp):
    path = make_ssp({"p": "TstParams"}, [], stop_time=0.01)
    seen = []

    def hook(n, t, master):
        seen.append((n, t))
        if n == 2:
            master.set("p.tuned", 7.0)  # a tunable parameter, between steps
            assert master.get("p.a_out") == 0.0  # an output nobody samples: read from the FMU
        return n < 6

    bar = io.StringIO()
    res = simulate(path, observers=[Recorder(["p.tuned", "p.tuned_out"]), StepHook(hook),
                                    ProgressBar(enabled=True, file=bar)])
    assert res.status == "stopped" and "step hook" in res.meta["stop_reason"]
    assert seen[0] == (1, 0.001) and seen[-1][0] == 6 and len(res.time) == 7
    # the Recorder observes row 2 before the hook (listed after it) sets the parameter; p.tuned is read with an FMI
    # get (not an output), p.tuned_out is refreshed by the FMU in the next step
    np.testing.assert_array_equal(res["p.tuned"], [0, 0, 0, 7, 7, 7, 7])
    np.testing.assert_array_equal(res["p.tuned_out"], [0, 0, 0, 7, 7, 7, 7])
    assert "step" in bar.getvalue()


def test_context_manager_frees_instances_and_extraction_folders(chain):
    with Master(chain) as m:
        m.initialize()
        folders = [a.directory for a in m._archives.values()]
        instances = list(m._instances)
        assert all(f.is_dir() for f in folders)
    assert all(not f.exists() for f in folders)
    assert all(inst.state == "freed" for inst in instances)


# ---------------------------------------------------------------------------------------------- libcosim parity
def test_jacobi_matches_libcosim(make_ssp, tmp_path):
    """Same SSP (a .ssv binding, an inline binding, a LinearTransformation) run by libcosim (subprocess)."""
    files = {"resources/gain.ssv": ssv_xml({"k": 2.0})}
    path = make_ssp({"wall": "TstWallMass", "coupled": "TstCoupledMass", "gain": "TstGain"},
                    ["wall.x -> coupled.x1", Connection("coupled", "F", "gain", "u", factor=0.5,
                                                        suppress_unit_conversion=True),
                     Connection("gain", "y", "wall", "F", suppress_unit_conversion=True)],
                    stop_time=0.5, resources=files, algorithm="jacobi",  # libcosim must accept our annotation
                    bindings={"gain": [ParameterBinding(source="resources/gain.ssv")],
                              "coupled": [ParameterBinding({"k": _real(3.0), "x0": _real(0.25)})]})
    names = ["wall.x", "wall.v", "coupled.x2", "coupled.F", "gain.y"]
    ours = simulate(path, algorithm="jacobi", observers=[Recorder(names)])
    system = load_system(path)
    wanted = [(n.split(".")[0], system.components[n.split(".")[0]].model.variables[n.split(".")[1]].vr)
              for n in names]
    theirs = run_libcosim(path, wanted, 500)
    mine = np.column_stack([ours[n][1:] for n in names])
    assert theirs.shape == mine.shape == (500, len(names))
    assert np.max(np.abs(theirs - mine)) <= 1e-12, np.max(np.abs(theirs - mine))
    assert np.max(np.abs(mine[:, 0])) > 0.1  # a real trajectory, not zeros


# ---------------------------------------------------------------------------------------------- helpers
def _real(value):
    from trailarm.cosim.ssp import ParameterValue

    return ParameterValue(value, "Real")


def _int(value):
    from trailarm.cosim.ssp import ParameterValue

    return ParameterValue(value, "Integer")
