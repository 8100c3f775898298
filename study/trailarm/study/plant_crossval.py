"""Cross-validation of the two plants (issue 14, docs/plants.md): our 9-DOF Kane model (``plant.vehicle``) against the
same vehicle rebuilt in the Exudyn multibody engine (``plant.exudyn_vehicle``).

Three comparisons, each made by one procedure applied to both plants (in-process model objects, no FMI):

* :func:`static_comparison` -- static equilibrium: hull height, arm angles, strut pressures, rear travel, tyre loads.
  Ours is the design state (its residual is checked); Exudyn's is found by Exudyn's static solver from a guess
  pressed ``dz`` into the ground.
* :func:`mode_comparison` -- linear modes (heave, pitch, roll, wheel hop: frequency and damping) identified from
  small free responses after short torque pulses (heave, pitch, roll and single-wheel patterns, the same inputs to
  both plants) with the eigensystem realisation algorithm (ERA, Juang & Pappa 1985); for our plant also the
  eigenvalues of its numerical Jacobian, which checks the identification itself.
* :func:`passive_comparison` -- the paper's road cases without control, ISO 2631-1 weighted RMS (driver, heave,
  pitch, crew), both plants on the same road objects.

Agreement targets (issue 14): static arm angles within 0.01 rad, mode frequencies within 10 %, passive weighted RMS of
driver and heave within 20 %.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from trailarm.constants import BASE_STEP

__all__ = ["static_comparison", "static_torque_comparison", "mode_comparison", "passive_comparison", "era_modes",
           "jacobian_modes", "free_responses", "make_plant", "TARGETS", "MODE_NAMES", "TORQUE_CASES"]

#: agreement targets of issue 14
TARGETS = {"static_arm_angle_rad": 0.01, "mode_frequency_rel": 0.10, "passive_rms_rel": 0.20}
#: outputs used for identification and their scale to metres (mode classification)
_ID_OUTPUTS = ("heave", "pitch", "roll", "a_FL", "a_FR", "a_ML", "a_MR", "defl_RL", "defl_RR")
MODE_NAMES = ("heave", "pitch", "roll", "arm hop", "rear hop")
#: torque pulse patterns (FL, FR, ML, MR), N.m
_PULSES = {
    "heave": (1.0, 1.0, 1.0, 1.0),
    "pitch": (1.0, 1.0, -1.0, -1.0),
    "roll": (1.0, -1.0, 1.0, -1.0),
    "FL": (1.0, 0.0, 0.0, 0.0),
    "MR": (0.0, 0.0, 0.0, 1.0),
}


def make_plant(kind: str, road=None, speed: float | None = None):
    """A plant object with the ``step(t, dt, tau)`` / ``outputs`` interface: ``"ours"`` or ``"exudyn"``."""
    if kind == "ours":
        from trailarm.plant.vehicle import Vehicle

        return Vehicle(road=road, speed=speed)
    if kind == "exudyn":
        from trailarm.plant.exudyn_vehicle import ExudynVehicle

        return ExudynVehicle(road=road, speed=speed)
    raise ValueError(f"unknown plant kind {kind!r}; use 'ours' or 'exudyn'")


# ================================================================================================ static
def static_comparison(guess_dz: float = -0.01) -> dict:
    """Static equilibrium of both plants on a flat road, tau = 0.

    Parameters
    ----------
    guess_dz : float
        Exudyn's static solver starts from the design configuration moved by ``guess_dz`` [m] vertically (all
        bodies; tyres pressed into the ground for a negative value), so it has to find the equilibrium itself.

    Returns
    -------
    dict
        ``{"ours": {...}, "exudyn": {...}, "diff": {...}}`` with hull_height [m], pitch [rad], a_FL.. [rad],
        p_FL.. [Pa], defl_RL/RR [m] (rear travel, compression +, relative to the design state), tyre_* [N];
        ``ours_residual`` = largest |q_ddot| of our model at its state; ``exudyn_newton_from`` = guess_dz.
    """
    from trailarm.plant.exudyn_vehicle import ExudynVehicle
    from trailarm.plant.vehicle import Vehicle

    ours = Vehicle()
    ex = ExudynVehicle(static_guess_dz=guess_dz)
    keys = ["a_FL", "a_FR", "a_ML", "a_MR", "p_FL", "p_FR", "p_ML", "p_MR", "tyre_FL", "tyre_ML", "tyre_RL"]
    o = {k: float(ours.outputs[k]) for k in keys}
    o["hull_height"] = ours.params.h_cg + float(ours.outputs["heave"])
    o["pitch"] = float(ours.outputs["pitch"])
    o["defl_RL"] = float(ours.outputs["defl_RL"])
    e = {k: float(ex.outputs[k]) for k in keys}
    st = ex.static_summary()
    e["hull_height"] = st["hull_height"]
    e["pitch"] = st["pitch"]
    e["defl_RL"] = st["rear_travel_compression"][0]
    diff = {k: e[k] - o[k] for k in o}
    return {"ours": o, "exudyn": e, "diff": diff, "ours_residual": ours.static_residual(),
            "exudyn_newton_from": guess_dz}


#: constant-torque static cases (FL, FR, ML, MR) [N m] of plant-spec §3.6
TORQUE_CASES = {"-5 kN.m front": (-5000.0, -5000.0, 0.0, 0.0), "+3 kN.m all": (3000.0, 3000.0, 3000.0, 3000.0),
                "-5 kN.m all": (-5000.0, -5000.0, -5000.0, -5000.0)}


def ours_static_with_torque(tau) -> dict:
    """Our plant's static equilibrium with constant torques: Newton (``scipy.optimize.fsolve``) on q_ddot(q) = 0."""
    from scipy.optimize import fsolve

    from trailarm.plant.vehicle import Vehicle
    from trailarm.plant.vehicle_params import VehicleParams

    v = Vehicle(VehicleParams(tau_max=math.inf))

    def residual(q):
        return v.rhs(0.0, np.concatenate([q, np.zeros(9)]), list(tau))[9:]

    q, info, ier, msg = fsolve(residual, v.q0, xtol=1e-13, full_output=True)
    if ier != 1 or np.max(np.abs(residual(q))) > 1e-8:
        raise RuntimeError(f"our static equilibrium with tau = {tau} did not converge: {msg}")
    return {"arm_angles": [float(a) for a in q[3:7]], "heave": float(q[0]), "pitch": float(q[1]), "roll": float(q[2])}


