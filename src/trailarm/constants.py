"""Constants shared by every layer (one definition each; dependency-free so the FMU build can bundle it).

The models and faces import it relatively (``from ..constants import BASE_STEP``), so a copy bundled into an FMU
under ``<Name>_impl`` resolves to that FMU's own copy.
"""

from __future__ import annotations

#: the models' fixed internal step and the master's base communication step [s] (1 kHz)
BASE_STEP: float = 1e-3
#: "no limit" for a limit parameter: an FMI start value cannot be infinite (tau_max = 1e30 means unlimited)
UNLIMITED: float = 1e30
#: the paper's road speeds [m/s]: 25 km/h (bump, ramp, sine) and 70 km/h (sine)
V_PAPER_LOW: float = 25.0 / 3.6
V_PAPER_HIGH: float = 70.0 / 3.6
#: the six corners of the 6x6 vehicle (front, middle, rear; left, right), in the vehicle's output order
CORNERS: tuple[str, ...] = ("FL", "FR", "ML", "MR", "RL", "RR")
#: the four actively torqued trailing arms (front and middle, left and right): the first four corners
ARM_CORNERS: tuple[str, ...] = CORNERS[:4]
