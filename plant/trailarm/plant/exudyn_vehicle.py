"""The six-wheel vehicle of plant-spec §3 rebuilt as a multibody system in Exudyn: a second, independent plant.

Nothing of :mod:`.vehicle` (the 9-DOF Kane model) is used: no generalised coordinates, no Jacobians, no arm-angle
kinematics.  The model is built from the same *parameters* (:class:`.vehicle_params.VehicleParams` and its static
design: strut precharges, rear preload, pivot positions) and the same *force laws* (:mod:`.elements`: polytropic gas,
bleed + quadratic orifice, point tyre without tension, one-sided end stops, torque limit), and Exudyn's engine supplies
the kinematics and dynamics.

Bodies (redundant coordinates, Tait-Bryan nodes ``NodeRigidBodyRxyz``; world frame x forward, y left, z up, ground
at z = 0):

* hull: rigid body (mass ``M_s``, inertias ``I_xx``, ``I_yy``; ``I_zz = I_xx + I_yy`` [A], yaw is held), held in x, y
  and yaw by a generic joint to the ground (constant speed, no surge/sway/yaw: plant-spec §3.2 "Neglected");
* four trailing arms FL FR ML MR: one rigid body each (arm + lower strut part + wheel: mass ``m_arm + m_w`` at the
  combined CG on the arm line, inertia of the slender arm ``I_arm_cg`` about both transverse axes plus the point-mass
  terms of arm and wheel about the combined CG), on a revolute joint (axis hull y) at the pivot;
* the hydropneumatic strut of each arm: a force element between the hull mount U and the arm mount D, length and
  rate from the engine's marker positions and velocities, force from :func:`.elements.strut_force`;
* actuator and end stops of each arm: equal and opposite torques about the joint axis on arm and hull; the arm
  angle for the stops is the angle of the engine's pivot -> wheel-centre line below the hull x-y plane;
* rear double A-arm (RL, RR): an upright (wheel carrier with the wheel, mass ``m_r``) held by a lower and an upper
  A-arm of two massless links each and a tie rod -- five distance constraints to the hull, equal parallel arms, so
  the upright translates on a circle; a vertical coil-over (wheel rate, preload, bump/rebound damping, stops of
  :class:`.vehicle_params.RearCornerParams`) between the hull and the lower ball joint;
* tyres: radial point contacts at the wheel centres, vertical force ``max(0, k_t delta + c_t delta_dot)`` for
  ``delta = z_r - (Z_W - R0) > 0``, else 0 (lift-off), from :func:`.elements.tyre_force`; the road under each wheel
  from :mod:`.roads` with the axle delays.

Rear geometry that the parameter set does not give is :class:`RearGeometry` ([A] values).

Forces enter as Exudyn loads with Python user functions: per residual evaluation one function per corner computes
the corner's elements from the engine's marker kinematics and returns the force on the unsprung body at the wheel
centre; a torque load on the same body returns the moment of the strut about the wheel centre plus actuator and
stop; two loads at the hull CG return the sum of the reactions.  Their Jacobian is not given to the Newton solver,
which converges to the same implicit solution (at h = 1 ms the iteration matrix is dominated by M/(beta h^2); full
Newton with the engine's Jacobian per iteration takes as many iterations).

Stepping (co-simulation, :meth:`ExudynVehicle.step`): Exudyn's implicit generalized-alpha integrator over each
communication step with the inputs held, in the pattern of ``exudyn.artificialIntelligence``: set start and end
time, ``InitializeSolverInitialConditions``, ``SolveSteps``, copy the state to the initial configuration.  The
initial state is the engine's own static equilibrium (Exudyn's static solver, system-wide numerical Jacobian),
not the design state of :mod:`.vehicle`.

Actuator (issue 18): the realism parameters ``actuator_lag``, ``actuator_rate_max`` and ``actuator_delay`` of
:class:`.realism.Realism` act between the saturated command and the applied torque exactly as in
:class:`.vehicle.Vehicle` -- the same :class:`.realism.Actuator` object, stepped once per communication step, its
step-mean torque held over the step.  The other realism parameters (sensors, plant variations) are not modelled
here and are refused.

``exudyn`` is imported lazily (constructing a model needs it; importing this module does not).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import TrailarmError
from ..validate import nonnegative, positive
from .elements import StrutVolumeError, saturate, stop_torque, strut_force, tyre_force
from .realism import Actuator, Realism
from .roads import FlatRoad, axle_delays
from .vehicle import ARM_CORNERS, CORNERS
from .vehicle import OUTPUT_UNITS as _VEHICLE_UNITS
from .vehicle_params import VehicleParams, design_vehicle

__all__ = ["ExudynVehicle", "ExudynVehicleError", "RearGeometry", "exudyn_available", "OUTPUT_NAMES",
           "OUTPUT_UNITS"]


#: The outputs this model computes, in order (the interface of plant.vehicle.Vehicle / Vehicle.fmu at the time of
#: writing; units taken from there).  Listed explicitly so that an output added to the Kane model later is not
#: silently exported as a constant by VehicleExudyn.fmu (tests/test_exudyn_fmu.py compares the two interfaces).
OUTPUT_NAMES: tuple[str, ...] = tuple(
    [f"a_{c}" for c in ARM_CORNERS] + [f"adot_{c}" for c in ARM_CORNERS]
    + ["acc_driver", "acc_driver_full", "acc_hull_mid", "acc_heave", "acc_crew", "acc_pitch", "acc_roll",
       "heave", "pitch", "roll"]
    + [f"defl_{c}" for c in CORNERS] + [f"tyre_{c}" for c in CORNERS] + [f"contact_{c}" for c in CORNERS]
    + [f"p_{c}" for c in ARM_CORNERS] + [f"stroke_{c}" for c in ARM_CORNERS] + [f"tau_app_{c}" for c in ARM_CORNERS]
    + [f"power_{c}" for c in ARM_CORNERS] + [f"road_{c}" for c in CORNERS] + ["driver_z", "crew_z"]
    # the controllers' inputs of vehicle.ssp (issue 10): true hull velocity above each active wheel (skyhook), and
    # the measured signals, which equal the true ones here (this model has no sensor realism)
    + [f"vel_body_{c}" for c in ARM_CORNERS] + [f"a_meas_{c}" for c in ARM_CORNERS]
    + ["acc_meas_driver", "acc_meas_hull_mid"]
)
#: Output name -> unit.
OUTPUT_UNITS: dict[str, str] = {name: _VEHICLE_UNITS[name] for name in OUTPUT_NAMES}


class ExudynVehicleError(TrailarmError, RuntimeError):
    """The Exudyn engine failed (Newton did not converge, static solve failed, non-finite state)."""


def exudyn_available() -> bool:
    """True if the ``exudyn`` package can be imported."""
    try:
        import exudyn  # noqa: F401
    except ImportError:
        return False
    return True


def _import_exudyn():
    try:
        import exudyn
        import exudyn.itemInterface as items
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "the Exudyn vehicle needs the exudyn package: pip install 'trailarm[exudyn]' (or pip install exudyn)"
        ) from exc
    return exudyn, items


@dataclass(frozen=True, slots=True)
class RearGeometry:
    """Geometry of the rear double A-arm that :class:`.vehicle_params.RearCornerParams` does not give ([A] values).

    Equal, parallel arms (the upright translates on a circle of radius ``arm_length``; no camber change).  Offsets
    are from the static wheel centre in the corner's y-z plane, ``inboard`` towards the vehicle centre line.
    """

    arm_length: float = 0.45  # [m] lower arm and upper link, inner pivot -> ball joint
    ball_inboard: float = 0.12  # [m] ball joints inboard of the wheel centre
    lower_ball_dz: float = -0.18  # [m] lower ball joint below the wheel centre
    upper_ball_dz: float = 0.22  # [m] upper ball joint above the wheel centre
    a_arm_base: float = 0.40  # [m] distance between the two inner pivots of each A-arm (along x)
    tie_rod_dx: float = 0.15  # [m] tie rod (toe link) behind the wheel centre, parallel to the arms
    I_upright: float = 15.0  # [kg m^2] upright + wheel inertia about each axis (spin is not modelled)
    spring_height: float = 0.50  # [m] coil-over top mount above the lower ball joint (spring vertical at rest)

    def __post_init__(self) -> None:
        c = "RearGeometry"
        positive(c, "arm_length", self.arm_length, "m")
        nonnegative(c, "ball_inboard", self.ball_inboard, "m")
        positive(c, "a_arm_base", self.a_arm_base, "m")
        positive(c, "tie_rod_dx", self.tie_rod_dx, "m")
        positive(c, "I_upright", self.I_upright, "kg m^2")
        positive(c, "spring_height", self.spring_height, "m")
        if not self.lower_ball_dz < self.upper_ball_dz:
            raise ValueError(f"RearGeometry.lower_ball_dz < RearGeometry.upper_ball_dz required (got "
                             f"{self.lower_ball_dz!r}, {self.upper_ball_dz!r})")


def _axis_matrix(z_axis: Sequence[float], x_axis: Sequence[float]) -> np.ndarray:
    """Rotation matrix whose columns are the frame axes (x, y = z cross x, z) in body coordinates."""
    z = np.asarray(z_axis, dtype=float)
    x = np.asarray(x_axis, dtype=float)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


class ExudynVehicle:
    """Six-wheel vehicle of plant-spec §3 as an Exudyn multibody system, stepped for a 1 kHz co-simulation.

    Parameters
    ----------
    params : VehicleParams, optional
        Parameter set (default plant-spec §4.2).  Only parameters are read: masses, inertias, geometry, the
        strut design (precharge) and the rear preload of :func:`.vehicle_params.design_vehicle`.
    road : Road, optional
        ``z_zdot(t, delay, side)`` road (:mod:`.roads`); None = flat.
    speed : float, optional
        Speed for the axle delays [m/s]; default ``road.speed``.
    rear : RearGeometry, optional
        Rear double A-arm geometry.
    h : float, optional
        Integrator step inside a communication step [s] (default 1 ms: one generalized-alpha step per 1 ms step).
    spectral_radius : float, optional
        Generalized-alpha spectral radius rho_inf (1 = no numerical damping; Exudyn's default 0.9).
    static_guess_dz : float, optional
        Start Exudyn's static solver from the design configuration moved vertically by this much [m] (|dz| < 0.1;
        cross-validation: the engine must find the equilibrium itself).
    realism : Realism, optional
        Actuator realism (``actuator_lag``, ``actuator_rate_max``, ``actuator_delay``; the module docstring); the
        sensor and plant-variation fields must keep their defaults.  Default: the ideal actuator.

    Attributes
    ----------
    mbs : exudyn.MainSystem
        The engine's system (bodies, joints, loads).
    design : VehicleDesign
        The static design whose parameters (strut precharge, rear preload, pivot positions) the model uses.
    t : float
        Time of the current state [s].
    outputs : dict
        Output name -> value at the current state (names and units of :data:`.vehicle.OUTPUT_UNITS`).

    Notes
    -----
    After construction the model is at rest in the engine's static equilibrium (flat road, tau = 0); ``reset``
    returns there.  ``step(t, dt, tau_cmd)``, ``get_state``/``set_state`` (exact replay), ``static_summary``,
    ``static_with_torque`` are the interface; :class:`.vehicle.Vehicle` has the same ``step``/``outputs``.
    """

    def __init__(self, params: VehicleParams | None = None, road: Any = None, speed: float | None = None,
                 rear: RearGeometry | None = None, h: float = 1e-3, spectral_radius: float = 0.9,
                 static_guess_dz: float = 0.0, realism: Realism | None = None) -> None:
        if realism is None:
            realism = Realism()
        if not isinstance(realism, Realism):
            raise ValueError(f"ExudynVehicle.realism must be a plant.realism.Realism (got {realism!r})")
        if not (realism.ideal_sensors and realism.nominal_plant and realism.acc_noise_rms == 0.0):
            extra = sorted(k for k, v in realism.as_dict().items()
                           if not k.startswith("actuator_") and k not in ("sensor_seed", "payload_x")
                           and v != getattr(Realism(), k))
            raise ValueError(f"ExudynVehicle models the actuator realism only (actuator_lag, actuator_rate_max, "
                             f"actuator_delay); remove {extra} or use plant.vehicle.Vehicle")
        self.realism = realism
        self._actuator = None if realism.ideal_actuator else Actuator(4, realism)
        if params is None:
            params = VehicleParams()
        if not isinstance(params, VehicleParams):
            raise ValueError(f"ExudynVehicle.params must be a VehicleParams (got {params!r})")
        if rear is None:
            rear = RearGeometry()
        if not isinstance(rear, RearGeometry):
            raise ValueError(f"ExudynVehicle.rear must be a RearGeometry (got {rear!r})")
        if road is not None and not callable(getattr(road, "z_zdot", None)):
            raise ValueError(f"ExudynVehicle.road must have a z_zdot(t, delay, side) method or be None (got {road!r})")
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0.0):
            raise ValueError(f"ExudynVehicle.h must be a finite step > 0 s (got {h!r})")
        if not (isinstance(spectral_radius, (int, float)) and 0.0 <= spectral_radius <= 1.0):
            raise ValueError(f"ExudynVehicle.spectral_radius must be in [0, 1] (got {spectral_radius!r})")
        if not (isinstance(static_guess_dz, (int, float)) and abs(static_guess_dz) < 0.1):
            raise ValueError(f"ExudynVehicle.static_guess_dz must be a number, |dz| < 0.1 m (got {static_guess_dz!r})")
        self._guess_dz = float(static_guess_dz)
        self.params = params
        self.rear = rear
        self.h = float(h)
        self.spectral_radius = float(spectral_radius)
        self.road = None if isinstance(road, FlatRoad) else road
        if speed is None:
            speed = getattr(road, "speed", None)
            if speed is None and self.road is not None:
                raise ValueError("ExudynVehicle.speed is needed for the axle delays: give speed= or a road with .speed")
        if speed is not None and not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0.0):
            raise ValueError(f"ExudynVehicle.speed must be a finite speed > 0 m/s (got {speed!r})")
        self.speed = None if speed is None else float(speed)
        self.design = design_vehicle(params)
        delays = (0.0, 0.0, 0.0) if self.speed is None else axle_delays(params.x_axles, self.speed)
        self.delays = tuple(delays)
        self._wheel_road = tuple((delays[k // 2], k % 2) for k in range(6))  # (delay, side) FL FR ML MR RL RR
        self._tau = [0.0, 0.0, 0.0, 0.0]
        self._build()
        self._solve_static()
        self.reset()

    # ------------------------------------------------------------------------------------------------ model
    def _build(self) -> None:
        exu, it = _import_exudyn()
        self._exu = exu
        p, d = self.params, self.design
        arm, rp, rg = p.arm, p.rear, self.rear
        g = p.g
        SC = exu.SystemContainer()
        mbs = SC.AddSystem()
        self._SC, self.mbs = SC, mbs
        hcg = p.h_cg
        yt = p.half_track

        def rigid(mass, inertia6, position):
            node = mbs.AddNode(it.NodeRigidBodyRxyz(referenceCoordinates=list(position) + [0.0, 0.0, 0.0],
                                                    initialCoordinates=[0.0, 0.0, self._guess_dz, 0.0, 0.0, 0.0]))
            body = mbs.AddObject(it.ObjectRigidBody(nodeNumber=node, mass=mass, inertia=list(inertia6)))
            mbs.AddLoad(it.LoadMassProportional(markerNumber=mbs.AddMarker(it.MarkerBodyMass(bodyNumber=body)),
                                                loadVector=[0.0, 0.0, -g]))
            return node, body

        def pos_marker(body, local):
            return mbs.AddMarker(it.MarkerBodyPosition(bodyNumber=body, localPosition=[float(v) for v in local]))

        def rigid_marker(body, local, rotation=None):
            if rotation is None:
                return mbs.AddMarker(it.MarkerBodyRigid(bodyNumber=body, localPosition=[float(v) for v in local]))
            ht = exu.HT().Set(rotation=np.asarray(rotation, dtype=float), translation=np.asarray(local, dtype=float))
            return mbs.AddMarker(it.MarkerBodyRigid(bodyNumber=body, localHT=ht))

        ground = mbs.AddObject(it.ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
        self._ground = ground
        # ---- hull
        Ms = p.M_s
        self._n_hull, self._b_hull = rigid(Ms, [p.I_xx, p.I_yy, p.I_xx + p.I_yy, 0.0, 0.0, 0.0], [0.0, 0.0, hcg])
        hull = self._b_hull
        m_g = rigid_marker(ground, [0.0, 0.0, hcg])
        m_h = rigid_marker(hull, [0.0, 0.0, 0.0])
        mbs.AddObject(it.ObjectJointGeneric(markerNumbers=[m_g, m_h], constrainedAxes=[1, 1, 0, 0, 0, 1]))
        # ---- trailing arms
        a0 = arm.a0
        u = np.array([-math.cos(a0), 0.0, -math.sin(a0)])  # pivot -> wheel centre at a0 (hull frame)
        nrm = np.array([-math.sin(a0), 0.0, math.cos(a0)])  # arm-fixed "up" direction
        geo = d.geometry
        m0 = arm.m_arm + arm.m_w
        r_c = arm.first_moment / m0  # combined CG along the arm line
        I_perp = arm.I_arm_cg + arm.m_arm * (arm.r_arm - r_c) ** 2 + arm.m_w * (arm.L_a - r_c) ** 2
        I_ax = 1e-3 * I_perp  # about the arm line (slender arm, point-mass wheel; the joint holds it anyway)
        J = I_perp * (np.eye(3) - np.outer(u, u)) + I_ax * np.outer(u, u)
        inertia6 = [J[0, 0], J[1, 1], J[2, 2], J[1, 2], J[0, 2], J[0, 1]]
        joint_y = _axis_matrix([0.0, 1.0, 0.0], [1.0, 0.0, 0.0])  # joint z along the hull y axis
        self._arms = []
        for i, c in enumerate(ARM_CORNERS):
            axle, side = i // 2, i % 2
            y = yt if side == 0 else -yt
            xP, zP = d.pivots[axle]
            P = np.array([xP, y, zP])  # pivot, hull frame (origin at the hull CG)
            cg = P + r_c * u
            node, body = rigid(m0, inertia6, [cg[0], cg[1], cg[2] + hcg])
            mbs.AddObject(it.ObjectJointRevoluteZ(markerNumbers=[rigid_marker(hull, P, joint_y),
                                                                 rigid_marker(body, P - cg, joint_y)]))
            W_loc = (arm.L_a - r_c) * u  # wheel centre, arm frame (origin at the arm CG)
            D_loc = (geo.xi_D - r_c) * u + geo.eta_D * nrm
            U_hull = P + np.array([geo.x_U, 0.0, geo.z_U])
            sd = d.strut_front if axle == 0 else d.strut_mid
            mk = {"W": pos_marker(body, W_loc), "D": pos_marker(body, D_loc), "Wr": rigid_marker(body, W_loc)}
            self._arms.append({"corner": c, "node": node, "body": body, "markers": mk, "strut": sd, "y": y,
                               "P": P, "U_hull": U_hull})
        # ---- rear double A-arms
        self._rears = []
        m_up = rp.m_r  # the A-arms are massless links: the upright carries the whole unsprung mass
        xr, zw0 = p.x_axles[2], d.z_wheel0[2]
        for j, c in enumerate(CORNERS[4:]):
            y = yt if j == 0 else -yt
            inward = -1.0 if y > 0 else 1.0  # towards the centre line
            Wc = np.array([xr, y, zw0])  # static wheel centre, hull frame
            Bl = Wc + np.array([0.0, inward * rg.ball_inboard, rg.lower_ball_dz])
            Bu = Wc + np.array([0.0, inward * rg.ball_inboard, rg.upper_ball_dz])
            Pl = Bl + np.array([0.0, inward * rg.arm_length, 0.0])  # lower arm inner pivot (hull)
            Pu = Bu + np.array([0.0, inward * rg.arm_length, 0.0])  # upper link inner pivot (hull)
            n_up, b_up = rigid(m_up, [rg.I_upright] * 3 + [0.0, 0.0, 0.0], [Wc[0], Wc[1], Wc[2] + hcg])
            # each A-arm = two massless links (its front and rear legs) from the hull to its ball joint, plus the
            # tie rod (toe link): five distance constraints leave the upright one degree of freedom (wheel travel)
            L = rg.arm_length
            half_base = 0.5 * rg.a_arm_base
            for ball, inner in ((Bl, Pl), (Bu, Pu)):
                for dx in (-half_base, half_base):
                    hull_pt = inner + np.array([dx, 0.0, 0.0])
                    mbs.AddObject(it.ObjectConnectorDistance(
                        markerNumbers=[pos_marker(hull, hull_pt), pos_marker(b_up, ball - Wc)],
                        distance=float(np.linalg.norm(ball - hull_pt))))
            tie_up = Wc + np.array([-rg.tie_rod_dx, inward * rg.ball_inboard, 0.0])
            tie_hull = tie_up + np.array([0.0, inward * L, 0.0])
            mbs.AddObject(it.ObjectConnectorDistance(markerNumbers=[pos_marker(hull, tie_hull),
                                                                    pos_marker(b_up, tie_up - Wc)], distance=L))
            top = Bl + np.array([0.0, 0.0, rg.spring_height])
            mk = {"W": pos_marker(b_up, [0.0, 0.0, 0.0]), "B": pos_marker(b_up, Bl - Wc),
                  "Wr": rigid_marker(b_up, [0.0, 0.0, 0.0])}
            self._rears.append({"corner": c, "node": n_up, "body": b_up, "markers": mk, "y": y,
                                "Wc": Wc, "top": top})
        self._add_force_elements()
        mbs.Assemble()
        self._setup_solver()

    def _add_force_elements(self) -> None:
        """The force elements as Exudyn loads with Python user functions.

        Per residual evaluation: the first load of each corner (its force on the unsprung body at the wheel centre)
        computes the whole corner from the engine's marker kinematics -- tyre, strut or coil-over, actuator and stop
        -- and caches the results; the corner's torque load on the same body returns the moment of the strut (or
        coil-over) force about the wheel centre plus the actuator and stop torques; two loads at the hull CG, last in
        the list, return the sum of every corner's reactions on the hull (forces and their moments about the CG).
        Equal and opposite by construction; Exudyn evaluates loads in their order, single-threaded.
        """
        exu, it = _import_exudyn()
        mbs = self.mbs
        p, d = self.params, self.design
        arm, tyre, rp = p.arm, p.tyre, p.rear
        OVT = exu.OutputVariableType
        POS, VEL = OVT.Position, OVT.Velocity
        RMAT, OMEGA = OVT.RotationMatrix, OVT.AngularVelocity
        get_m = mbs.GetMarkerOutput
        get_n = mbs.GetNodeOutput
        hull_node = self._n_hull
        k_t, c_t, R0 = tyre.k_t, tyre.c_t, tyre.R0
        tau_max = p.tau_max
        road_fn = self._road_at
        zero3 = [0.0, 0.0, 0.0]
        # per corner: (force on body, torque on body, record) of the last evaluation
        self._cache: list[Any] = [None] * 6
        cache = self._cache
        hull_state = [None]  # the engine's hull pose of the current evaluation (fetched by the first corner)
        hull_acc = [0.0] * 6  # reactions on the hull of the current evaluation: force, torque about the CG (world)

        def hull_point(hp, hv, A, w, b):
            """World position and velocity of the hull-fixed point b (hull frame) from the engine's hull pose."""
            rx = A[0] * b[0] + A[1] * b[1] + A[2] * b[2]
            ry = A[3] * b[0] + A[4] * b[1] + A[5] * b[2]
            rz = A[6] * b[0] + A[7] * b[1] + A[8] * b[2]
            return ((hp[0] + rx, hp[1] + ry, hp[2] + rz),
                    (hv[0] + w[1] * rz - w[2] * ry, hv[1] + w[2] * rx - w[0] * rz, hv[2] + w[0] * ry - w[1] * rx),
                    (rx, ry, rz))

        def add_reaction(fx, fy, fz, arm_x, arm_y, arm_z, tx=0.0, ty=0.0, tz=0.0):
            """Add force (fx, fy, fz) acting on the hull at CG + arm, and a pure torque, to the hull sums."""
            h = hull_acc
            h[0] += fx
            h[1] += fy
            h[2] += fz
            h[3] += arm_y * fz - arm_z * fy + tx
            h[4] += arm_z * fx - arm_x * fz + ty
            h[5] += arm_x * fy - arm_y * fx + tz

        def arm_corner(i: int):
            a_ = self._arms[i]
            mW, mD = a_["markers"]["W"], a_["markers"]["D"]
            sd = a_["strut"]
            arm_node = a_["node"]
            alo, ahi, kst, cst = arm.a_stop_lo, arm.a_stop_hi, arm.k_stop, arm.c_stop
            delay, side = self._wheel_road[i]
            U_loc, P_loc = a_["U_hull"], a_["P"]
            first = i == 0

            def primary(mbs_, t, load):
                if first:  # one fetch of the engine's hull pose per residual evaluation; reset the hull sums
                    hull_state[0] = (get_n(hull_node, POS).tolist(), get_n(hull_node, VEL).tolist(),
                                     get_n(hull_node, RMAT).tolist(), get_n(hull_node, OMEGA).tolist())
                    hull_acc[:] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                hp, hv, A, wh = hull_state[0]
                W = get_m(mW, POS).tolist()
                Wv = get_m(mW, VEL).tolist()
                D = get_m(mD, POS).tolist()
                Dv = get_m(mD, VEL).tolist()
                wa = get_n(arm_node, OMEGA).tolist()
                U, Uv, Ur = hull_point(hp, hv, A, wh, U_loc)
                P, _, _ = hull_point(hp, hv, A, wh, P_loc)
                # tyre: radial point contact below the wheel centre
                zr, zrd = road_fn(t, delay, side)
                Ft = tyre_force(zr - (W[2] - R0), zrd - Wv[2], k_t, c_t)
                # strut between the engine's mount points (F_s > 0 pushes D away from U)
                rx, ry, rz = D[0] - U[0], D[1] - U[1], D[2] - U[2]
                ln = math.sqrt(rx * rx + ry * ry + rz * rz)
                ldot = (rx * (Dv[0] - Uv[0]) + ry * (Dv[1] - Uv[1]) + rz * (Dv[2] - Uv[2])) / ln
                Fs, pg = strut_force(ln, ldot, sd)
                f = Fs / ln
                fx, fy, fz = f * rx, f * ry, f * rz  # on the arm at D
                # arm angle: pivot -> wheel-centre line below the hull x-y plane (hull frame components)
                dx, dy, dz = W[0] - P[0], W[1] - P[1], W[2] - P[2]
                hx = A[0] * dx + A[3] * dy + A[6] * dz
                hz = A[2] * dx + A[5] * dy + A[8] * dz
                a = math.atan2(-hz, -hx)
                ex, ey, ez = -A[1], -A[4], -A[7]  # joint axis along which a grows: hull -y, world components
                ady = ex * (wa[0] - wh[0]) + ey * (wa[1] - wh[1]) + ez * (wa[2] - wh[2])
                tau = saturate(self._tau[i], tau_max)
                T = tau + stop_torque(a, ady, alo, ahi, kst, cst)
                # on the arm: tyre + strut at the wheel centre, strut moment about it, actuator + stop torque
                qx, qy, qz = D[0] - W[0], D[1] - W[1], D[2] - W[2]
                force = [fx, fy, Ft + fz]
                torque = [qy * fz - qz * fy + T * ex, qz * fx - qx * fz + T * ey, qx * fy - qy * fx + T * ez]
                # on the hull: strut reaction at U, actuator / stop reaction
                add_reaction(-fx, -fy, -fz, Ur[0], Ur[1], Ur[2], -T * ex, -T * ey, -T * ez)
                cache[i] = (force, torque, (Ft, zr, pg, ln, a, ady, tau))
                return force

            def arm_torque(mbs_, t, load):
                return cache[i][1]

            return primary, arm_torque

        Fr0 = d.rear_preload
        kr, crb, crr = rp.k_r, rp.c_r_bump, rp.c_r_reb
        slo, shi, krs = rp.s_lo, rp.s_hi, rp.k_rstop
        spring_len0 = self.rear.spring_height

        def rear_corner(j: int):
            r_ = self._rears[j]
            mW, mB = r_["markers"]["W"], r_["markers"]["B"]
            T_loc = r_["top"]
            delay, side = self._wheel_road[4 + j]
            idx = 4 + j

            def primary(mbs_, t, load):
                hp, hv, A, wh = hull_state[0]
                W = get_m(mW, POS).tolist()
                Wv = get_m(mW, VEL).tolist()
                B = get_m(mB, POS).tolist()
                Bv = get_m(mB, VEL).tolist()
                Tp, Tv, Tr = hull_point(hp, hv, A, wh, T_loc)
                zr, zrd = road_fn(t, delay, side)
                Ft = tyre_force(zr - (W[2] - R0), zrd - Wv[2], k_t, c_t)
                rx, ry, rz = B[0] - Tp[0], B[1] - Tp[1], B[2] - Tp[2]
                ln = math.sqrt(rx * rx + ry * ry + rz * rz)
                sdot = (rx * (Bv[0] - Tv[0]) + ry * (Bv[1] - Tv[1]) + rz * (Bv[2] - Tv[2])) / ln
                s = ln - spring_len0  # travel, + = extension
                Fr = Fr0 - kr * s - (crr if sdot > 0.0 else crb) * sdot + stop_torque(s, sdot, slo, shi, krs, 0.0)
                f = Fr / ln  # Fr > 0 pushes the lower ball joint away from the hull mount
                fx, fy, fz = f * rx, f * ry, f * rz
                qx, qy, qz = B[0] - W[0], B[1] - W[1], B[2] - W[2]
                force = [fx, fy, Ft + fz]
                torque = [qy * fz - qz * fy, qz * fx - qx * fz, qx * fy - qy * fx]
                add_reaction(-fx, -fy, -fz, Tr[0], Tr[1], Tr[2])
                cache[idx] = (force, torque, (Ft, zr, s, sdot))
                return force

            def upright_torque(mbs_, t, load):
                return cache[idx][1]

            return primary, upright_torque

        self._primaries = []
        self._uf_error: BaseException | None = None

        def guarded(fn):
            # an exception inside a user function is swallowed by the engine (it reports a failed step): keep it,
            # so that the step's error names the cause (e.g. StrutVolumeError)
            def wrapper(mbs_, t, load):
                try:
                    return fn(mbs_, t, load)
                except Exception as exc:
                    if self._uf_error is None:
                        self._uf_error = exc
                    raise
            return wrapper

        corners = [arm_corner(i) for i in range(len(self._arms))] + [rear_corner(j) for j in range(len(self._rears))]
        for k, (primary, torque_fn) in enumerate(corners):
            primary = guarded(primary)
            self._primaries.append(primary)
            m_w = self._arms[k]["markers"]["Wr"] if k < 4 else self._rears[k - 4]["markers"]["Wr"]
            mbs.AddLoad(it.LoadForceVector(markerNumber=m_w, loadVector=zero3, loadVectorUserFunction=primary))
            mbs.AddLoad(it.LoadTorqueVector(markerNumber=m_w, loadVector=zero3, bodyFixed=False,
                                            loadVectorUserFunction=torque_fn))
        m_hull = mbs.AddMarker(it.MarkerBodyRigid(bodyNumber=self._b_hull, localPosition=[0.0, 0.0, 0.0]))
        mbs.AddLoad(it.LoadForceVector(markerNumber=m_hull, loadVector=zero3,
                                       loadVectorUserFunction=lambda mbs_, t, load: hull_acc[:3]))
        mbs.AddLoad(it.LoadTorqueVector(markerNumber=m_hull, loadVector=zero3, bodyFixed=False,
                                        loadVectorUserFunction=lambda mbs_, t, load: hull_acc[3:]))

    def _road_at(self, t: float, delay: float, side: int) -> tuple[float, float]:
        road = self.road
        if road is None:
            return 0.0, 0.0
        return road.z_zdot(t, delay, side)

    # ------------------------------------------------------------------------------------------------ solver
    def _settings(self):
        exu = self._exu
        ss = exu.SimulationSettings()
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = 1e30
        ss.timeIntegration.verboseMode = 0
        ss.staticSolver.verboseMode = 0
        ss.parallel.numberOfThreads = 1  # the per-corner load cache relies on the sequential load order
        ss.timeIntegration.generalizedAlpha.spectralRadius = self.spectral_radius
        ss.timeIntegration.numberOfSteps = 1
        ss.timeIntegration.endTime = self.h
        # Newton tolerances: the residual is reduced 1e5-fold or to 1e-3 per coordinate (~3 iterations per step);
        # on the bump this changes the outputs by < 5e-5 m/s2 against 1e-10, far below the integrator's own error
        # at 1 ms (7.6e-4 m/s2 against 0.25 ms steps)
        ss.timeIntegration.newton.relativeTolerance = 1e-5
        ss.timeIntegration.newton.absoluteTolerance = 1e-3
        ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = False  # q_ddot is carried over
        ss.linearSolver.solverType = exu.LinearSolverType.EigenDense
        ss.timeIntegration.adaptiveStep = False
        ss.linearSolver.ignoreSingularJacobian = False
        return ss

    def _setup_solver(self) -> None:
        self._ss = self._settings()

    def _solve_static(self) -> None:
        """Static equilibrium on a flat road with zero torque, by Exudyn's static solver (system-wide numerical
        Jacobian, so the user-function forces contribute their stiffness)."""
        exu = self._exu
        mbs = self.mbs
        ss = self._settings()
        st = ss.staticSolver
        st.newton.numericalDifferentiation.doSystemWideDifferentiation = True
        st.newton.relativeTolerance = 1e-12
        st.newton.absoluteTolerance = 1e-9
        st.newton.maxIterations = 50
        st.numberOfLoadSteps = 1
        st.useLoadFactor = False
        st.adaptiveStep = True
        road, tau = self.road, list(self._tau)
        self.road, self._tau = None, [0.0, 0.0, 0.0, 0.0]
        try:
            solver = exu.MainSolverStatic()
            ok = solver.SolveSystem(mbs, ss)
        except Exception as exc:  # noqa: BLE001 - any engine failure becomes one clear error
            raise ExudynVehicleError(f"Exudyn static equilibrium failed: {exc}") from exc
        finally:
            self.road, self._tau = road, tau
        if not ok:
            raise ExudynVehicleError(f"Exudyn static equilibrium did not converge: {solver.GetErrorString()}")
        state = mbs.systemData.GetSystemState(configuration=exu.ConfigurationType.Current)
        self._static_state = [np.array(s, dtype=float).copy() for s in state]
        n2 = len(self._static_state[0])
        self._static_state[1] = np.zeros(n2)  # at rest
        mbs.systemData.SetSystemState(systemStateList=self._static_state, configuration=exu.ConfigurationType.Initial)
        mbs.systemData.SetSystemState(systemStateList=self._static_state, configuration=exu.ConfigurationType.Current)
        self._static_ref = self._hull_pose()
        self.t = 0.0
        self._evaluate_corners()
        self._rear_s0 = [self._cache[4 + j][2][2] for j in range(2)]
        self._static_arm_angles = [self._cache[i][2][4] for i in range(4)]
        self._static_pressures = [self._cache[i][2][2] for i in range(4)]
        self._static_tyre = [self._cache[i][2][0] for i in range(4)] + [self._cache[4 + j][2][0] for j in range(2)]

    # ------------------------------------------------------------------------------------------------ stepping
    def reset(self, t: float = 0.0) -> None:
        """Return to the engine's static equilibrium at rest, tau = 0, time ``t``."""
        exu = self._exu
        mbs = self.mbs
        self._tau = [0.0, 0.0, 0.0, 0.0]
        self._tau_app = [0.0, 0.0, 0.0, 0.0]
        if self._actuator is not None:
            self._actuator.reset()
        cfg = exu.ConfigurationType
        mbs.systemData.SetSystemState(systemStateList=self._static_state, configuration=cfg.Initial)
        mbs.systemData.SetODE2Coordinates_tt(coordinates=np.zeros(len(self._static_state[0])),
                                             configuration=cfg.Initial)
        self.t = float(t)
        self._solver = exu.MainSolverImplicitSecondOrder()
        ss = self._ss
        ss.timeIntegration.startTime = self.t
        ss.timeIntegration.endTime = self.t + self.h
        try:
            self._solver.InitializeSolver(mbs, ss)
        except Exception as exc:  # noqa: BLE001
            raise ExudynVehicleError(f"Exudyn solver initialisation failed: {exc}") from exc
        self._solver.it.currentTime = self.t
        mbs.systemData.SetSystemState(systemStateList=self._static_state, configuration=cfg.Current)
        mbs.systemData.SetODE2Coordinates_tt(coordinates=np.zeros(len(self._static_state[0])),
                                             configuration=cfg.Current)  # at rest in equilibrium
        mbs.systemData.SetTime(self.t)
        self._update_outputs(evaluate=True)

    def _advance_engine(self, t: float, dt: float) -> None:
        exu = self._exu
        mbs = self.mbs
        ss = self._ss
        solver = self._solver
        n = max(1, int(round(dt / self.h)))
        hs = dt / n
        cfg = exu.ConfigurationType
        sd = mbs.systemData
        for k in range(n):
            t0 = t + k * hs
            ss.timeIntegration.startTime = t0
            ss.timeIntegration.endTime = t0 + hs
            ss.timeIntegration.numberOfSteps = 1
            self._uf_error = None
            try:
                solver.InitializeSolverInitialConditions(mbs, ss)
                ok = solver.SolveSteps(mbs, ss)
            except Exception as exc:  # noqa: BLE001
                ok, engine_msg = False, f"{type(exc).__name__}: {exc}"
            else:
                engine_msg = solver.GetErrorString() if not ok else ""
            if not ok:
                cause = self._uf_error
                if isinstance(cause, StrutVolumeError):
                    raise StrutVolumeError(f"at t = {t0!r} s: {cause}") from cause
                detail = f"; cause in a force element: {type(cause).__name__}: {cause}" if cause is not None else ""
                raise ExudynVehicleError(f"Exudyn step at t = {t0!r} s failed: {engine_msg}{detail}") from cause
            state = sd.GetSystemState()
            sd.SetSystemState(systemStateList=state, configuration=cfg.Initial)
            sd.SetODE2Coordinates_tt(coordinates=sd.GetODE2Coordinates_tt(), configuration=cfg.Initial)

    def step(self, t: float, dt: float, tau_cmd: Sequence[float]) -> None:
        """Advance from ``t`` to ``t + dt`` with the torque commands held; outputs at the end of the step.

        Raises
        ------
        ValueError
            Bad dt or tau_cmd (not 4 numbers, NaN).
        StrutVolumeError
            A strut bottomed out.
        ExudynVehicleError
            The engine failed (Newton divergence, non-finite state).
        """
        t = float(t)
        dt = float(dt)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"ExudynVehicle.step: dt must be a finite step > 0 s (got {dt!r})")
        if len(tau_cmd) != 4:
            raise ValueError(f"tau_cmd must hold 4 torques (FL, FR, ML, MR) [N m] (got {len(tau_cmd)})")
        tau = [saturate(float(v), self.params.tau_max) for v in tau_cmd]
        if self._actuator is not None:  # delay -> rate-limited lag, the step-mean torque (plant.realism.Actuator)
            tau = self._actuator.apply(tau, dt)
            self._tau = list(tau)  # within +-tau_max: the force elements' saturation leaves it unchanged
        else:
            self._tau = [float(v) for v in tau_cmd]
        self._tau_app = tau
        self._advance_engine(t, dt)
        self.t = t + dt
        q = self.mbs.systemData.GetODE2Coordinates()
        if not np.all(np.isfinite(q)):
            raise ExudynVehicleError(f"Exudyn state became non-finite at t = {self.t!r} s")
        self._update_outputs()

    def static_summary(self) -> dict:
        """The engine's static equilibrium (flat road, tau = 0): hull CG height [m], pitch and roll [rad] (world), arm
        angles [rad], strut pressures [Pa], rear spring travel relative to the design length (compression +) [m],
        tyre loads [N]."""
        z, pitch, roll, _, _ = self._static_ref
        return {"hull_height": z, "pitch": pitch, "roll": roll, "arm_angles": list(self._static_arm_angles),
                "pressures": list(self._static_pressures), "rear_travel_compression": [-s for s in self._rear_s0],
                "tyre_loads": list(self._static_tyre)}

    def static_with_torque(self, tau: Sequence[float]) -> dict:
        """Static equilibrium with constant arm torques ``tau`` (FL, FR, ML, MR) [N m] on a flat road, by Exudyn's
        static solver from the tau = 0 equilibrium; the model's own state is left unchanged.

        Returns
        -------
        dict
            ``arm_angles`` [rad], ``heave`` (hull CG height change) [m], ``pitch`` and ``roll`` [rad] relative to the
            tau = 0 equilibrium.
        """
        exu = self._exu
        mbs = self.mbs
        cfg = exu.ConfigurationType
        saved_tau, saved_road = list(self._tau), self.road
        state = [np.array(v, dtype=float).copy() for v in mbs.systemData.GetSystemState(configuration=cfg.Current)]
        init = [np.array(v, dtype=float).copy() for v in mbs.systemData.GetSystemState(configuration=cfg.Initial)]
        mbs.systemData.SetSystemState(systemStateList=self._static_state, configuration=cfg.Initial)
        ss = self._settings()
        st = ss.staticSolver
        st.newton.numericalDifferentiation.doSystemWideDifferentiation = True
        st.newton.relativeTolerance = 1e-12
        st.newton.absoluteTolerance = 1e-9
        st.newton.maxIterations = 50
        st.useLoadFactor = False
        st.adaptiveStep = True
        self._tau, self.road = [float(v) for v in tau], None
        try:
            solver = exu.MainSolverStatic()
            ok = solver.SolveSystem(mbs, ss)
            if not ok:
                raise ExudynVehicleError(f"Exudyn static equilibrium with tau = {tau} did not converge: "
                                         f"{solver.GetErrorString()}")
            self._evaluate_corners()
            z, pitch, roll, _, _ = self._hull_pose()
            z0, p0, r0, _, _ = self._static_ref
            out = {"arm_angles": [self._cache[i][2][4] for i in range(4)], "heave": z - z0, "pitch": pitch - p0,
                   "roll": roll - r0}
        finally:
            self._tau, self.road = saved_tau, saved_road
            mbs.systemData.SetSystemState(systemStateList=init, configuration=cfg.Initial)
            mbs.systemData.SetSystemState(systemStateList=state, configuration=cfg.Current)
            self._evaluate_corners()
        return out

    def get_state(self) -> tuple:
        """Snapshot of the complete model state: the engine's system state (coordinates, velocities, accelerations,
        algebraic and data coordinates), time, held input, outputs and element cache.

        Every step restarts the integrator from the initial configuration (the pattern of
        ``exudyn.artificialIntelligence``), so the snapshot is all the engine needs: :meth:`set_state` followed by
        the same steps reproduces the same bits.  (The generalized-alpha algorithmic accelerations are reset at every
        communication step by that pattern, in the original run as in the replay.)
        """
        exu = self._exu
        sd = self.mbs.systemData
        cfg = exu.ConfigurationType.Initial
        engine = tuple(np.array(v, dtype=float).copy() for v in sd.GetSystemState(configuration=cfg))
        acc = np.array(sd.GetODE2Coordinates_tt(configuration=cfg), dtype=float).copy()
        cache = tuple(None if c is None else tuple(tuple(x) for x in c) for c in self._cache)
        return (engine, acc, self.t, tuple(self._tau), tuple(getattr(self, "_tau_app", (0.0,) * 4)),
                dict(self._outputs), cache, None if self._actuator is None else self._actuator.get_state())

    def set_state(self, state: tuple) -> None:
        """Restore a snapshot of :meth:`get_state` (of a model with the same parameters and road)."""
        try:
            engine, acc, t, tau, tau_app, outputs, cache, act = state
        except (TypeError, ValueError):
            raise ValueError("ExudynVehicle.set_state: expected a snapshot of ExudynVehicle.get_state()") from None
        if len(engine) != len(self._static_state) or len(engine[0]) != len(self._static_state[0]):
            raise ValueError("ExudynVehicle.set_state: the snapshot is of a different model")
        exu = self._exu
        sd = self.mbs.systemData
        cfg = exu.ConfigurationType
        lists = [np.array(v, dtype=float) for v in engine]
        sd.SetSystemState(systemStateList=lists, configuration=cfg.Initial)
        sd.SetSystemState(systemStateList=lists, configuration=cfg.Current)
        sd.SetODE2Coordinates_tt(coordinates=np.array(acc, dtype=float), configuration=cfg.Initial)
        sd.SetODE2Coordinates_tt(coordinates=np.array(acc, dtype=float), configuration=cfg.Current)
        self.t = float(t)
        sd.SetTime(self.t)
        self._tau = [float(v) for v in tau]
        self._tau_app = [float(v) for v in tau_app]
        self._outputs = dict(outputs)
        self._cache[:] = [None if c is None else tuple(list(x) if isinstance(x, tuple) and len(x) == 3 else x
                                                       for x in c) for c in cache]
        if self._actuator is not None and act is not None:
            self._actuator.set_state(act)

    # ------------------------------------------------------------------------------------------------ outputs
    def _hull_pose(self) -> tuple[float, float, float, float, float]:
        exu = self._exu
        OVT = exu.OutputVariableType
        mbs = self.mbs
        pos = mbs.GetNodeOutput(self._n_hull, OVT.Position)
        A = mbs.GetNodeOutput(self._n_hull, OVT.RotationMatrix)
        p = self.params
        drv = mbs.GetObjectOutputBody(self._b_hull, OVT.Position, localPosition=list(p.driver_seat))
        crw = mbs.GetObjectOutputBody(self._b_hull, OVT.Position, localPosition=list(p.crew_seat))
        pitch = math.asin(max(-1.0, min(1.0, -A[6])))  # -(hull x axis, world z)
        roll = math.asin(max(-1.0, min(1.0, A[7])))  # hull y axis, world z
        return float(pos[2]), pitch, roll, float(drv[2]), float(crw[2])

    def _evaluate_corners(self) -> None:
        """Evaluate every corner's elements at the current state and time (fills the cache)."""
        mbs = self.mbs
        for i in range(6):
            self._primaries[i](mbs, self.t, 0)

    def _update_outputs(self, evaluate: bool = False) -> None:
        exu = self._exu
        OVT = exu.OutputVariableType
        mbs = self.mbs
        if evaluate or any(c is None for c in self._cache):
            self._evaluate_corners()
        p = self.params
        acc = mbs.GetNodeOutput(self._n_hull, OVT.Acceleration)
        alpha = mbs.GetNodeOutput(self._n_hull, OVT.AngularAcceleration)
        zdd, thdd, phdd = float(acc[2]), float(alpha[1]), float(alpha[0])
        xd = p.driver_seat[0]
        x_mid = p.x_axles[1]
        drv_acc = mbs.GetObjectOutputBody(self._b_hull, OVT.Acceleration, localPosition=list(p.driver_seat))
        crw_acc = mbs.GetObjectOutputBody(self._b_hull, OVT.Acceleration, localPosition=list(p.crew_seat))
        z, pitch, roll, dz, cz = self._hull_pose()
        z0, p0, r0, dz0, cz0 = self._static_ref
        out: dict[str, float] = {}
        tau_app = getattr(self, "_tau_app", [0.0, 0.0, 0.0, 0.0])
        L, s0 = p.arm.L_a, math.sin(p.arm.a0)
        arm_res = []
        for i, c in enumerate(ARM_CORNERS):
            Ft, zr, pg, ln, a, ady, tau = self._cache[i][2]
            arm_res.append((Ft, zr, pg, ln, a, ady))
            out[f"a_{c}"] = a
        for i, c in enumerate(ARM_CORNERS):
            out[f"adot_{c}"] = arm_res[i][5]
        out["acc_driver"] = zdd - xd * thdd
        out["acc_driver_full"] = float(drv_acc[2])
        out["acc_hull_mid"] = zdd - x_mid * thdd
        out["acc_heave"] = zdd
        out["acc_crew"] = float(crw_acc[2])
        out["acc_pitch"] = thdd
        out["acc_roll"] = phdd
        out["heave"] = z - z0
        out["pitch"] = pitch - p0
        out["roll"] = roll - r0
        for i, c in enumerate(ARM_CORNERS):
            out[f"defl_{c}"] = L * (s0 - math.sin(arm_res[i][4]))
        rear_res = [self._cache[4 + j][2] for j in range(2)]
        self._rear_travel = [r[2] for r in rear_res]
        for j, c in enumerate(CORNERS[4:]):
            out[f"defl_{c}"] = -(rear_res[j][2] - self._rear_s0[j])
        for i, c in enumerate(ARM_CORNERS):
            out[f"tyre_{c}"] = arm_res[i][0]
        for j, c in enumerate(CORNERS[4:]):
            out[f"tyre_{c}"] = rear_res[j][0]
        for i, c in enumerate(ARM_CORNERS):
            out[f"contact_{c}"] = 1.0 if arm_res[i][0] > 0.0 else 0.0
        for j, c in enumerate(CORNERS[4:]):
            out[f"contact_{c}"] = 1.0 if rear_res[j][0] > 0.0 else 0.0
        for i, c in enumerate(ARM_CORNERS):
            out[f"p_{c}"] = arm_res[i][2]
        for i, c in enumerate(ARM_CORNERS):
            sd = self._arms[i]["strut"]
            out[f"stroke_{c}"] = sd.l_s - arm_res[i][3]
        for i, c in enumerate(ARM_CORNERS):
            out[f"tau_app_{c}"] = tau_app[i]
        for i, c in enumerate(ARM_CORNERS):
            out[f"power_{c}"] = tau_app[i] * arm_res[i][5]
        for i, c in enumerate(ARM_CORNERS):
            out[f"road_{c}"] = arm_res[i][1]
        for j, c in enumerate(CORNERS[4:]):
            out[f"road_{c}"] = rear_res[j][1]
        out["driver_z"] = dz - dz0
        out["crew_z"] = cz - cz0
        for i, c in enumerate(ARM_CORNERS):  # hull point above the wheel: axle x, wheel-centre y (y left)
            above = [p.x_axles[i // 2], p.half_track if i % 2 == 0 else -p.half_track, 0.0]
            out[f"vel_body_{c}"] = float(mbs.GetObjectOutputBody(self._b_hull, OVT.Velocity, localPosition=above)[2])
        for c in ARM_CORNERS:
            out[f"a_meas_{c}"] = out[f"a_{c}"]
        out["acc_meas_driver"] = out["acc_driver"]
        out["acc_meas_hull_mid"] = out["acc_hull_mid"]
        self._outputs = out

    @property
    def outputs(self) -> dict[str, float]:
        """Outputs at the current state (names and units of :data:`.vehicle.OUTPUT_UNITS`)."""
        return self._outputs

    def __getattr__(self, name: str) -> float:
        outputs = self.__dict__.get("_outputs")
        if outputs is not None and name in outputs:
            return outputs[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