def static_torque_comparison(cases: dict | None = None) -> dict:
    """Static equilibria with constant arm torques (plant-spec §3.6 cases), both plants."""
    from trailarm.plant.exudyn_vehicle import ExudynVehicle
    from trailarm.plant.vehicle_params import VehicleParams

    ex = ExudynVehicle(VehicleParams(tau_max=math.inf))
    out = {}
    for name, tau in (cases or TORQUE_CASES).items():
        o, e = ours_static_with_torque(tau), ex.static_with_torque(tau)
        out[name] = {"tau": list(tau), "ours": o, "exudyn": e,
                     "max_arm_diff": max(abs(a - b) for a, b in zip(o["arm_angles"], e["arm_angles"], strict=True))}
    return out


# ================================================================================================ modes
class _WheelPulse:
    """Road with one half-cosine pulse (height ``h``, length ``T`` in time) under one wheel, flat elsewhere.

    The wheel is picked by its axle delay and side, so it works with every plant that calls ``z_zdot(t, delay,
    side)``; the pulse starts at t = 0 at that wheel.
    """

    def __init__(self, delay: float, side: int, h: float, T: float, speed: float) -> None:
        self.delay, self.side, self.h, self.T, self.speed = delay, side, h, T, speed

    def z_zdot(self, t: float, delay: float = 0.0, side: int = 0) -> tuple[float, float]:
        if side != self.side or abs(delay - self.delay) > 1e-9 or not (0.0 <= t <= self.T):
            return 0.0, 0.0
        w = 2.0 * math.pi / self.T
        return 0.5 * self.h * (1.0 - math.cos(w * t)), 0.5 * self.h * w * math.sin(w * t)


#: road pulses under the rear wheels (the rear axle has no actuator), (side, height m)
_ROAD_PULSES = {"RL": (0, 0.005), "RR": (1, 0.005)}
_ID_SPEED = 10.0  # m/s, only sets the axle delays that pick the rear wheels


