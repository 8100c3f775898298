"""The README's Python API block runs as written (issue 17: the ``__init__`` files export the public API).

Run in a fresh interpreter from the repository root (the block uses ``build/ssp`` paths and loads pythonfmu FMUs,
which must not share this test process, fmi-notes §1.3).
"""

from __future__ import annotations

import re
import subprocess
import sys

from tests.isolated import BUILD_SSP, REPO


def test_readme_python_block_runs():
    text = (REPO / "README.md").read_text()
    section = text.split("## Python API", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    if not (BUILD_SSP / "quarter_car.ssp").is_file():
        subprocess.run([sys.executable, "-m", "trailarm", "build"], check=True, cwd=REPO)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    reduction = float(re.search(r"weighted RMS reduction (-?[\d.]+) %", proc.stdout).group(1))
    assert reduction > 0.0, proc.stdout  # the ALQ channel beats passive on the quarter-car bump
