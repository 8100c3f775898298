"""AlqChannel: saturation and anti-windup, modes, state save/restore, input and parameter checks (control-spec §1.6)."""

import math
import pickle

import numpy as np
import pytest
from test_controller_toy import A0, B0, DT, toy_params, toy_zoh

from trailarm.controller.channel import AlqChannel
from trailarm.controller.params import DEFAULT_THETA0, AlqParams


def _toy_step_run(p: AlqParams, report_unsaturated: bool = False, t_end: float = 3.0):
    """Reference step 0.2 → 0.8 at t = 0.5 s on the toy plant; the plant applies the saturated torque."""
    ch = AlqChannel(p)
    ch.reset(0.2, reference=0.2)
    phi, gam = toy_zoh()
    x = np.array([0.2, 0.0])
    ys, taus, ws = [], [], []
    applied = math.nan
    for k in range(int(round(t_end / DT))):
        r = 0.2 if k * DT < 0.5 else 0.8
        tau = ch.step(x[0], 0.0, tau_applied=applied, reference=r)
        sat = max(-p.tau_max, min(p.tau_max, tau))
        # lying about the applied torque (reporting the unsaturated command) emulates a controller without anti-windup
        applied = ch.tau_unsat if report_unsaturated else sat
        x = phi @ x + gam * sat
        ys.append(x[0])
        taus.append(tau)
        ws.append(ch.integrator_state)
    return np.array(ys), np.array(taus), np.array(ws)


def test_saturation_and_anti_windup():
    """|tau| ≤ tau_max always; with the §1.6 anti-windup the overshoot after saturation stays small."""
    tau_max = 2.2  # static torque at 0.8 is 1.6; the unconstrained step needs ≈ 58
    p = toy_params("alq", r_init=0.2, tau0=0.2 * A0 / B0, tau_max=tau_max)
    y, tau, w = _toy_step_run(p)
    assert np.max(np.abs(tau)) <= tau_max
    assert np.max(np.abs(tau)) == tau_max  # the limit is actually hit
    assert abs(y[-1] - 0.8) < 1e-3
    overshoot_aw = y.max() - 0.8
    y_wu, _, w_wu = _toy_step_run(p, report_unsaturated=True)
    overshoot_wu = y_wu.max() - 0.8
    assert overshoot_aw < 0.02
    assert overshoot_wu > 5.0 * max(overshoot_aw, 1e-3)
    assert np.max(np.abs(w)) < 0.5 * np.max(np.abs(w_wu))


def test_passive_mode_gives_zero_torque():
    p = toy_params("passive", r_init=0.2, tau0=0.2 * A0 / B0)
    y, tau, _ = _toy_step_run(p, t_end=1.0)
    assert np.all(tau == 0.0)


def test_default_channel_zero_torque_at_rest():
    ch = AlqChannel(AlqParams())
    ch.reset(0.45)
    for _ in range(200):
        assert abs(ch.step(0.45, 0.0)) < 1e-6  # N m; rounding only
    assert ch.reference == 0.45
    np.testing.assert_array_equal(ch.theta_hat, np.asarray(DEFAULT_THETA0))


def test_state_save_restore_is_bit_for_bit():
    p = AlqParams(gain_update="newton", gain_update_steps=3, tau_max=4e3)
    ch = AlqChannel(p)
    ch.reset(0.45)
    rng = np.random.default_rng(9)
    y = 0.45 + 0.03 * np.cumsum(rng.normal(size=1500)) / 30.0
    acc = rng.normal(size=1500)
    for k in range(700):
        ch.step(y[k], acc[k])
    state = pickle.loads(pickle.dumps(ch.get_state()))

    def replay(c):
        out = []
        for k in range(700, 1500):
            out.append((c.step(y[k], acc[k]), c.reference, c.estimation_error, tuple(c.theta_hat), tuple(c.lq_gain)))
        return out

    first = replay(ch)
    ch.set_state(state)
    second = replay(ch)
    fresh = AlqChannel(p)
    fresh.set_state(state)
    third = replay(fresh)
    assert first == second == third
    assert ch.gain_updates_accepted == fresh.gain_updates_accepted
    with pytest.raises(ValueError, match="different AlqParams"):
        AlqChannel(AlqParams(k_ref=0.5)).set_state(state)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(arm_angle=math.nan, acc_vertical=0.0), "arm_angle"),
        (dict(arm_angle=0.45, acc_vertical=math.inf), "acc_vertical"),
        (dict(arm_angle=0.45, acc_vertical=0.0, tau_applied=-math.inf), "tau_applied"),
        (dict(arm_angle=0.45, acc_vertical=0.0, reference=math.nan), "reference"),
    ],
)
def test_non_finite_inputs_are_refused(kwargs, name):
    ch = AlqChannel(AlqParams())
    with pytest.raises(ValueError, match=name):
        ch.step(**kwargs)
    with pytest.raises(ValueError, match="arm_angle"):
        ch.reset(math.nan)


