"""Stability margins of an ALQ channel's loop at the torque input, on the linearised corner (issue 18 item 1).

What is analysed is the *shipped code*, not a re-derivation of it: the channel (``controller.channel.AlqChannel``,
the same bits as the native C port) is linearised numerically about its operating point -- every state of its
observer bank, integrator, reference filters and estimator filters, and its three inputs (arm angle, acceleration,
the applied torque it reads back) are perturbed by central differences of one ``step``. With ``gamma = 0`` (the
shipped vehicle default; for γ > 0, as in quarter_car.ssp, this is the frozen-θ̂ loop at θ0) and ``tau_max = inf``
the channel is affine on its interpolation segment (eq. 2) up to the tanh of eq. 4 / the anchored velocity, so the
Jacobian is its exact discrete-time state-space model (rounding only). The reference switch is forced every
sample (in operation ``r`` moves every sample, so ``F`` fires every step; controller-review §2).

Plant: the corner's full quarter-car linearisation (``plant.quarter_car.linearize``: body and arm, tyre, the
wheel-hop mode and the arm-locked zero pair), the strut damping linearised by describing function over a range of
strut speeds (0.05-0.5 m/s) and over the held-out plant variations (payload +-25 % of the corner's body share,
gas precharge +-20 %, damping x0.5/x2/x4, tyre stiffness +-20 %), discretised exactly (ZOH) at the 1 ms step.
The outputs the channel reads at t_k are the arm angle and the body acceleration, which -- as in the plant --
carries the direct torque feed-through of the torque held over [t_{k-1}, t_k) (the reaction on the hull). The
vehicle channels read the driver-seat / mid-hull acceleration; on the corner model this is the body acceleration
above the wheel (a corner approximation of the vehicle, stated in the table header). Actuator: the plant's own
model (plant.realism.Actuator): transport delay of whole steps, first-order lag with the step-mean torque.

Loop at the torque input: broken at the command, ``L(z) = -(channel response to the plant's outputs and to the
applied torque it reads back) * actuator``; negative feedback, so the closed loop is ``1/(1 + L)``. Reported per
channel and linearisation: gain margin (smallest |dB| over every phase crossover, so a conditionally stable loop
reports its lower margin too), phase margin (smallest over every gain crossover) and the crossover frequency,
delay margin (``min PM_i/w_i``, cross-checked by the exact discrete closed loop with whole-step extra delays), the
largest first-order lag ``T_crit`` that keeps the closed loop stable (scanned 0-100 ms in 1 ms, then bisected),
the smallest torque-rate limit as the equivalent lag ``R_min = tau_ref / T_crit`` (issue 18: a rate limit R acts
like a lag of about tau_max/R) and the closed-loop poles (continuous equivalents ``ln z / dt``; the slowest-decaying
one is reported) with the ideal and the nominal real actuator (lag 15 ms, delay 1 ms).
"""

from __future__ import annotations

from trailarm.study.margins.analysis import LoopMargins, loop_margins, margins_of, vehicle_margins
from trailarm.study.margins.lti import (
    NOMINAL_ACTUATOR,
    PLANT_VARIATIONS,
    STRUT_SPEEDS,
    TARGETS,
    TAU_REF,
    MarginsError,
    actuator_lti,
    channel_lti,
    channel_path,
    closed_loop_matrix,
    open_loop,
    plant_lti,
    vehicle_lti,
    vehicle_open_loop,
)
from trailarm.study.margins.settings import (
    ChannelSetting,
    analyse,
    channel_settings,
    format_table,
    main,
    plot_loops,
    shipped_settings,
    with_overrides,
)

__all__ = [
    "TARGETS", "STRUT_SPEEDS", "PLANT_VARIATIONS", "ChannelSetting", "LoopMargins", "MarginsError",
    "channel_lti", "channel_path", "plant_lti", "vehicle_lti", "vehicle_open_loop", "vehicle_margins", "margins_of",
    "actuator_lti", "open_loop", "closed_loop_matrix", "loop_margins", "with_overrides",
    "channel_settings", "shipped_settings", "analyse", "format_table", "plot_loops", "NOMINAL_ACTUATOR", "TAU_REF",
    "main",
]

