"""Test FMU: echoes its parameters (Real, Integer, Boolean, String) to outputs; ``a_enter`` is the value ``a`` had when
fmi2EnterInitializationMode was called, to prove that bindings are applied before initialization."""

from TstParams_impl.fmus.layer import TrailarmSlave


class TstParams(TrailarmSlave):
    """Parameter echo (no inputs)."""

    description = "parameter echo test FMU"

    def __init__(self, **kw):
        super().__init__(**kw)
        for name in ("a", "b", "c", "d"):
            self.add_real(name, "parameter", "m", f"parameter {name}", start=0.0)
        self.add_integer("n", "parameter", "Integer parameter", start=0)
        self.add_boolean("flag", "parameter", "Boolean parameter", start=False)
        self.add_string("label", "String parameter", start="")
        self.add_real("tuned", "parameter", "1", "tunable parameter", start=0.0, variability="tunable")
        for name in ("a", "b", "c", "d"):
            self.add_real(f"{name}_out", "output", "m", f"echo of {name}")
        self.add_integer("n_out", "output", "echo of n")
        self.add_boolean("flag_out", "output", "echo of flag")
        self.add_integer("label_len", "output", "length of label")
        self.add_real("tuned_out", "output", "1", "echo of tuned (refreshed every step)")
        self.add_real("a_enter", "output", "m", "value of a at fmi2EnterInitializationMode")

    def enter_initialization_mode(self):
        self.a_enter = self.a
        super().enter_initialization_mode()

    def build_model(self):
        self.a_out, self.b_out, self.c_out, self.d_out = self.a, self.b, self.c, self.d
        self.n_out, self.flag_out, self.label_len = self.n, self.flag, len(self.label)
        self.tuned_out = self.tuned

    def advance(self, t, h):
        self.tuned_out = self.tuned
