"""The generic master's structure (issue 17): one concept per module, one error root, no private imports.

* no module of ``trailarm.cosim`` is over 600 lines (the two step loops in :mod:`trailarm.cosim.stepping` are kept
  as near-copies for speed, and still fit);
* every exception class ``trailarm.cosim`` defines derives from :class:`trailarm.errors.TrailarmError` (the CLI maps
  exactly those to "user error") -- except :class:`~trailarm.cosim.signals.Interrupted`, a signal, not an error;
* nothing in the tree imports a ``_private`` name of a ``trailarm.cosim`` module (relative imports inside the
  package included).
"""

from __future__ import annotations

import ast
import importlib
import inspect
from pathlib import Path

import pytest

from trailarm.errors import TrailarmError

REPO = Path(__file__).resolve().parent.parent
COSIM = REPO / "cosim" / "trailarm" / "cosim"
SKIP = {".venv", "build", ".git", "out"}


def cosim_modules() -> dict[str, Path]:
    out = {}
    for path in sorted(COSIM.rglob("*.py")):
        parts = path.relative_to(COSIM).with_suffix("").parts
        name = ".".join(["trailarm.cosim", *(parts[:-1] if parts[-1] == "__init__" else parts)])
        out[name] = path
    return out


def test_the_package_has_the_modules_this_test_reads():
    names = set(cosim_modules())
    assert {"trailarm.cosim.master", "trailarm.cosim.ssp", "trailarm.cosim.ssp.read", "trailarm.cosim.graph",
            "trailarm.cosim.signals"} <= names, names


@pytest.mark.parametrize("name", sorted(cosim_modules()))
def test_no_cosim_module_is_over_600_lines(name):
    lines = cosim_modules()[name].read_text().count("\n")
    assert lines <= 600, f"{name} has {lines} lines: split it by concept (issue 17)"


def test_every_cosim_error_derives_from_trailarm_error():
    found = {}
    for name in cosim_modules():
        module = importlib.import_module(name)
        for cls_name, cls in inspect.getmembers(module, inspect.isclass):
            if issubclass(cls, BaseException) and cls.__module__ == name:
                found[f"{name}.{cls_name}"] = cls
    assert "trailarm.cosim.ssp.model.SspError" in found and "trailarm.cosim.fmi.CosimError" in found, found
    not_rooted = sorted(q for q, cls in found.items() if not issubclass(cls, TrailarmError)
                        and q != "trailarm.cosim.signals.Interrupted")
    assert not not_rooted, f"errors outside the TrailarmError root: {not_rooted}"
    # the second base stays, so the ``except ValueError`` / ``except RuntimeError`` clauses of callers still work
    assert issubclass(found["trailarm.cosim.ssp.model.SspError"], ValueError)
    assert issubclass(found["trailarm.cosim.fmi.CosimError"], RuntimeError)


def _resolve(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def test_nothing_imports_a_private_name_of_a_cosim_module():
    known = cosim_modules()
    offending = []
    for path in REPO.rglob("*.py"):
        if SKIP & set(path.relative_to(REPO).parts):
            continue
        module = next((n for n, p in known.items() if p == path), "")
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom) or (node.level and not module):
                continue
            source = _resolve(node, module, path.name == "__init__.py")
            if source.startswith("trailarm.cosim"):
                offending += [f"{path.relative_to(REPO)}:{node.lineno}: from {source} import {a.name}"
                              for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    assert not offending, "\n".join(offending)
