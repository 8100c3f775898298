"""The adaptive LQ (ALQ) trailing-arm controller of Jung & Lee, one SISO channel per actuated arm (plain Python,
no FMI; numpy-only at run time). See controller/README.md and control-spec §1-§3.

* :mod:`.channel` -- :class:`AlqChannel`, one channel (estimator, LQ gain, observer bank, reference, limits);
* :mod:`.params` -- :class:`AlqParams`, its validated parameters;
* :mod:`.model`, :mod:`.lq`, :mod:`.observer`, :mod:`.reference`, :mod:`.linalg` -- the channel's parts;
* :mod:`.design` -- offline design of the initial model θ0 from a plant (scipy; not re-exported here and never bundled
  into an FMU: import it from ``trailarm.controller.design``).

Example::

    from trailarm.controller import AlqChannel, AlqParams

    channel = AlqChannel(AlqParams())
"""

from .channel import AlqChannel, AlqChannelState
from .params import DEFAULT_THETA0, GAIN_UPDATES, MODES, REFERENCE_FORMS, AlqParams

__all__ = ["AlqChannel", "AlqChannelState", "AlqParams", "DEFAULT_THETA0", "GAIN_UPDATES", "MODES", "REFERENCE_FORMS"]
