"""Static tools read the import tree (issue 17): no import hook, every ``trailarm.*`` import resolved by mypy from
the repository root, the checked sources free of type errors.

* the editable install is a plain ``.pth`` listing the namespace portions (hatchling's dev-mode-dirs), which mypy,
  pyright and jedi all read; no ``__editable__`` finder of ours is installed;
* ``mypy`` over the sources (src, plant, controller, fmus, cosim, study, bench, tools) reports 0 errors with the
  project's configuration (pyproject.toml ``[tool.mypy]``; no baseline file);
* over tests/ and bench/, mypy finds every ``trailarm`` module it is asked to import (0 import errors).
"""

from __future__ import annotations

import re
import site
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PORTIONS = ("src", "plant", "controller", "fmus", "cosim", "study")
CHECKED = ("src", "plant", "controller", "fmus/trailarm", "cosim", "study", "bench", "tools")

pytest.importorskip("mypy", reason="mypy is part of the test extras (make setup installs it)")


def _mypy(*paths: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mypy", "--no-color-output", "--show-error-codes", *paths],
                          capture_output=True, text=True, cwd=REPO, timeout=540)


def test_editable_install_is_a_plain_pth_of_the_portions():
    dirs = [Path(p) for p in site.getsitepackages()]
    pths = [f for d in dirs for f in d.glob("*.pth") if "trailarm" in f.name]
    hooks = [f for d in dirs for f in d.glob("__editable__*trailarm*")]
    assert not hooks, f"an import hook serves trailarm: {hooks}"
    if not pths:
        pytest.skip("trailarm is not installed in editable mode here")
    listed = {Path(line.strip()).resolve() for f in pths for line in f.read_text().splitlines() if line.strip()}
    assert {(REPO / p).resolve() for p in PORTIONS} <= listed, listed
    # each portion holds trailarm/<package>/ at the path its modules import by, and no portion has a trailarm/__init__
    for portion in PORTIONS:
        assert not (REPO / portion / "trailarm" / "__init__.py").exists(), portion
        if portion != "src":
            assert (REPO / portion / "trailarm" / portion / "__init__.py").is_file(), portion
            assert (REPO / portion / "trailarm" / portion / "py.typed").is_file(), portion


def test_sources_type_check_with_zero_errors():
    proc = _mypy(*CHECKED)
    assert proc.returncode == 0, proc.stdout[-6000:] + proc.stderr[-2000:]


def test_every_trailarm_import_resolves_in_tests_and_bench():
    proc = _mypy("tests", "bench")
    unresolved = [line for line in proc.stdout.splitlines()
                  if re.search(r"\[import(-not-found|-untyped)?\]", line) and "trailarm" in line]
    assert not unresolved, "\n".join(unresolved)
    assert "error: Cannot find implementation" not in proc.stdout or not any(
        "trailarm" in line for line in proc.stdout.splitlines() if "Cannot find implementation" in line)
