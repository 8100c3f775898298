"""Per-sample CPU cost of one AlqChannel in-process (target ≤ 25 µs median in CPython; numbers recorded in
controller/README.md).

Printed with ``pytest -s``. The assertion is deliberately loose (shared CI machines); the README gives the measured
values.
"""

import time

import numpy as np

from trailarm.controller.channel import AlqChannel
from trailarm.controller.params import AlqParams


def measure_step_cost(params: AlqParams, n: int = 12000, warmup: int = 1000) -> dict:
    """Median, mean and 99th percentile of ``AlqChannel.step`` wall time [µs] over ``n − warmup`` samples."""
    ch = AlqChannel(params)
    ch.reset(0.45)
    rng = np.random.default_rng(0)
    k = np.arange(n)
    ys = (0.45 + 0.02 * np.sin(0.01 * k) + 1e-3 * rng.normal(size=n)).tolist()
    accs = (0.5 * np.sin(0.007 * k)).tolist()
    pc = time.perf_counter_ns
    dts = []
    for y, acc in zip(ys, accs, strict=True):
        t0 = pc()
        ch.step(y, acc)
        dts.append(pc() - t0)
    us = np.asarray(dts[warmup:]) / 1e3
    return {"median": float(np.median(us)), "mean": float(np.mean(us)), "p99": float(np.percentile(us, 99))}


def test_step_cost():
    default = measure_step_cost(AlqParams())
    frozen = measure_step_cost(AlqParams(gain_update_steps=10**9))
    newton = measure_step_cost(AlqParams(gain_update="newton", gain_update_steps=1))
    print(
        f"\ndefault (ARE every 10): median {default['median']:.1f} mean {default['mean']:.1f} "
        f"p99 {default['p99']:.1f} us"
        f"\nno gain update:         median {frozen['median']:.1f} mean {frozen['mean']:.1f} us"
        f"\nNewton every sample:    median {newton['median']:.1f} mean {newton['mean']:.1f} us"
    )
    assert default["median"] < 100.0
    assert frozen["mean"] < default["mean"] < newton["mean"]