def free_responses(kind: str, amplitude: float = 300.0, pulse: float = 0.02, duration: float = 3.0,
                   patterns: tuple[str, ...] = tuple(_PULSES) + tuple(_ROAD_PULSES)) -> tuple[np.ndarray, float]:
    """Free responses of one plant after short pulses, one experiment per pattern.

    Torque patterns (:data:`_PULSES`): torque ``amplitude * pattern`` for ``pulse`` seconds from rest at the static
    state, then zero, flat road.  Road patterns (``"RL"``, ``"RR"``): a 5 mm half-cosine of ``pulse`` seconds under
    that rear wheel only.  The identification outputs (heave, pitch, roll, arm angles, rear deflections, relative to
    the static values) are recorded every 1 ms from the end of the pulse for ``duration`` seconds.

    Returns
    -------
    responses : ndarray, shape (n_experiments, n_samples, 9)
    dt : float
        Sample step [s] (1e-3).
    """
    dt = BASE_STEP
    n_pulse = int(round(pulse / dt))
    n_free = int(round(duration / dt))
    out = []
    from trailarm.plant.vehicle_params import VehicleParams

    xs = VehicleParams().x_axles
    rear_delay = (xs[0] - xs[2]) / _ID_SPEED
    for name in patterns:
        if name in _ROAD_PULSES:
            side, height = _ROAD_PULSES[name]
            plant = make_plant(kind, road=_WheelPulse(rear_delay, side, height, pulse, _ID_SPEED), speed=_ID_SPEED)
            tau = [0.0, 0.0, 0.0, 0.0]
        else:
            plant = make_plant(kind)
            tau = [amplitude * v for v in _PULSES[name]]
        base = np.array([plant.outputs[k] for k in _ID_OUTPUTS])
        t = 0.0
        for k in range(n_pulse):
            plant.step(k * dt, dt, tau)
        t = n_pulse * dt
        rec = [np.array([plant.outputs[k] for k in _ID_OUTPUTS]) - base]
        for k in range(n_free - 1):
            plant.step(t + k * dt, dt, [0.0, 0.0, 0.0, 0.0])
            rec.append(np.array([plant.outputs[k2] for k2 in _ID_OUTPUTS]) - base)
        out.append(np.array(rec))
    return np.array(out), dt


def era_modes(responses: np.ndarray, dt: float, order: int = 18, decimate: int = 5, rows: int = 60) -> list[dict]:
    """Modes (frequency, damping, shape) from free responses by the eigensystem realisation algorithm.

    The free responses ``y_j(k) = C A^k x0_j`` of the experiments j are the Markov parameters of a system with
    ``B = [x0_1 ... x0_r]``; a block Hankel matrix of them, truncated SVD to ``order`` states, gives A and C
    (Juang & Pappa 1985).

    Parameters
    ----------
    responses : ndarray (r, n, m)
    dt : float
        Sample step of ``responses`` [s].
    order : int
        Model order (2 x degrees of freedom).
    decimate : int
        Keep every ``decimate``-th sample (the modes of interest are < 10 Hz).
    rows : int
        Block rows of the Hankel matrix.

    Returns
    -------
    list of dict
        One entry per complex-conjugate pair (and real mode): ``f_hz``, ``zeta``, ``shape`` (complex, the 9 outputs).
    """
    y = responses[:, ::decimate, :]
    r, n, m = y.shape
    h = dt * decimate
    # scale every output to comparable size (metres at the wheel / hull edge)
    scale = _output_scale()
    y = y * scale[None, None, :]
    cols = n - rows - 1
    if cols < rows:
        raise ValueError("era_modes: responses too short for the Hankel size; record longer or reduce rows")

    def hankel(shift: int) -> np.ndarray:
        H = np.empty((rows * m, cols * r))
        for i in range(rows):
            block = y[:, i + shift:i + shift + cols, :]  # (r, cols, m)
            H[i * m:(i + 1) * m, :] = block.transpose(2, 1, 0).reshape(m, cols * r)
        return H

    H0, H1 = hankel(0), hankel(1)
    U, s, Vt = np.linalg.svd(H0, full_matrices=False)
    U, s, Vt = U[:, :order], s[:order], Vt[:order, :]
    Sih = np.diag(1.0 / np.sqrt(s))
    A = Sih @ U.T @ H1 @ Vt.T @ Sih
    C = (U @ np.diag(np.sqrt(s)))[:m, :]
    lam, V = np.linalg.eig(A)
    modes = []
    for k, z in enumerate(lam):
        if z.imag < -1e-12:
            continue  # keep one of each pair
        sc = np.log(z) / h
        wn = abs(sc)
        if wn == 0.0:
            continue
        shape = (C @ V[:, k]) / scale
        modes.append({"f_hz": wn / (2.0 * math.pi), "zeta": -sc.real / wn, "shape": shape,
                      "energy": float(np.linalg.norm(C @ V[:, k]))})
    return modes


