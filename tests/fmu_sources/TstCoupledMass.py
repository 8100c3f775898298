"""Test FMU: mass m attached by a spring k to a moving anchor at x1 (input, held over the step).

m x2'' = -k (x2 - x1); integrated exactly for constant x1. Output F = k (x2 - x1) is the spring force on the anchor:
it depends instantly on x1 (direct feedthrough) and is refreshed whenever x1 is set."""

import math

from TstCoupledMass_impl.fmus.layer import TrailarmSlave


class TstCoupledMass(TrailarmSlave):
    """Second half of a two-mass oscillator (displacement in, force out)."""

    description = "mass on a coupling spring to a moving anchor, displacement input (exact ZOH integration)"

    def __init__(self, **kw):
        self._x1 = 0.0
        self.x2 = 0.0
        self.k = 2.0
        super().__init__(**kw)
        self.add_real("step", "parameter", "s", "fixed communication step", start=1e-3)
        self.add_real("m", "parameter", "kg", "mass", start=1.0)
        self.add_real("k", "parameter", "N/m", "coupling spring stiffness", start=2.0)
        self.add_real("x0", "parameter", "m", "initial displacement", start=0.0)
        self.add_real("v0", "parameter", "m/s", "initial velocity", start=0.0)
        self.add_real("x1", "input", "m", "anchor displacement", start=0.0)
        self.add_real("F", "output", "N", "spring force on the anchor, k*(x2 - x1)", depends_on=["x1"])
        self.add_real("x2", "output", "m", "displacement")
        self.add_real("v2", "output", "m/s", "velocity")

    @property
    def x1(self):
        return self._x1

    @x1.setter
    def x1(self, value):
        self._x1 = value
        self.F = self.k * (self.x2 - value)

    def build_model(self):
        if not (self.m > 0 and self.k > 0 and self.step > 0):
            raise ValueError(f"m, k and step must be > 0 (got m={self.m}, k={self.k}, step={self.step})")
        self.fixed_step = self.step
        self.x2, self.v2 = self.x0, self.v0
        self.F = self.k * (self.x2 - self.x1)

    def advance(self, t, h):
        w = math.sqrt(self.k / self.m)
        c, s = math.cos(w * h), math.sin(w * h)
        dx = self.x2 - self.x1
        self.x2, self.v2 = self.x1 + dx * c + self.v2 / w * s, -dx * w * s + self.v2 * c
        self.F = self.k * (self.x2 - self.x1)
