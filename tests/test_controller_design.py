"""Initial-model reductions of controller.design (control-spec §1.1, plant-spec §2.5) and the documented default θ0."""

import math

import numpy as np
import pytest

from trailarm.controller.design import (
    initial_model,
    initial_model_from_quarter_car,
    lq_weight_for_crossover,
    reduce_transfer_function,
    theta0_from_quarter_car,
)
from trailarm.controller.params import DEFAULT_THETA0, AlqParams

# plant-spec §2.5 numbers, c_s = 5.2 kN s/m (describing function)
NUM = np.array([0.0092349, 0.0034459, 2.4121])
DEN = np.array([1.0, 22.952, 1965.0, 5475.2, 73681.0])


def _freq(theta, w):
    s = 1j * w
    return theta[0] / (s * s + theta[1] * s + theta[2])


def test_eqerr_recovers_a_second_order_plant_exactly():
    th = (3.0, 4.0, 250.0)
    for pole in (10.0, 60.0):
        got = reduce_transfer_function([th[0]], [1.0, th[1], th[2]], method="eqerr", filter_pole=pole)
        np.testing.assert_allclose(got, th, rtol=1e-9)


def test_eqerr_recovers_the_full_quarter_car_with_n4_m2():
    got = reduce_transfer_function(NUM, DEN, n=4, m=2, method="eqerr")
    np.testing.assert_allclose(got, np.r_[NUM, DEN[1:]], rtol=1e-6)
    np.testing.assert_allclose(reduce_transfer_function(NUM, DEN, n=4, m=2, method="exact"), np.r_[NUM, DEN[1:]])


def test_dc_hf_matches_dc_gain_and_two_markov_parameters():
    b, a1, a0 = reduce_transfer_function(NUM, DEN, method="dc_hf")
    assert b / a0 == pytest.approx(NUM[-1] / DEN[-1], rel=1e-12)
    assert b == pytest.approx(NUM[0], rel=1e-12)
    # second Markov parameter: G(s) = b2/s² + (b1 − a3 b2)/s³ + …
    assert -a1 * b == pytest.approx(NUM[1] - DEN[1] * NUM[0], rel=1e-12)


def test_mode_based_reductions_keep_the_plant_poles():
    roots = np.roots(DEN)
    roots = roots[np.argsort(np.abs(roots))]
    body, hop = roots[:2], roots[2:]
    th_body = reduce_transfer_function(NUM, DEN, method="dc_body")
    np.testing.assert_allclose(
        np.sort_complex(np.roots([1.0, th_body[1], th_body[2]])), np.sort_complex(body), rtol=1e-9
    )
    assert th_body[0] / th_body[2] == pytest.approx(NUM[-1] / DEN[-1], rel=1e-12)
    th_hop = reduce_transfer_function(NUM, DEN, method="hop_hf")
    np.testing.assert_allclose(np.sort_complex(np.roots([1.0, th_hop[1], th_hop[2]])), np.sort_complex(hop), rtol=1e-9)
    assert abs(np.sqrt(th_body[2]) / (2 * math.pi) - 1.0) < 0.05  # the ≈ 1 Hz body mode


def test_default_eqerr_model_region():
    """The default reduction sits between the body mode and the arm-locked zero (README "Initial model")."""
    b, a1, a0 = reduce_transfer_function(NUM, DEN)
    f_model = math.sqrt(a0) / (2 * math.pi)
    assert 1.5 < f_model < 2.2
    assert 0.2 < a1 / (2 * math.sqrt(a0)) < 0.45
    assert 0.2 < b / NUM[0] < 0.5


def test_default_theta0_is_computed_from_the_plant():
    """DEFAULT_THETA0 (params.py literal) equals the reduction of plant.quarter_car.transfer_function."""
    got = theta0_from_quarter_car()
    np.testing.assert_allclose(got, DEFAULT_THETA0, rtol=1e-9)
    im = initial_model_from_quarter_car()
    assert im.r_init == pytest.approx(0.45, abs=1e-9)
    assert im.tau0 == 0.0
    p = AlqParams(**im.as_params_kwargs())
    assert p.theta0_resolved == pytest.approx(DEFAULT_THETA0, rel=1e-9)
    # a different operating point moves r_init and the model (static stiffness varies 27x over the arm range,
    # plant-spec §2.5)
    im2 = initial_model_from_quarter_car(tau0=2000.0)
    assert im2.r_init > 0.5
    assert im2.theta0[2] < im.theta0[2]


