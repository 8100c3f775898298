"""The adaptive LQ (ALQ) trailing-arm controller of Jung & Lee, one SISO channel per actuated arm (plain Python,
no FMI; numpy-only at run time). See controller/README.md and control-spec §1-§3."""

from .channel import AlqChannel, AlqChannelState
from .params import DEFAULT_THETA0, AlqParams

__all__ = ["AlqChannel", "AlqChannelState", "AlqParams", "DEFAULT_THETA0"]
