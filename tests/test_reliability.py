"""Reliability table (docs/reliability.md): one test per row, each asserting the exit code and that the message names
the thing and the fix. Rows are tagged ``R<nn>``; :func:`test_every_table_row_has_a_test` keeps the table and the
tests in step.

Cases that fail before any FMU is loaded run the CLI in-process (fast); cases that load FMUs run it in a fresh
process (fmi-notes §1.3). Systems are small ``Tst*`` SSPs (tests/fmu_sources) and the built project packages.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from trailarm.cosim.archive import Limits
from trailarm.cosim.ssp import SspError, load_system, ssv_xml
from trailarm.study.cli import main

REPO = Path(__file__).resolve().parent.parent
DOC = REPO / "docs" / "reliability.md"
QC_SSP = REPO / "build" / "ssp" / "quarter_car.ssp"
TESTED: set[str] = set()


def row(*ids: str):
    """Mark a test as covering table rows ``ids``."""
    TESTED.update(ids)
    return lambda f: f


def cli(*args: str, capsys=None) -> tuple[int, str, str]:
    """The CLI in this process (only for cases refused before any FMU is loaded)."""
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def cli_proc(*args: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    """The CLI in a fresh process (``python -m trailarm`` ends with os._exit, like the console script)."""
    return subprocess.run([sys.executable, "-m", "trailarm", *map(str, args)], capture_output=True, text=True,
                          cwd=REPO, env={**os.environ, **(env or {})}, timeout=120, **kw)


def rezip(src: Path, dest: Path, ssd: list[tuple[str, str]] = (), replace: dict[str, bytes] | None = None,
          extra: dict[str, bytes] | None = None) -> Path:
    """A copy of an SSP with SSD text replacements, replaced and extra members."""
    with zipfile.ZipFile(src) as zf:
        entries = {n: zf.read(n) for n in zf.namelist()}
    text = entries["SystemStructure.ssd"].decode()
    for old, new in ssd:
        assert old in text, old
        text = text.replace(old, new)
    entries["SystemStructure.ssd"] = text.encode()
    entries.update(replace or {})
    entries.update(extra or {})
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
    return dest


def assert_says(text: str, *fragments: str) -> None:
    for fragment in fragments:
        assert fragment in text, f"{fragment!r} not in:\n{text}"
    assert "Traceback" not in text, text


@pytest.fixture
def chain(make_ssp):
    """src (TstSource) -> p (TstPass): 1 kHz, 0.01 s by default."""
    return make_ssp({"src": "TstSource", "p": "TstPass"}, ["src.y -> p.u"], stop_time=0.01)


@pytest.fixture
def private_tmp(tmp_path, monkeypatch):
    """A TMPDIR of this test only, to count what the tool leaves behind."""
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    return tmp


def wait_for(predicate, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError("timed out")
        time.sleep(0.05)


# ---------------------------------------------------------------------------------------------- 1. results
@row("R01")
def test_a_second_run_on_the_same_output_is_refused(chain, tmp_path):
    out = tmp_path / "a.csv"
    first = subprocess.Popen([sys.executable, "-m", "trailarm", "simulate", str(chain), "--stop-time", "1000",
                              "--quiet", "--output", str(out)], cwd=REPO, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: any(tmp_path.glob(".a.csv.*.partial")))
        second = cli_proc("simulate", chain, "--stop-time", "0.01", "--quiet", "--output", out)
        assert second.returncode == 2
        assert_says(second.stderr, str(out), "being written by another run", f"pid {first.pid}",
                    "choose another --output")
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=60)
    assert first.returncode == 143
    rows = list(csv.reader(out.open()))
    assert len({len(r) for r in rows}) == 1  # one writer, one shape: no interleaved rows
    times = [float(r[0]) for r in rows[1:]]
    assert times == sorted(times)


@row("R02")
def test_output_naming_the_input_is_refused(chain, capsys):
    before = chain.read_bytes()
    rc, _, err = cli("simulate", chain, "--output", chain, capsys=capsys)
    assert rc == 2
    assert_says(err, str(chain), "is the input", "choose another --output")
    assert chain.read_bytes() == before


@row("R03")
def test_output_inside_the_input_folder_is_refused(chain, tmp_path, capsys):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(chain) as zf:
        zf.extractall(folder)
    rc, _, err = cli("simulate", folder, "--output", folder / "resources" / "r.csv", capsys=capsys)
    assert rc == 2
    assert_says(err, "inside the input folder", "choose another --output")
    rc, _, err = cli("simulate", folder, "--output", folder / "resources" / "TstPass.fmu", capsys=capsys)
    assert rc == 2 and "is the input" in err
    ssd = folder / "SystemStructure.ssd"  # an .ssd input: the SSD and every file it references are protected
    for target in (ssd, folder / "resources" / "TstSource.fmu"):
        rc, _, err = cli("simulate", ssd, "--output", target, capsys=capsys)
        assert rc == 2 and f"output {target} is the input" in err, err


@row("R04")
def test_unwritable_outputs_are_refused_before_any_fmu_is_loaded(chain, tmp_path, capsys):
    for output, fragment in ((tmp_path, "is a folder"), ("/dev/full", "not a regular file"),
                             ("/proc/trailarm/x.csv", "cannot create its folder"),
                             ("/proc/x.csv", "cannot write in the folder")):
        rc, out, err = cli("simulate", chain, "--output", output, capsys=capsys)
        assert rc == 2, (output, err)
        assert_says(err, str(output), fragment)
        assert "completed" not in out


@row("R05")
def test_a_write_failure_mid_run_leaves_the_old_output_and_no_partial_file(chain, tmp_path):
    out = tmp_path / "r.csv"
    out.write_text("old\n")
    import resource

    def limit():  # a file-size limit: writes past it fail with EFBIG, as a full disk fails with ENOSPC
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (2 << 20, 2 << 20))  # above the FMUs' size (~0.7 MB)

    proc = cli_proc("simulate", chain, "--stop-time", "200", "--quiet", "--output", out, preexec_fn=limit)
    assert proc.returncode == 2, proc.stderr
    assert_says(proc.stderr, f"writing {out} failed", "File too large", "decimate the recording")
    assert out.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "system.ssp"]  # no .partial, lock, sidecar


@row("R06", "R07")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_at_a_step_boundary_and_keeps_the_results(chain, tmp_path, sig):
    out = tmp_path / "r.csv"
    env_tmp = tmp_path / "tmp"
    env_tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "trailarm", "simulate", str(chain), "--stop-time", "1000",
                             "--quiet", "--output", str(out)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "TMPDIR": str(env_tmp)})
    wait_for(lambda: any(p.stat().st_size > 10_000 for p in tmp_path.glob(".r.csv.*.partial")))
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    assert_says(stderr, f"interrupted by {signal.Signals(sig).name}", "results up to there were kept")
    meta = json.loads((tmp_path / "r.csv.json").read_text())
    assert meta["status"] == "interrupted" and meta["stop_reason"].startswith(f"interrupted by {sig.name}")
    rows = list(csv.reader(out.open()))
    assert float(rows[-1][0]) == pytest.approx(meta["end_time"])
    assert len(rows) - 1 == meta["n_steps"] + 1  # every step to the boundary, t0 included
    assert list(env_tmp.iterdir()) == []  # the unpacked package and the FMU extractions are gone
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.csv.json", "system.ssp", "tmp"]


@row("R08")
def test_two_runs_of_the_same_system_give_bit_identical_csvs(tmp_path):
    args = ["simulate", QC_SSP, "--stop-time", "0.5", "--quiet"]
    a = cli_proc(*args, "--output", tmp_path / "a.csv")
    b = cli_proc(*args, "--output", tmp_path / "b.csv")
    assert a.returncode == b.returncode == 0, a.stderr + b.stderr
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()


# ---------------------------------------------------------------------------------------------- 2. archives
@row("R09")
def test_only_what_the_ssd_references_is_extracted(chain, tmp_path):
    big = rezip(chain, tmp_path / "big.ssp", extra={"junk/zeros.bin": bytes(64 << 20)})
    assert big.stat().st_size < 1 << 20  # 64 MiB of zeros, ~64 kB compressed
    system = load_system(big)
    try:
        files = sorted(str(p.relative_to(system.workdir)) for p in system.workdir.rglob("*") if p.is_file())
        assert files == ["SystemStructure.ssd", "resources/TstPass.fmu", "resources/TstSource.fmu"]
        assert oct(system.workdir.stat().st_mode & 0o777) == "0o700"
    finally:
        system.close()
    assert not system_workdir_exists(system)


def system_workdir_exists(system) -> bool:
    return system.workdir is not None and Path(system.workdir).exists()


@row("R10")
def test_extraction_budget_declared_and_count(chain, tmp_path):
    bomb = rezip(chain, tmp_path / "bomb.ssp", replace={"resources/TstPass.fmu": bytes(8 << 20)})
    with pytest.raises(SspError, match=r"declare \d+ bytes, more than the extraction limit of 1048576 bytes"):
        load_system(bomb, limits=Limits(max_bytes=1 << 20))
    many = rezip(chain, tmp_path / "many.ssp", extra={f"x/{i}": b"" for i in range(50)})
    with pytest.raises(SspError, match="entries, more than the limit of 20"):
        load_system(many, limits=Limits(max_entries=20))


@row("R11")
def test_temp_folders_are_removed_on_success_failure_and_error(chain, private_tmp):
    env = {"TMPDIR": str(private_tmp)}
    ok = cli_proc("simulate", chain, "--quiet", env=env)
    assert ok.returncode == 0, ok.stderr
    failed = cli_proc("simulate", chain, "--quiet", "--param", "src.discard_at=3", env=env)
    assert failed.returncode == 1
    bad = cli_proc("simulate", chain, "--quiet", "--param", "p.nope=1", env=env)
    assert bad.returncode == 2
    info = cli_proc("info", chain, env=env)
    assert info.returncode == 0
    assert list(private_tmp.iterdir()) == []


@row("R12")
def test_keep_temp_keeps_and_names_the_folders(chain, private_tmp):
    proc = cli_proc("simulate", chain, "--quiet", "--keep-temp", env={"TMPDIR": str(private_tmp)})
    assert proc.returncode == 0, proc.stderr
    kept = re.search(r"kept the unpacked package in (\S+)", proc.stderr)
    assert kept and Path(kept.group(1)).is_dir() and (Path(kept.group(1)) / "SystemStructure.ssd").is_file()


@row("R13")
def test_a_parameter_file_outside_the_package_is_refused(chain, tmp_path, capsys):
    folder = tmp_path / "pkg"
    with zipfile.ZipFile(chain) as zf:
        zf.extractall(folder)
    (tmp_path / "secret.ssv").write_bytes(ssv_xml({"offset": 5.0}))
    ssd = folder / "SystemStructure.ssd"
    text = ssd.read_text()
    binding = ('<ssd:ParameterBindings><ssd:ParameterBinding source="../secret.ssv"/></ssd:ParameterBindings>'
               '</ssd:Component>')
    ssd.write_text(text.replace("</ssd:Component>", binding, 1))
    rc, _, err = cli("info", folder, capsys=capsys)
    assert rc == 2
    assert_says(err, "'../secret.ssv' resolves to", "outside the package", "--allow-external")
    rc, out, _ = cli("info", folder, "--allow-external", capsys=capsys)
    assert rc == 0 and "src.offset = 5.0" in out


@row("R14")
def test_an_fmu_outside_the_package_is_refused(chain, tmp_path, capsys, tst_fmus):
    for source in ("../../../" + str(tst_fmus["TstPass"]).lstrip("/"), tst_fmus["TstPass"].as_uri()):
        bad = rezip(chain, tmp_path / "ext.ssp", ssd=[('source="resources/TstPass.fmu"', f'source="{source}"')])
        rc, _, err = cli("simulate", bad, capsys=capsys)
        assert rc == 2, err
        assert_says(err, "component 'p'", "outside the package", "--allow-external")


@row("R15")
def test_unsafe_and_corrupt_archives(chain, tmp_path, capsys):
    slip = rezip(chain, tmp_path / "slip.ssp", extra={"../evil.txt": b"x"})
    rc, _, err = cli("info", slip, capsys=capsys)
    assert rc == 2 and "unsafe archive entry '../evil.txt'" in err
    # a corrupt deflate stream in a referenced member
    raw = bytearray(chain.read_bytes())
    with zipfile.ZipFile(chain) as zf:
        info = zf.getinfo("resources/TstPass.fmu")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 100
    raw[start:start + 64] = bytes(64)
    corrupt = tmp_path / "corrupt.ssp"
    corrupt.write_bytes(bytes(raw))
    rc, _, err = cli("info", corrupt, capsys=capsys)
    assert rc == 2
    assert_says(err, str(corrupt), "resources/TstPass.fmu", "cannot be decompressed")
    notzip = tmp_path / "x.ssp"
    notzip.write_text("hello")
    rc, _, err = cli("info", notzip, capsys=capsys)
    assert rc == 2 and "not an SSP package (not a ZIP archive)" in err


# ---------------------------------------------------------------------------------------------- 4. messages
@row("R16")
def test_component_names_with_commas_are_quoted_columns_and_line_breaks_refused(make_ssp, tmp_path, capsys):
    ssp = make_ssp({"a,b": "TstSource", "p": "TstPass"}, ["a,b.y -> p.u"], stop_time=0.005, name="comma.ssp")
    out = tmp_path / "c.csv"
    proc = cli_proc("simulate", ssp, "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    header = next(csv.reader(out.open()))
    assert header[:2] == ["time", "a,b.y"] and out.read_text().startswith('time,"a,b.y",')
    from trailarm.cosim.recorder import Results

    assert Results.from_csv(out)["a,b.y"][-1] == 5.0
    bad = rezip(ssp, tmp_path / "nl.ssp", ssd=[('name="a,b"', 'name="a&#10;b"')])
    rc, _, err = cli("info", bad, capsys=capsys)
    assert rc == 2
    assert_says(err, "component name 'a\\nb'", "control character", "rename it")


@row("R17")
def test_stop_time_checks(chain, capsys):
    for value, fragment in (("inf", "is not finite"), ("nan", "is not finite"),
                            ("1e12", "give a smaller --stop-time"), ("-1", "must be greater than the start time")):
        rc, _, err = cli("simulate", chain, "--stop-time", value, capsys=capsys)
        assert rc == 2, (value, err)
        assert_says(err, fragment)


@row("R18")
def test_a_stop_time_off_the_grid_is_announced(chain):
    proc = cli_proc("simulate", chain, "--stop-time", "0.0005", "--quiet")
    assert proc.returncode == 0
    assert_says(proc.stderr, "stop time 0.0005 s is not on the step grid", "t = 0.001 s")


@row("R19")
def test_unknown_record_name(chain, capsys):
    rc, _, err = cli("simulate", chain, "--record", "p.yy", capsys=capsys)
    assert rc == 2
    assert_says(err, "cannot record 'p.yy'", "did you mean 'p.y'")


@row("R20")
def test_an_fmi1_fmu_is_named(chain, tmp_path, capsys):
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("modelDescription.xml", '<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" '
                    'modelName="Old" modelIdentifier="Old" guid="{x}" numberOfContinuousStates="0" '
                    'numberOfEventIndicators="0"><ModelVariables/></fmiModelDescription>')
    bad = rezip(chain, tmp_path / "fmi1.ssp", replace={"resources/TstPass.fmu": buf.getvalue()})
    rc, _, err = cli("simulate", bad, capsys=capsys)
    assert rc == 2
    assert_says(err, "component 'p'", "is an FMI 1.0 FMU", "FMI 2.0")


@row("R21")
def test_report_and_demo_check_out_before_simulating(capsys):
    for command in ("report", "demo"):
        t0 = time.perf_counter()
        rc, _, err = cli(command, "--out", "/proc/trailarm-out", capsys=capsys)
        assert rc == 2 and time.perf_counter() - t0 < 5
        assert_says(err, "--out /proc/trailarm-out", "choose a folder you can write to")


@row("R22")
def test_report_param_and_case_are_checked_before_simulating(capsys):
    rc, _, err = cli("report", "--case", "bump_52", "--out", "/tmp", capsys=capsys)
    assert rc == 2 and "unknown case 'bump_52'; known:" in err
    rc, _, err = cli("report", "--param", "vehicle.road_hh=0.05", "--case", "bump_25", "--out", "/tmp",
                     capsys=capsys)
    assert rc == 2
    assert_says(err, "road_hh", "did you mean 'vehicle.road_h'")


@row("R23")
def test_an_algebraic_loop_is_announced(make_ssp):
    loop = make_ssp({"a": "TstPass", "b": "TstPass"}, ["a.y -> b.u", "b.y -> a.u"], stop_time=0.002, name="l.ssp")
    proc = cli_proc("simulate", loop, "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert_says(proc.stderr, "warning: algebraic loop", "a.u", "b.u", "one step of delay")


@row("R24")
def test_a_system_without_components_is_refused(chain, tmp_path, capsys):
    text = zipfile.ZipFile(chain).read("SystemStructure.ssd").decode()
    empty = re.sub(r"<ssd:Elements>.*</ssd:Elements>", "<ssd:Elements/>", text, flags=re.S)
    empty = re.sub(r"<ssd:Connections>.*</ssd:Connections>", "", empty, flags=re.S)
    path = tmp_path / "empty.ssd"
    path.write_text(empty)
    rc, _, err = cli("simulate", path, capsys=capsys)
    assert rc == 2
    assert_says(err, "has no components", "add ssd:Component elements")


@row("R25")
def test_parameter_errors(chain, capsys):
    rc, _, err = cli("simulate", chain, "--param", "p.stp=1", capsys=capsys)
    assert rc == 2 and "did you mean 'p.step'" in err
    rc, _, err = cli("simulate", chain, "--param", "p.step", capsys=capsys)
    assert rc == 2 and "expected component.variable=value" in err
    rc, _, err = cli("simulate", chain, "--param", "src.offset=abc", capsys=capsys)
    assert rc == 2 and "'abc' is not a valid ssv:Real" in err
    rc, _, err = cli("simulate", chain, "--decimation", "0", capsys=capsys)
    assert rc == 2 and "decimation must be an integer >= 1" in err


@row("R26")
def test_an_fmu_that_refuses_a_step_ends_with_exit_code_1_and_a_named_failure(chain, tmp_path):
    out = tmp_path / "r.csv"
    proc = cli_proc("simulate", chain, "--quiet", "--param", "src.discard_at=3", "--output", out)
    assert proc.returncode == 1
    assert_says(proc.stderr, "component 'src'", "fmi2DoStep", "t=0.003 s", "scripted discard at step 3")
    meta = json.loads((tmp_path / "r.csv.json").read_text())
    assert meta["status"] == "stopped" and meta["end_time"] == pytest.approx(0.003)


@row("R27")
def test_missing_inputs_and_unknown_build_names(tmp_path, capsys):
    rc, _, err = cli("simulate", tmp_path / "nope.ssp", capsys=capsys)
    assert rc == 2 and "no such file or folder" in err
    rc, _, err = cli("build", "--fmus-only", "--only", "Nope", capsys=capsys)
    assert rc == 2 and "unknown FMU name(s) ['Nope']" in err


@row("R28")
def test_entity_declarations_are_not_expanded(chain, tmp_path, capsys):
    lol = ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
           '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY x SYSTEM "file:///etc/passwd">]>')
    text = zipfile.ZipFile(chain).read("SystemStructure.ssd").decode()
    body = text.split("?>", 1)[1].replace('name="p"', 'name="&c;&x;"', 1)
    bad = rezip(chain, tmp_path / "lol.ssp", replace={"SystemStructure.ssd": (lol + body).encode()})
    rc, out, err = cli("info", bad, capsys=capsys)
    assert rc == 2 and "root:" not in out + err and "aaaaaaaaaa" not in out + err
    assert "SystemStructure.ssd" in err


# ---------------------------------------------------------------------------------------------- 8. rough edges
@row("R29")
def test_info_lists_every_parameter_with_value_unit_origin_and_package_paths(capsys):
    rc, out, _ = cli("info", QC_SSP, "--param", "plant.tau_max=5000", capsys=capsys)
    assert rc == 0
    assert "plant: resources/QuarterCar.fmu [QuarterCar]" in out
    # no path into the (removed) extraction folder: the input's own path may lie under the temp dir (a CI clone)
    assert "cosim_ssp_" not in out and "cosim_QuarterCar_" not in out and "/resources/QuarterCar.fmu" not in out
    assert re.search(r"plant\.tau_max = 5000\.0 N\.m\s+\(override\)", out)
    assert re.search(r"plant\.M_q = [0-9.]+ kg\s+\(FMU default\)", out)
    assert re.search(r"controller\.mode = 'alq'\s+\(resources/controller\.ssv\)", out)
    system = load_system(QC_SSP)
    try:
        params = [v.name for v in system.components["plant"].model.variables.values() if v.causality == "parameter"]
    finally:
        system.close()
    assert len(params) > 20
    listed = re.findall(r"^  plant\.(\S+) = ", out, flags=re.M)
    assert sorted(listed) == sorted(params)


@row("R30")
def test_progress_bar_forced_and_automatic():
    from trailarm.cosim.recorder import ProgressBar

    class Tty(io.StringIO):
        def isatty(self):
            return True

    class FakeMaster:
        n, n_end, algorithm = 0, 10_000, "jacobi"

        class system:  # noqa: N801
            name = "s"

    for enabled, after, shown in ((True, 99.0, True), (None, 0.0, True), (None, 99.0, False), (False, 0.0, False)):
        stream = Tty()
        bar = ProgressBar(enabled=enabled, after=after, file=stream)
        bar.on_start(FakeMaster)
        for n in range(1, 10_001):
            bar.on_step(n, n * 1e-3, FakeMaster)
        FakeMaster.n = 10_000
        bar.on_finish(FakeMaster, "completed")
        FakeMaster.n = 0
        assert ("10000/10000" in stream.getvalue()) == shown, (enabled, after, stream.getvalue())
    proc = cli_proc("simulate", QC_SSP, "--stop-time", "0.05", "--progress")
    assert proc.returncode == 0 and "50/50" in proc.stderr


@row("R31")
def test_ssp_defaults_match_the_report_road_mode():
    from trailarm.study.cases import CASES
    from trailarm.study.report import run_parameters

    system = load_system(REPO / "build" / "ssp" / "vehicle.ssp")
    try:
        bound = system.parameters["vehicle"]
    finally:
        system.close()
    report = run_parameters(CASES["bump_25"], "ideal", "alq")  # the report's default case
    for name in ("road_kind", "road_mode", "road_h", "road_speed"):
        assert bound[name] == pytest.approx(report[f"vehicle.{name}"]) if isinstance(bound[name], float) else \
            bound[name] == report[f"vehicle.{name}"], name


@row("R32")
def test_the_readme_fmpy_examples_name_shipped_inputs_and_outputs():
    """The commands themselves are run as written by tests/test_readme_fmpy.py (issue 12); here: every fmpy simulate
    line writes a file (--output-file) and every input file it names is in the repository."""
    readme = (REPO / "README.md").read_text()
    lines = [ln for ln in readme.splitlines() if ln.startswith(".venv/bin/fmpy simulate")]
    assert len(lines) >= 2
    for line in lines:
        assert "--output-file out/" in line, line
        inputs = re.findall(r"--input-file (\S+)", line)
        assert all((REPO / f).is_file() for f in inputs), line


# ---------------------------------------------------------------------------------------------- sweep (R35)
@row("R35")
def test_sweep_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    proc = cli_proc("sweep", tmp_path / "missing.toml", "--out", out)  # no such spec
    assert proc.returncode == 2, proc.stderr
    assert_says(proc.stderr, "missing.toml")
    spec = tmp_path / "bad.toml"
    spec.write_text(f'system = "{QC_SSP}"\nstop_time = 0.01\nstop_tmie = 1\n')  # unknown key
    proc = cli_proc("sweep", spec, "--out", out)
    assert proc.returncode == 2, proc.stderr
    assert_says(proc.stderr, "stop_tmie")
    spec.write_text('system = "nowhere.ssp"\nstop_time = 0.01\n')  # a system that does not exist
    proc = cli_proc("sweep", spec, "--out", out)
    assert proc.returncode == 2, proc.stderr
    assert_says(proc.stderr, "nowhere.ssp")
    spec.write_text(f'system = "{QC_SSP}"\nstop_time = 0.01\n')
    proc = cli_proc("sweep", spec, "--out", out, "--workers", "0")  # impossible worker count
    assert proc.returncode == 2, proc.stderr
    assert_says(proc.stderr, "--workers")
    assert not out.exists()  # nothing written for a sweep that cannot run


# ---------------------------------------------------------------------------------------------- the table
def test_every_table_row_has_a_test():
    ids = set(re.findall(r"^\| (R\d\d) \|", DOC.read_text(), flags=re.M))
    verified_at_merge = set(re.findall(r"^\| (R\d\d) \|[^\n]*to be verified at merge", DOC.read_text(), flags=re.M))
    assert ids - verified_at_merge <= TESTED <= ids, (sorted(ids - verified_at_merge - TESTED), sorted(TESTED - ids))


# ---------------------------------------------------------------------------------------------- 3. envelope
@row("R34")
def test_a_plant_leaving_its_envelope_warns_once_into_the_sidecar(tmp_path):
    out = tmp_path / "q.csv"
    proc = cli_proc("simulate", QC_SSP, "--quiet", "--stop-time", "1", "--param", "plant.road_h=1.0", "--output", out)
    assert proc.returncode == 0, proc.stderr
    meta = json.loads((tmp_path / "q.csv.json").read_text())
    acc = [w for w in meta["warnings"] if "hull acceleration" in w]
    assert len(acc) == 1 and acc[0].startswith("plant: envelope: hull acceleration acc_body = ")
    assert "exceeds env_acc_max = 29.42 m/s2" in acc[0]
    assert_says(proc.stderr, "warning: plant: envelope: hull acceleration", "env_acc_max")
    ok = cli_proc("simulate", QC_SSP, "--quiet", "--stop-time", "1", "--output", tmp_path / "ok.csv")
    assert ok.returncode == 0 and json.loads((tmp_path / "ok.csv.json").read_text())["warnings"] == []


def test_envelope_limits_stop_duration_and_once_only():
    from trailarm.fmus.envelope import Envelope

    said: list[str] = []
    env = Envelope(said.append, 10.0, 0.5, 0.2, ("acc",), ("z",), ("a",), 0.18, 0.88)
    values = {"acc": 0.0, "z": 0.0, "a": 0.5}
    for n in range(1000):  # arm at the bump stop from t = 0.1 s on; acceleration spikes twice
        t = n * 1e-3
        values["a"] = 0.1 if t >= 0.1 else 0.5
        values["acc"] = 11.0 if n in (50, 60) else 0.0
        env.check(t, values)
    assert len(said) == 2
    assert said[0].startswith("envelope: hull acceleration acc = 11 m/s2 exceeds env_acc_max = 10 m/s2 at t = 0.05 s")
    assert "arm a = 0.1 rad has been at its end stop (bump) since t = 0.1 s" in said[1]
    assert "(t = 0.301 s)" in said[1]  # first step more than 0.2 s after arriving
    quiet = Envelope(said.append, 1e30, 1e30, 1e30, ("acc",), ("z",), ("a",), 0.18, 0.88)
    quiet.check(0.0, {"acc": 1e9, "z": 1e9, "a": 0.0})
    assert len(said) == 2
    nan = Envelope(said.append, 10.0, 0.5, 0.2, ("acc",), ("z",), ("a",), 0.18, 0.88)
    nan.check(1.0, {"acc": 0.0, "z": float("nan"), "a": 0.5})
    nan.check(1.001, {"acc": 0.0, "z": float("nan"), "a": float("nan")})
    assert said[2:] == ["envelope: output z is not finite (nan) at t = 1 s (reported once)"]


def test_output_file_lock_commit_abort_and_stale_lock(tmp_path):
    from trailarm.cosim.output import OutputError, OutputFile

    out = tmp_path / "r.csv"
    (tmp_path / ".r.csv.lock").write_text("99999999\n")  # left by a run killed with SIGKILL: no flock held
    first = OutputFile(out)
    with pytest.raises(OutputError, match=rf"being written by another run \(pid {os.getpid()}\)"):
        OutputFile(out)
    first.write("time,x\n0.0,1.0\n")
    assert not out.exists()  # nothing visible before the commit
    first.commit({"status": "completed"})
    assert out.read_text() == "time,x\n0.0,1.0\n"
    assert json.loads((tmp_path / "r.csv.json").read_text()) == {"status": "completed"}
    second = OutputFile(out)  # the lock was released
    second.write("time,x\n")
    second.abort()
    assert out.read_text() == "time,x\n0.0,1.0\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.csv.json"]


@row("R36")
def test_a_signal_while_unpacking_removes_the_temp_folder(chain, private_tmp, monkeypatch, capsys):
    import trailarm.cosim.ssp.read as ssp_read  # the module that unpacks archives

    real = ssp_read.safe_extract

    def extract_then_signal(*args, **kw):
        names = real(*args, **kw)
        os.kill(os.getpid(), signal.SIGTERM)  # arrives while the package is unpacked, before any FMU is loaded
        return names

    monkeypatch.setattr(ssp_read, "safe_extract", extract_then_signal)
    rc, _, err = cli("simulate", chain, "--output", private_tmp.parent / "r.csv", capsys=capsys)
    assert rc == 143
    assert_says(err, "interrupted by SIGTERM", "nothing was written")
    assert list(private_tmp.iterdir()) == [] and not (private_tmp.parent / "r.csv").exists()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the CLI restored the handlers
