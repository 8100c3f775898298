"""Parameter dataclasses of the trailing-arm corner: defaults (plant-spec §4.2) and validation."""

from __future__ import annotations

import dataclasses
import math

import pytest

from trailarm.plant.elements import StrutDesign
from trailarm.plant.geometry import ArmGeometry, design_corner
from trailarm.plant.params import ArmParams, QuarterCarParams, StrutParams, TyreParams
from trailarm.plant.quarter_car import QuarterCar


def test_defaults_are_spec_4_2():
    arm, st, ty, qp = ArmParams(), StrutParams(), TyreParams(), QuarterCarParams()
    assert (arm.L_a, arm.r_arm, arm.m_arm, arm.I_arm_cg, arm.m_w) == (0.60, 0.30, 120.0, 3.6, 300.0)
    assert (arm.lever_l_d, arm.lever_bend, arm.a0) == (0.20, 0.715585, 0.45)
    assert (arm.strut_beta0, arm.strut_l0, arm.a_stop_lo, arm.a_stop_hi) == (1.308997, 0.55, 0.18, 0.88)
    assert (arm.k_stop, arm.c_stop, arm.xi_D, arm.eta_D) == (5.0e5, 5.0e3, None, None)
    assert (st.A_p, st.n_poly, st.p_atm, st.k_w_target) == (1.9635e-3, 1.35, 1.0e5, 125.0e3)
    assert (st.c1, st.c2_bump, st.c2_reb, st.p_s, st.V_s, st.V_min_frac) == (2.0e3, 1.5e4, 3.5e4, None, None, 0.05)
    assert (ty.R0, ty.k_t, ty.c_t) == (0.62, 7.0e5, 1.0e3)
    assert qp.M_q == pytest.approx(13560.0 / 6.0) and qp.tau_max == math.inf and qp.g == 9.81
    assert qp.total_mass == 2680.0
    assert arm.first_moment == pytest.approx(216.0) and arm.inertia_pivot == pytest.approx(122.4)
    # interpretation A mount: xi_D = L_a + l_d cos 41 deg, eta_D = l_d sin 41 deg
    xi, eta = arm.mount_D
    assert xi == pytest.approx(0.6 + 0.2 * math.cos(math.radians(41.0)), abs=1e-6)
    assert eta == pytest.approx(0.2 * math.sin(math.radians(41.0)), abs=1e-6)


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        ArmParams().L_a = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("factory", "field_name", "value"),
    [
        (ArmParams, "m_w", -1.0),
        (ArmParams, "m_arm", -120.0),
        (ArmParams, "L_a", 0.0),
        (ArmParams, "L_a", -0.6),
        (ArmParams, "I_arm_cg", -1.0),
        (ArmParams, "k_stop", -1.0),
        (ArmParams, "lever_bend", math.nan),
        (ArmParams, "r_arm", math.inf),
        (StrutParams, "A_p", 0.0),
        (StrutParams, "A_p", -1e-3),
        (StrutParams, "n_poly", 0.9),
        (StrutParams, "c2_reb", -1.0),
        (StrutParams, "k_w_target", 0.0),
        (StrutParams, "V_min_frac", 1.5),
        (TyreParams, "k_t", -7e5),
        (TyreParams, "R0", math.nan),
        (TyreParams, "c_t", -1.0),
        (QuarterCarParams, "M_q", -2260.0),
        (QuarterCarParams, "tau_max", 0.0),
        (QuarterCarParams, "tau_max", math.nan),
        (QuarterCarParams, "g", 0.0),
    ],
)
def test_invalid_value_names_class_field_and_value(factory, field_name, value):
    with pytest.raises(ValueError) as err:
        factory(**{field_name: value})
    msg = str(err.value)
    assert f"{factory.__name__}.{field_name}" in msg
    assert repr(value) in msg or str(value) in msg


def test_stop_order_and_start_angle():
    with pytest.raises(ValueError, match=r"a_stop_lo .*a_stop_hi"):
        ArmParams(a_stop_lo=0.9, a_stop_hi=0.88)
    with pytest.raises(ValueError, match=r"ArmParams.a0"):
        ArmParams(a0=1.0)
    with pytest.raises(ValueError, match="pi/2"):
        ArmParams(a_stop_hi=1.7)