def _output_scale() -> np.ndarray:
    """Output scale to metres: hull z; pitch x half wheelbase; roll x half track; arms x L_a; rear deflections."""
    from trailarm.plant.vehicle_params import VehicleParams

    p = VehicleParams()
    half_base = 0.5 * (p.x_axles[0] - p.x_axles[2])
    return np.array([1.0, half_base, p.half_track] + [p.arm.L_a] * 4 + [1.0, 1.0])


def classify(modes: list[dict], split_hz: float = 3.0) -> dict[str, list[dict]]:
    """Sort identified modes into heave / pitch / roll (below ``split_hz``: the largest of the scaled hull
    components z, theta x half wheelbase, phi x half track) and arm / rear wheel hop (above: arm angles x L_a vs rear
    deflections)."""
    scale = _output_scale()
    groups: dict[str, list[dict]] = {n: [] for n in MODE_NAMES}
    for md in modes:
        if not (0.2 < md["f_hz"] < 30.0) or not (0.0 < md["zeta"] < 0.9):
            continue  # drift / noise / overdamped realisation artefacts
        mag = np.abs(md["shape"]) * scale
        if md["f_hz"] < split_hz:
            k = int(np.argmax(mag[:3]))
            name = ("heave", "pitch", "roll")[k]
            dom = mag[k] / max(mag[:3].sum(), 1e-300)
        else:
            arm, rear = mag[3:7].max(), mag[7:9].max()
            name = "arm hop" if arm >= rear else "rear hop"
            dom = max(arm, rear) / max(mag[3:9].sum(), 1e-300)
        groups[name].append({**md, "dominance": float(dom)})
    return groups


def jacobian_modes() -> list[dict]:
    """Eigenvalues of our plant's numerical Jacobian at the static state (tau = 0, flat road, c_s = c1 only)."""
    from trailarm.plant.vehicle import Vehicle

    v = Vehicle()
    x0 = v.x
    f0 = v.rhs(0.0, x0.tolist(), [0.0] * 4)
    n = len(x0)
    Jm = np.empty((n, n))
    for k in range(n):
        e = 1e-7 * max(1.0, abs(x0[k]))
        xp = x0.copy()
        xp[k] += e
        xm = x0.copy()
        xm[k] -= e
        Jm[:, k] = (v.rhs(0.0, xp.tolist(), [0.0] * 4) - v.rhs(0.0, xm.tolist(), [0.0] * 4)) / (2.0 * e)
    del f0
    lam, V = np.linalg.eig(Jm)
    modes = []
    for k, s in enumerate(lam):
        if s.imag <= 0.0:
            continue
        wn = abs(s)
        q = V[:9, k]
        # the identification outputs in the state's terms: z, theta, phi, a1..a4, rear deflection = -s
        shape = np.array([q[0], q[1], q[2], q[3], q[4], q[5], q[6], -q[7], -q[8]])
        modes.append({"f_hz": wn / (2.0 * math.pi), "zeta": -s.real / wn, "shape": shape, "energy": 1.0})
    return modes


def summarise(groups: dict[str, list[dict]]) -> dict[str, dict]:
    """One (frequency, damping) per mode group: the most dominant member; wheel hops: mean over the group."""
    out = {}
    for name, items in groups.items():
        if not items:
            continue
        if name in ("arm hop", "rear hop"):
            # the (near-)repeated hop modes of the four arms / two rear wheels: the most wheel-dominated ones
            top = sorted(items, key=lambda m: m["dominance"], reverse=True)[: 4 if name == "arm hop" else 2]
            f = float(np.median([m["f_hz"] for m in top]))
            z = float(np.median([m["zeta"] for m in top]))
            out[name] = {"f_hz": f, "zeta": z, "n": len(top),
                         "f_range": (float(min(m["f_hz"] for m in top)), float(max(m["f_hz"] for m in top)))}
        else:
            best = max(items, key=lambda m: m["dominance"])
            out[name] = {"f_hz": best["f_hz"], "zeta": best["zeta"], "n": len(items)}
    return out


