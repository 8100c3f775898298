"""Test FMU: static gain y = k*u (direct feedthrough), recomputed whenever u or k is set."""

from TstGain_impl.fmus.layer import TrailarmSlave


class TstGain(TrailarmSlave):
    """y = k*u; y is refreshed on every set of u/k so that initialization fixed points can be iterated."""

    def __init__(self, **kw):
        self._u = 0.0
        self._k = 2.0
        super().__init__(**kw)
        self.add_real("step", "parameter", "s", "fixed communication step", start=1e-3)
        self.add_real("k", "parameter", "1", "gain", start=2.0)
        self.add_real("u", "input", "m", "input signal", start=0.0)
        self.add_real("y", "output", "m", "k*u (direct feedthrough)", depends_on=["u"])

    @property
    def u(self):
        return self._u

    @u.setter
    def u(self, value):
        self._u = value
        self.y = self._k * value

    @property
    def k(self):
        return self._k

    @k.setter
    def k(self, value):
        self._k = value
        self.y = value * self._u

    def build_model(self):
        if not self.k > 0:
            raise ValueError(f"k must be > 0 (got {self.k})")
        self.fixed_step = self.step
        self.y = self.k * self.u

    def advance(self, t, h):
        self.y = self.k * self.u