def test_impossible_geometry_refused():
    # hull mount practically on the lower mount: zero strut length at a0
    with pytest.raises(ValueError, match="strut length"):
        ArmParams(strut_l0=1e-4)
    # hull mount on the path of D (reached at a = 0.7 inside the stops)
    xi, eta = ArmParams().mount_D

    def d(a):
        return (-xi * math.cos(a) - eta * math.sin(a), -xi * math.sin(a) + eta * math.cos(a))

    (x0, z0), (x1, z1) = d(0.45), d(0.7)
    with pytest.raises(ValueError, match="strut length"):
        ArmParams(strut_l0=math.hypot(x1 - x0, z1 - z0), strut_beta0=math.atan2(z1 - z0, x1 - x0))
    with pytest.raises(ValueError, match="xi_D"):
        ArmParams(xi_D=0.8)
    # strut that shortens in rebound cannot carry the load (design mode): U below D
    arm = ArmParams(strut_beta0=-1.308997)
    with pytest.raises(ValueError, match="l'\\(a0\\)"):
        design_corner(arm, StrutParams(), 26290.8)


def test_strut_pair_and_precharge():
    with pytest.raises(ValueError, match="p_s and StrutParams.V_s"):
        StrutParams(p_s=9.67e6)
    with pytest.raises(ValueError, match="StrutParams.p_s"):
        StrutParams(p_s=0.5e5, V_s=0.6e-3)
    with pytest.raises(ValueError, match="StrutParams.V_s"):
        StrutParams(p_s=9.67e6, V_s=-1.0)
    with pytest.raises(ValueError, match="StrutDesign.V_s"):
        StrutDesign(1.9635e-3, 1.35, 1e5, 9.67e6, 0.0, 0.55, 2e3, 1.5e4, 3.5e4)


def test_design_refuses_bottoming_strut():
    # very stiff target wheel rate -> tiny gas volume, which would be exhausted before the bump stop
    with pytest.raises(ValueError, match="k_w_target"):
        design_corner(ArmParams(), StrutParams(k_w_target=1.0e6), 26290.8)
    with pytest.raises(ValueError, match="wheel_load_N"):
        design_corner(ArmParams(), StrutParams(), -1.0)


def test_tyre_overload_and_nested_types():
    with pytest.raises(ValueError, match="TyreParams.k_t"):
        QuarterCarParams(tyre=TyreParams(k_t=1.0e4))
    with pytest.raises(ValueError, match="QuarterCarParams.arm"):
        QuarterCarParams(arm=StrutParams())  # type: ignore[arg-type]


def test_quarter_car_constructor_validation():
    with pytest.raises(ValueError, match="n_sub"):
        QuarterCar(n_sub=0)
    with pytest.raises(ValueError, match="road"):
        QuarterCar(road=object())
    with pytest.raises(ValueError, match="a_stop_lo"):
        QuarterCar(start_angle=0.95)
    qc = QuarterCar()
    with pytest.raises(ValueError, match="dt"):
        qc.step(0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="NaN"):
        qc.step(0.0, 1e-3, math.nan)
    with pytest.raises(ValueError, match="tau_max"):
        qc.step(0.0, 1e-3, math.inf)  # ideal actuator cannot apply an infinite torque


def test_interpretation_b_mount_accepted():
    # any arm-fixed mount: bell crank ahead of the pivot (negative xi_D), strut below it pushing up
    arm = ArmParams(xi_D=-0.15, eta_D=0.10, strut_beta0=math.radians(-80.0), strut_l0=0.40)
    geo = ArmGeometry(arm)
    assert geo.xi_D == -0.15 and geo.eta_D == 0.10
    assert geo.strut(arm.a0)[0] == pytest.approx(0.40, abs=1e-12)
    assert geo.strut(arm.a0)[3] == pytest.approx(math.radians(-80.0), abs=1e-12)
    qc = QuarterCar(QuarterCarParams(arm=arm))
    assert abs(qc.acc_body) < 1e-9 and abs(qc.arm_acc) < 1e-9