def mode_comparison(amplitude: float = 300.0, duration: float = 3.0) -> dict:
    """Linear modes of both plants by the same ERA procedure, plus our plant's Jacobian eigenvalues.

    Returns
    -------
    dict
        ``{"ours": {mode: {f_hz, zeta}}, "exudyn": {...}, "ours_jacobian": {...}, "settings": {...}}``.
    """
    result: dict[str, Any] = {"settings": {"amplitude_Nm": amplitude, "pulse_s": 0.02, "duration_s": duration,
                           "patterns": list(_PULSES) + list(_ROAD_PULSES), "method": "ERA, order 18, 200 Hz"}}
    for kind in ("ours", "exudyn"):
        resp, dt = free_responses(kind, amplitude=amplitude, duration=duration)
        result[kind] = summarise(classify(era_modes(resp, dt)))
    result["ours_jacobian"] = summarise(classify(jacobian_modes()))
    return result


# ================================================================================================ passive roads
@dataclass(frozen=True)
class PassiveRun:
    case: str
    plant: str
    rms: dict[str, float]
    peak: dict[str, float]


def passive_run(kind: str, case_name: str, stop_time: float | None = None, road_mode: str = "space") -> PassiveRun:
    """One paper road case without control on one plant, in-process; ISO 2631-1 weighted RMS and peaks.

    The road is the report's: ``make_road(case.road_kind, h=0.04, mode=road_mode, speed=case.speed)``.
    """
    from trailarm.plant.roads import make_road
    from trailarm.study.cases import CASES, SIGNALS
    from trailarm.study.ride import ride_metrics

    case = CASES[case_name]
    T = case.stop_time if stop_time is None else float(stop_time)
    road = make_road(case.road_kind, h=0.04, mode=road_mode, speed=case.speed)
    plant = make_plant(kind, road=road, speed=case.speed)
    n = int(round(T / BASE_STEP))
    cols = {out: [plant.outputs[out]] for out, _, _ in SIGNALS.values()}
    for k in range(n):
        plant.step(k * BASE_STEP, BASE_STEP, [0.0, 0.0, 0.0, 0.0])
        for out in cols:
            cols[out].append(plant.outputs[out])
    rms, pk = {}, {}
    for sig, (out, w, kf) in SIGNALS.items():
        m = ride_metrics(np.array(cols[out]), 1000.0, w, k=kf)
        rms[sig] = float(m["weighted_rms"])
        pk[sig] = float(m["peak"])
    return PassiveRun(case_name, kind, rms, pk)


def passive_comparison(cases: list[str] | None = None, stop_time: float | None = None) -> dict:
    """Passive weighted RMS of both plants on the paper's road cases (``study.cases.CASES``)."""
    from trailarm.study.cases import CASES

    out = {}
    for name in cases or list(CASES):
        o = passive_run("ours", name, stop_time)
        e = passive_run("exudyn", name, stop_time)
        out[name] = {"ours": o.rms, "exudyn": e.rms, "ours_peak": o.peak, "exudyn_peak": e.peak,
                     "rel_diff": {s: (e.rms[s] - o.rms[s]) / o.rms[s] for s in o.rms}}
    return out


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    return obj


def main(argv: list[str] | None = None) -> int:
    """``python -m trailarm.study.plant_crossval [--out out/plants.json]``: all three comparisons."""
    import argparse
    import json
    import os
    import time

    from trailarm.study.paths import OUT

    ap = argparse.ArgumentParser(description="cross-validation of our plant and the Exudyn plant")
    ap.add_argument("--out", default=str(OUT / "plants.json"))
    ap.add_argument("--only", default="static,modes,passive")
    args = ap.parse_args(argv)
    res: dict = {}
    for part in args.only.split(","):
        t0 = time.perf_counter()
        if part == "static":
            res["static"] = static_comparison()
            res["static_torque"] = static_torque_comparison()
        elif part == "modes":
            res["modes"] = mode_comparison()
        elif part == "passive":
            res["passive"] = passive_comparison()
        else:
            raise SystemExit(f"unknown part {part!r}; use static, modes, passive")
        res.setdefault("wall_s", {})[part] = time.perf_counter() - t0
        print(f"{part}: {res['wall_s'][part]:.1f} s", flush=True)
    out = _jsonable(res)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    tmp = args.out + ".partial"
    with open(tmp, "w") as fh:
        json.dump(out, fh, indent=1)
    os.replace(tmp, args.out)
    print(json.dumps(out, indent=1)[:6000])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
