"""Test FMU: pass-through y = u, yi = ui, yb = ub (all direct feedthrough, refreshed whenever an input is set)."""

from TstPass_impl.fmus.layer import TrailarmSlave


class TstPass(TrailarmSlave):
    """A pure coupling element: each output equals its input at the same instant (zero internal delay)."""

    description = "pass-through test element (Real, Integer, Boolean)"

    def __init__(self, **kw):
        self._u, self._ui, self._ub = 0.0, 0, False
        super().__init__(**kw)
        self.add_real("step", "parameter", "s", "fixed communication step", start=1e-3)
        self.add_real("u", "input", "m", "Real input", start=0.0)
        self.add_integer("ui", "input", "Integer input", start=0)
        self.add_boolean("ub", "input", "Boolean input", start=False)
        self.add_real("y", "output", "m", "y = u", depends_on=["u"])
        self.add_integer("yi", "output", "yi = ui", depends_on=["ui"])
        self.add_boolean("yb", "output", "yb = ub", depends_on=["ub"])

    # inputs refresh their outputs on set, so that fixed points can be iterated in initialization mode
    @property
    def u(self):
        return self._u

    @u.setter
    def u(self, value):
        self._u = value
        self.y = value

    @property
    def ui(self):
        return self._ui

    @ui.setter
    def ui(self, value):
        self._ui = value
        self.yi = value

    @property
    def ub(self):
        return self._ub

    @ub.setter
    def ub(self, value):
        self._ub = value
        self.yb = value

    def build_model(self):
        if not self.step > 0:
            raise ValueError(f"step must be > 0 s (got {self.step})")
        self.fixed_step = self.step
        self.y, self.yi, self.yb = self.u, self.ui, self.ub

    def advance(self, t, h):
        self.y, self.yi, self.yb = self.u, self.ui, self.ub
