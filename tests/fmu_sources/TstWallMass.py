"""Test FMU: mass m on a spring k to a wall, driven by an external force F (held over the step).

m x'' = -k x + F. Each step is integrated exactly for constant F:
x(t+h) = xe + (x - xe) cos(w h) + v/w sin(w h), v(t+h) = -(x - xe) w sin(w h) + v cos(w h), w = sqrt(k/m), xe = F/k.
Outputs x, v do not depend instantly on F."""

import math

from TstWallMass_impl.fmus.layer import TrailarmSlave


class TstWallMass(TrailarmSlave):
    """First half of a two-mass oscillator (force in, displacement out)."""

    description = "mass on a wall spring, force input (exact ZOH integration)"

    def __init__(self, **kw):
        super().__init__(**kw)
        self.add_real("step", "parameter", "s", "fixed communication step", start=1e-3)
        self.add_real("m", "parameter", "kg", "mass", start=1.0)
        self.add_real("k", "parameter", "N/m", "wall spring stiffness", start=4.0)
        self.add_real("x0", "parameter", "m", "initial displacement", start=1.0)
        self.add_real("v0", "parameter", "m/s", "initial velocity", start=0.0)
        self.add_real("F", "input", "N", "external force on the mass", start=0.0)
        self.add_real("x", "output", "m", "displacement")
        self.add_real("v", "output", "m/s", "velocity")

    def build_model(self):
        if not (self.m > 0 and self.k > 0 and self.step > 0):
            raise ValueError(f"m, k and step must be > 0 (got m={self.m}, k={self.k}, step={self.step})")
        self.fixed_step = self.step
        self.x, self.v = self.x0, self.v0

    def advance(self, t, h):
        w = math.sqrt(self.k / self.m)
        xe = self.F / self.k
        c, s = math.cos(w * h), math.sin(w * h)
        dx = self.x - xe
        self.x, self.v = xe + dx * c + self.v / w * s, -dx * w * s + self.v * c
