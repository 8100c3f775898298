"""Test FMU: scripted source. After n steps: y = offset + n, count = n, flag = (n odd); t_comm is the raw
currentCommunicationPoint of the last doStep. Scripted failures: discard (logged) at step ``discard_at``, an uncaught
exception (fmi2Fatal) at step ``fatal_at``."""

from TstSource_impl.fmus.layer import TrailarmSlave


class TstSource(TrailarmSlave):
    """Outputs that only depend on the number of steps taken (no inputs)."""

    description = "scripted source test FMU"

    def __init__(self, **kw):
        super().__init__(**kw)
        self.add_real("step", "parameter", "s", "fixed communication step", start=1e-3)
        self.add_real("offset", "parameter", "1", "y at t0", start=0.0)
        self.add_integer("discard_at", "parameter", "step index whose doStep is discarded (-1: never)", start=-1)
        self.add_integer("fatal_at", "parameter", "step index whose doStep raises (fmi2Fatal; -1: never)", start=-1)
        self.add_real("y", "output", "1", "offset + number of steps taken")
        self.add_integer("count", "output", "number of steps taken")
        self.add_boolean("flag", "output", "number of steps taken is odd")
        self.add_real("t_comm", "output", "s", "currentCommunicationPoint of the last doStep (start time before)")

    def setup_experiment(self, start_time, stop_time, tolerance):
        super().setup_experiment(start_time, stop_time, tolerance)
        self.t_comm = start_time

    def build_model(self):
        self.fixed_step = self.step
        self.y, self.count, self.flag = self.offset, 0, False

    def do_step(self, current_time, step_size):
        if self._n_steps == self.fatal_at:
            raise RuntimeError(f"scripted fatal error at step {self._n_steps}")
        self.t_comm = current_time
        return super().do_step(current_time, step_size)

    def advance(self, t, h):
        n = self._n_steps
        if n == self.discard_at:
            raise RuntimeError(f"scripted discard at step {n}")
        self.y, self.count, self.flag = self.offset + (n + 1), n + 1, (n + 1) % 2 == 1