def test_measured_torque_is_used_when_given():
    """A finite tau_applied replaces the channel's own command in the integrator (anti-windup input, §1.6)."""
    a = AlqChannel(AlqParams())
    b = AlqChannel(AlqParams())
    a.reset(0.45)
    b.reset(0.45)
    a.step(0.46, 0.0)
    b.step(0.46, 0.0)
    a.step(0.46, 0.0)  # own command
    b.step(0.46, 0.0, tau_applied=0.0)  # plant reports zero applied torque
    assert a.integrator_state != b.integrator_state


def test_external_reference_is_clipped():
    ch = AlqChannel(AlqParams())
    ch.step(0.45, 0.0, reference=5.0)
    assert ch.reference == 0.70


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(r_min=0.7, r_max=0.25), "r_min"),
        (dict(r_init=0.9), "r_init"),
        (dict(dt=0.0), "dt"),
        (dict(dt=math.nan), "dt"),
        (dict(mode="fuzzy"), "mode"),
        (dict(gain_update="lyap"), "gain_update"),
        (dict(lq_weight=-1.0), "lq_weight"),
        (dict(tau_max=0.0), "tau_max"),
        (dict(tau_max=math.nan), "tau_max"),
        (dict(theta0=(1.0, 2.0)), "theta0"),
        (dict(theta0=(0.0, 2.0, 3.0)), "b0"),
        (dict(theta0=(1.0, math.inf, 3.0)), "theta0"),
        (dict(m=2), "m"),
        (dict(gain_update_steps=0), "gain_update_steps"),
        (dict(b0_min_frac=1.5), "b0_min_frac"),
        (dict(hf_cutoff=-1.0), "hf_cutoff"),
        (dict(k_ref=-1.0), "k_ref"),
    ],
)
def test_parameter_validation_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        AlqParams(**kwargs)


def test_bad_initial_design_is_refused():
    with pytest.raises(ValueError, match="initial LQ design"):
        AlqChannel(AlqParams(gain_bound=1e-9))


def test_a_model_without_static_stiffness_is_refused_by_name_where_it_matters():
    """θ0 with a0 = 0 (b0 / (s^2 + a1 s)) and an explicit torque_scale: the anchored reference needs the static
    compliance b0/a0 and is refused with a ParameterError naming theta0's a0 (once a ZeroDivisionError in
    AlqChannel.__init__); the eq. 4 reference does not use it and runs."""
    from trailarm.errors import ParameterError

    theta0 = (DEFAULT_THETA0[0], DEFAULT_THETA0[1], 0.0)
    with pytest.raises(ParameterError, match=r"AlqParams\.theta0: a0 .*anchored"):
        AlqParams(theta0=theta0, torque_scale=100.0, reference_form="anchored")
    with pytest.raises(ParameterError, match=r"AlqParams\.torque_scale"):  # |a0/b0| = 0 cannot be the scale
        AlqParams(theta0=theta0)
    ch = AlqChannel(AlqParams(theta0=theta0, torque_scale=100.0))
    ch.reset(ch.params.r_init)
    for k in range(100):
        ch.step(ch.params.r_init + 1e-4 * k, 0.2, math.nan)
    assert math.isfinite(ch.tau_cmd)