def test_initial_model_and_validation():
    im = initial_model(NUM, DEN, 0.45, 0.0, method="dc_hf")
    assert im.method == "dc_hf" and im.n == 2 and im.m == 0
    with pytest.raises(ValueError, match="method"):
        reduce_transfer_function(NUM, DEN, method="balanced")
    with pytest.raises(ValueError, match="n = 2, m = 0"):
        reduce_transfer_function(NUM, DEN, n=3, m=0, method="dc_body")
    with pytest.raises(ValueError, match="strictly proper"):
        reduce_transfer_function(DEN, DEN)
    with pytest.raises(ValueError, match="exact"):
        reduce_transfer_function(NUM, DEN, method="exact")


def test_lq_weight_for_crossover_is_return_difference_rule():
    th = DEFAULT_THETA0
    lam = lq_weight_for_crossover(th, 5.0, 3.0)
    us = th[2] / th[0]
    w = 2 * math.pi * 3.0
    ge = _freq((th[0] * us, th[1], th[2]), w) * (1j * w + 5.0) / (1j * w)
    assert lam == pytest.approx(abs(ge) ** 2, rel=1e-12)


@pytest.mark.parametrize("corner", ["quarter_car", "front", "mid"])
def test_hop_model_is_the_corner_transfer_function(corner):
    """issue 18: θ0 of the n = 4, m = 2 design model is the corner's a/τ of plant.quarter_car.transfer_function at
    its static equilibrium (frequency response to 1e-12 over 0.1-50 Hz; the modes it must contain: body ≈ 1-2 Hz,
    wheel hop ≈ 7 Hz, the arm-locked zero pair ≈ 2.6 Hz, ζ ≈ 0.01), and its FMU values map back to it."""
    from trailarm.controller.design import fmu_model_values, hop_model_from_quarter_car
    from trailarm.plant.params import QuarterCarParams
    from trailarm.plant.quarter_car import static_equilibrium, transfer_function
    from trailarm.plant.vehicle_params import VehicleParams, static_wheel_loads
    from trailarm.study.project import corner_quarter_car

    front, mid, _ = static_wheel_loads(VehicleParams())
    qp = {"quarter_car": QuarterCarParams(), "front": corner_quarter_car(front), "mid": corner_quarter_car(mid)}[corner]
    model = hop_model_from_quarter_car(qp)
    assert (model.n, model.m) == (4, 2) and len(model.theta0) == 7
    a_static, _ = static_equilibrium(qp, 0.0)
    assert model.r_init == a_static
    num, den = transfer_function(qp, a0=a_static, v_hat=0.15)
    th = np.array(model.theta0)
    for f in np.geomspace(0.1, 50.0, 40):
        s = 2j * math.pi * f
        g_model = np.polyval(th[:3], s) / np.polyval(np.r_[1.0, th[3:]], s)
        g_plant = np.polyval(num, s) / np.polyval(den, s)
        assert abs(g_model - g_plant) <= 1e-12 * abs(g_plant)
    poles = np.sort(np.abs(np.roots(np.r_[1.0, th[3:]]))) / (2 * math.pi)
    zeros = np.roots(th[:3])
    assert 0.7 < poles[0] < 2.0 and 5.0 < poles[-1] < 9.0
    assert 2.0 < abs(zeros[0]) / (2 * math.pi) < 3.2 and -zeros[0].real / abs(zeros[0]) < 0.05
    vals = fmu_model_values(model.theta0, 4, 2)
    assert vals["model_n"] == 4 and vals["model_m"] == 2 and vals["theta0_b3"] == 0.0
    assert (vals["theta0_b2"], vals["theta0_b1"], vals["theta0_b0"]) == tuple(model.theta0[:3])
    assert (vals["theta0_a3"], vals["theta0_a2"], vals["theta0_a1"], vals["theta0_a0"]) == tuple(model.theta0[3:])
    AlqParams(**model.as_params_kwargs())  # a valid channel


def test_fmu_model_values_default_and_refusal():
    from trailarm.controller.design import fmu_model_values

    v = fmu_model_values(DEFAULT_THETA0, 2, 0)
    assert (v["theta0_b0"], v["theta0_a1"], v["theta0_a0"]) == DEFAULT_THETA0
    assert all(v[f"theta0_{x}"] == 0.0 for x in ("b1", "b2", "b3", "a2", "a3"))
    with pytest.raises(ValueError, match="n\\+m\\+1"):
        fmu_model_values((1.0, 2.0), 2, 0)
