"""The README's fmpy examples run as written (issue 12): every command of its fmpy code block, in a scratch folder
that mirrors the repository paths it uses, exits 0 and writes a full result."""

from __future__ import annotations

import os
import re
import subprocess

import numpy as np

from tests.isolated import REPO, project_fmu


def _commands() -> list[str]:
    text = (REPO / "README.md").read_text()
    block = next(b for b in re.findall(r"```sh\n(.*?)```", text, re.S) if ".venv/bin/fmpy" in b)
    return [line.strip() for line in block.splitlines() if line.strip()]


def test_readme_fmpy_examples_run_as_written(tmp_path):
    for name in ("QuarterCar", "AlqController", "AlqControllerNative"):
        project_fmu(name)
    for link in ("build", "docs", ".venv"):
        os.symlink(REPO / link, tmp_path / link)
    commands = _commands()
    assert any("AlqControllerNative.fmu" in c for c in commands)
    for cmd in commands:
        proc = subprocess.run(cmd, shell=True, cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, f"{cmd}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    results = {}
    for cmd in commands:
        m = re.search(r"--output-file (\S+)", cmd)
        if m:
            data = np.genfromtxt(tmp_path / m.group(1), delimiter=",", names=True)
            results[m.group(1)] = data
            assert len(data) > 100 and data["time"][-1] == 5.0, cmd  # a full result to the stop time
    py, nat = results["out/ctrl_fmpy.csv"], results["out/ctrl_native_fmpy.csv"]
    for name in py.dtype.names:  # the two controller FMUs on the same input file
        assert np.allclose(nat[name], py[name], rtol=1e-9, atol=1e-12 * max(1.0, np.max(np.abs(py[name])))), name
    assert np.ptp(py["tau_cmd"]) > 10.0
