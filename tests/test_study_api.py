"""``trailarm.study`` exports its public API (issue 17): every name in ``__all__`` resolves to the object of the
module that defines it, and importing the package alone does not import the heavy modules (the CLI stays fast)."""

from __future__ import annotations

import subprocess
import sys


def test_every_exported_name_resolves_to_its_module():
    import trailarm.study as study

    assert study.__all__ == sorted(study.__all__) and len(study.__all__) == len(set(study.__all__))
    for name in study.__all__:
        obj = getattr(study, name)
        module = sys.modules[study._EXPORTS[name]]
        assert obj is getattr(module, study._RENAMED.get(name, name)), name
    from trailarm.study import ride_report, run_vehicle
    from trailarm.study.inprocess import run_vehicle as defined
    from trailarm.study.report import report
    assert run_vehicle is defined and ride_report is report


def test_importing_the_package_is_cheap():
    code = "import sys, trailarm.study; print(sorted(m for m in sys.modules if m.startswith('trailarm.study.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
