"""Test FMU of the FMU layer: y = k*u with direct feedthrough (inputs_changed), a fixed step, a hidden counter."""

from LyrFeed_impl.fmus.layer import TrailarmSlave


class LyrFeed(TrailarmSlave):
    description = "feedthrough gain for the FMU-layer tests"

    def __init__(self, **kw):
        super().__init__(**kw)
        self.add_real("k", "parameter", "1", "gain (> 0)", start=2.0)
        self.add_real("u", "input", "m", "input signal")
        self.add_real("y", "output", "m", "k*u, direct feedthrough", depends_on=["u"])
        self.add_real("steps", "output", "1", "communication steps taken (hidden counter)")
        self._count = 0

    def build_model(self):
        if not self.k > 0:
            raise ValueError(f"LyrFeed.k must be > 0 (got {self.k}); 100% sure")
        self._count = 0
        self.inputs_changed()
        self.steps = 0.0

    def inputs_changed(self):
        self.y = self.k * self.u

    def advance(self, t, h):
        if self.u < -1e6:
            raise RuntimeError("u below -1e6: 50% of the time this is a test of % escaping")
        self._count += 1
        self.steps = float(self._count)
        self.y = self.k * self.u

    def model_state(self):
        return self._count

    def set_model_state(self, state):
        self._count = state
        self.steps = float(state)
