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
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])  # SIGHUP: issue 21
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


@row("R46")
def test_master_algorithm_commands_refuse_bad_input_and_report_failures(tmp_path, capsys):
    from trailarm.fmus.testsys_build import build_test_fmu
    from trailarm.study.testsystems import write_test_ssp

    fmus = {"TsMass": build_test_fmu("TsMass", tmp_path / "fmus", rollback=False),
            "TsLoopGain": build_test_fmu("TsLoopGain", tmp_path / "fmus")}
    norollback = write_test_ssp("twomass_fd", fmus, tmp_path / "norollback.ssp")
    rc, _, err = cli("simulate", norollback, "--algorithm", "iterative", "--quiet", capsys=capsys)
    assert rc == 2
    assert_says(err, "component 'body1' (FMU TsMassNoRollback", 'canGetAndSetFMUstate="false"',
                "use --algorithm gauss-seidel or jacobi")
    loop = write_test_ssp("algebraic_loop", fmus, tmp_path / "loop.ssp")
    out = tmp_path / "r.csv"
    proc = cli_proc("simulate", loop, "--algorithm", "iterative", "--max-iterations", "3", "--quiet", "--output", out)
    assert proc.returncode == 1 and json.loads(Path(f"{out}.json").read_text())["status"] == "stopped"
    assert_says(proc.stderr, "did not converge in 3 iterations", "raise --max-iterations", "--relaxation aitken")
    rc, _, err = cli("compare", out, tmp_path / "missing.csv", capsys=capsys)
    assert rc == 2
    assert_says(err, "missing.csv does not exist")
    rc, _, err = cli("compare", out, out, "--signals", "g1.nope", capsys=capsys)
    assert rc == 2
    assert_says(err, "--signals g1.nope: not in the result")
    rc, _, err = cli("reference", QC_SSP, "--step", "0.002", "--output", tmp_path / "ref.csv", capsys=capsys)
    assert rc == 2 and not (tmp_path / "ref.csv").exists()
    assert_says(err, "runs the controller at its 1 kHz")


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


# ---------------------------------------------------------------------------------------------- 4. issue 21
VEHICLE_SSP = REPO / "build" / "ssp" / "vehicle.ssp"
INT32_MAX = 2 ** 31 - 1


def _var(type_: str, **kw):
    from trailarm.cosim.fmi import Variable

    return Variable(name=kw.pop("name", "x"), vr=0, type=type_, causality="parameter", variability="fixed",
                    initial=None, start=None, unit=kw.pop("unit", None), description="d", **kw)


def test_typecheck_fmi_types_and_declared_ranges():
    from trailarm.cosim.typecheck import ParameterValueError, check_value, parse_text
    from trailarm.errors import ParameterError, TrailarmError

    i = _var("Integer", name="n")
    assert check_value(i, INT32_MAX) == INT32_MAX and check_value(i, -2 ** 31) == -2 ** 31
    for bad in (2 ** 31, -2 ** 31 - 1, 4294967297, 10 ** 20, True, 1.5, "3"):
        with pytest.raises(ParameterValueError) as exc:
            check_value(i, bad)
        assert repr(bad) in str(exc.value) and "[-2147483648, 2147483647]" in str(exc.value)
    assert issubclass(ParameterValueError, ParameterError) and issubclass(ParameterValueError, TrailarmError)
    with pytest.raises(ParameterValueError, match=r"n = '1e20'.*32-bit"):
        parse_text(i, "1e20")  # named as given, never as the wrapped 1661992959
    assert parse_text(i, "-7") == -7
    ranged = _var("Integer", name="n_sub", min=1, max=1000)
    assert check_value(ranged, 1) == 1 and check_value(ranged, 1000) == 1000  # inclusive
    for bad in (0, 1001):
        with pytest.raises(ParameterValueError, match=r"n_sub must be an Integer in \[1, 1000\]"):
            check_value(ranged, bad)
    r = _var("Real", name="k", unit="N/m", min=0.0)
    assert check_value(r, 3) == 3.0 and isinstance(check_value(r, 3), float)
    for bad in (-1e-300, float("nan"), float("inf"), 10 ** 400):
        with pytest.raises(ParameterValueError):
            check_value(r, bad)
    assert check_value(_var("Real", max=float("inf")), float("inf")) == float("inf")  # the range allows it
    with pytest.raises(ParameterValueError, match="not finite"):
        check_value(_var("Real"), float("-inf"))
    b = _var("Boolean")
    assert check_value(b, True) is True and check_value(b, 0) is False
    with pytest.raises(ParameterValueError):
        check_value(b, 2)
    s = _var("String")
    assert check_value(s, "ok") == "ok"
    with pytest.raises(ParameterValueError, match="NUL"):
        check_value(s, "a\x00b")
    e = _var("Enumeration", items=(1, 2, 3))
    assert check_value(e, 2) == 2
    with pytest.raises(ParameterValueError, match="one of 1, 2, 3"):
        check_value(e, 4)
    import numpy as np

    with pytest.raises(ParameterValueError):
        check_value(i, np.int64(2 ** 40))


@row("R37")
def test_integer_and_ranged_parameters_are_checked_everywhere_before_loading(tmp_path, make_ssp, capsys):
    from trailarm.cosim.master import Master
    from trailarm.cosim.ssp import ParameterBinding, ParameterValue

    out = tmp_path / "o" / "x.csv"
    for param, given, allowed in (("vehicle.n_sub=1e20", "'1e20'", "[1, 1000]"),
                                  ("vehicle.n_sub=4294967297", "'4294967297'", "[1, 1000]"),
                                  ("vehicle.road_seed=4294967338", "'4294967338'", f"[0, {INT32_MAX}]"),
                                  ("vehicle.sensor_seed=-1", "'-1'", f"[0, {INT32_MAX}]"),
                                  ("vehicle.tau_max=-5", "'-5'", "[0.0, inf]"),
                                  ("vehicle.road_h=nan", "'nan'", "finite Real")):
        rc, _, err = cli("simulate", VEHICLE_SSP, "--param", param, "--output", out, capsys=capsys)
        assert rc == 2, err
        assert_says(err, param.split("=")[0], given, allowed)
    assert not out.parent.exists()
    # the Python API (ints, numpy ints) and an .ssv binding
    system = load_system(VEHICLE_SSP)
    try:
        import numpy as np

        for value in (4294967297, np.int64(4294967296), 0):
            with pytest.raises(SspError, match=rf"{int(value)}.*\[1, 1000\]"):
                Master(system, params={"vehicle.n_sub": value})
        Master(system, params={"vehicle.n_sub": 1000, "vehicle.road_seed": INT32_MAX})  # the bounds are allowed
    finally:
        system.close()
    ssp = make_ssp({"p": "TstParams"}, [], bindings={"p": [ParameterBinding(
        {"n": ParameterValue(4294967297, "Integer")})]})
    with pytest.raises(SspError, match=r"4294967297.*32-bit range.*\[-2147483648, 2147483647\]"):
        load_system(ssp)
    # a sweep spec: refused before the output folder is made
    spec = tmp_path / "seeds.toml"
    spec.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\n[grid]\n"vehicle.road_seed" = [0, 4294967296]\n')
    proc = cli_proc("sweep", spec, "--out", tmp_path / "sw")
    assert proc.returncode == 2, proc.stderr
    assert_says(proc.stderr, "seeds.toml", "road_seed", "4294967296", f"[0, {INT32_MAX}]")
    spec.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\n[random]\nsamples = 2\nseed = 1\n'
                    f'"vehicle.road_seed" = {{ integers = [0, 4294967296] }}\n')  # the upper bound of a draw
    proc = cli_proc("sweep", spec, "--out", tmp_path / "sw")
    assert proc.returncode == 2 and "4294967296" in proc.stderr, proc.stderr
    assert not (tmp_path / "sw").exists()


def test_project_fmus_declare_the_physical_ranges_of_their_parameters():
    from trailarm.cosim.fmi import read_model

    fmus = REPO / "build" / "fmus"
    expect = {"QuarterCar": {"n_sub": (1, 1000), "road_seed": (0, INT32_MAX), "sensor_seed": (0, INT32_MAX),
                             "tau_max": (0.0, None), "actuator_lag": (0.0, None), "env_acc_max": (0.0, None)},
              "Vehicle": {"n_sub": (1, 1000), "road_seed": (0, INT32_MAX), "sensor_seed": (0, INT32_MAX),
                          "tau_max": (0.0, None), "damping_scale": (0.0, None), "road_grade": (-0.5, 0.5),
                          "road_speed": (0.0, None)},
              "AlqController": {"gain_update_steps": (1, INT32_MAX), "tau_max": (0.0, None),
                                "torque_scale": (0.0, None)},
              "AlqControllerNative": {"gain_update_steps": (1, INT32_MAX), "tau_max": (0.0, None)}}
    for name, ranges in expect.items():
        model = read_model(fmus / f"{name}.fmu")
        for var_name, (lo, hi) in ranges.items():
            var = model.variables[var_name]
            assert (var.min, var.max) == (lo, hi), (name, var_name, var.min, var.max)
        for var in model.variables.values():  # every declared default lies inside its declared range
            if var.start is not None and var.type in ("Real", "Integer"):
                assert (var.min is None or var.start >= var.min) and (var.max is None or var.start <= var.max), var


def _child_measure(code: str, limit_mb: int = 1024, timeout: float = 120) -> dict:
    """Run ``code`` in a fresh interpreter under an address-space limit; it prints a JSON line last."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (limit_mb * 2 ** 20, limit_mb * 2 ** 20))

    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=timeout,
                          preexec_fn=limit)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


#: the child's own peak RSS: VmHWM belongs to the process image (reset by exec), whereas ru_maxrss carries the
#: forking parent's (pytest's) RSS across exec and would measure the test runner, not the command
PEAK_RSS = """
def peak_rss_mb():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
"""

MEASURE = PEAK_RSS + """
import json, resource, sys, time, contextlib, io
from trailarm.study.cli import main
import trailarm.study.sweep  # the modules (numpy, ...) load in ~0.5 s on the shared machine: not the refusal's time
err = io.StringIO()
t0 = time.perf_counter()
with contextlib.redirect_stderr(err):
    rc = main(sys.argv[1:] or {args!r})
dt = time.perf_counter() - t0
print(json.dumps({{"rc": rc, "s": dt, "rss_mb": peak_rss_mb(),
                  "err": err.getvalue()}}))
"""


@row("R38")
def test_a_huge_study_is_refused_before_it_is_materialised(tmp_path):
    values = ", ".join(str(i) for i in range(1, 101))
    spec = tmp_path / "huge.toml"  # 100**4 = 10**8 runs of a grid
    spec.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\n[grid]\n' + "".join(
        f'"vehicle.{k}" = [{values}]\n' for k in ("road_speed", "road_t0", "acc_bias", "payload_mass")))
    mc = tmp_path / "mc.toml"  # 10**8 random samples
    mc.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\n[random]\nsamples = 100000000\nseed = 1\n'
                  f'"vehicle.road_seed" = {{ integers = [0, 1000000] }}\n')
    for path, sizes in ((spec, "100 values of 'vehicle.road_speed' x 100 values"), (mc, "100000000 random samples")):
        out = tmp_path / f"out_{path.stem}"
        got = _child_measure(MEASURE.format(args=["sweep", str(path), "--out", str(out)]))
        assert got["rc"] == 2, got
        assert_says(got["err"], str(path), "100,000,000 runs", sizes, "more than the limit of 100,000",
                    "--max-runs")
        # the proof is memory (10**8 materialised runs need GBs); the time bound only catches an expansion that
        # started (minutes) -- the 1 s target is measured by hand (docs/reliability.md R38), not timed here
        assert got["rss_mb"] <= 200 and got["s"] <= 15.0, got
        assert not out.exists()
    got = _child_measure(MEASURE.format(args=["sweep", str(mc), "--out", str(tmp_path / "x"), "--max-runs", "0"]))
    assert got["rc"] == 2 and "--max-runs must be >= 1" in got["err"], got


def test_a_million_run_study_is_generated_lazily_in_flat_memory(tmp_path):
    spec = tmp_path / "million.toml"  # 100 grid values x 10,000 samples
    spec.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\n[grid]\n"vehicle.road_speed" = '
                    f'[{", ".join(str(i) for i in range(1, 101))}]\n[random]\nsamples = 10000\nseed = 3\n'
                    f'"vehicle.road_seed" = {{ integers = [0, 1000000] }}\n'
                    f'"vehicle.road_class" = {{ choice = ["C", "D"] }}\n')
    code = PEAK_RSS + f"""
import json, resource
from trailarm.cosim.ssp import load_system
from trailarm.study.sweep_spec import check_size, iter_runs, load_spec
spec = load_spec({str(spec)!r})
n = check_size(spec, 10_000_000)
system = load_system(spec.system)
count = 0
last = None
for run in iter_runs(spec, system):
    count += 1
    last = run
system.close()
print(json.dumps({{"n": n, "count": count, "last": last.index,
                  "rss_mb": peak_rss_mb()}}))
"""
    got = _child_measure(code, timeout=300)
    assert got["n"] == got["count"] == 10 ** 6 and got["last"] == 10 ** 6 - 1, got
    assert got["rss_mb"] <= 300, got  # issue 21 target: <= 300 MB while generating


def test_lazy_draws_equal_one_vector_per_key():
    import numpy as np

    from trailarm.study.sweep_spec import DRAW_CHUNK, parse_spec
    from trailarm.study.sweep_spec import draws as draw

    n = 2 * DRAW_CHUNK + 17
    spec = parse_spec({"system": str(VEHICLE_SSP), "stop_time": 2.0, "random": {
        "samples": n, "seed": 9, "a.u": {"uniform": [0.0, 2.0]}, "a.n": {"normal": [1.0, 0.5]},
        "a.i": {"integers": [0, 10 ** 6]}, "a.c": {"choice": ["x", "y", "z"]}}})
    got = draw(spec)
    assert len(got) == n

    def vector(key):
        return np.random.default_rng([9, *key.encode()])

    assert [d["a.u"] for d in got] == vector("a.u").uniform(0.0, 2.0, n).tolist()
    assert [d["a.n"] for d in got] == vector("a.n").normal(1.0, 0.5, n).tolist()
    assert [d["a.i"] for d in got] == vector("a.i").integers(0, 10 ** 6, n, endpoint=True).tolist()
    assert [d["a.c"] for d in got] == [["x", "y", "z"][i] for i in vector("a.c").integers(0, 3, n).tolist()]


@row("R39")
def test_stop_times_knowable_to_fail_are_refused_before_the_cluster_starts(tmp_path):
    for stop, case, fragments in (
            ("0.5", "", ("stop_time = 0.5 s is too short for the ride metrics", "stop_time >= 1")),
            ("1e12", "", ("stop_time = 1000000000000.0 s is 1e+15 steps", "give a smaller stop_time")),
            ("2.0", '[[case]]\nname = "short"\nstop_time = 0.2\nparams = { "vehicle.road_h" = 0.01 }\n',
             ("case 'short'.stop_time = 0.2 s is too short",))):
        spec = tmp_path / "s.toml"
        spec.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = {stop}\n{case}')
        out = tmp_path / "out"
        proc = cli_proc("sweep", spec, "--out", out)
        assert proc.returncode == 2, proc.stderr
        assert_says(proc.stderr, "s.toml", *fragments)
        assert not out.exists()


@row("R40")
def test_options_that_would_be_ignored_are_refused(chain, tmp_path, capsys):
    rc, _, err = cli("simulate", chain, "--param", "p.u=5", "--output", tmp_path / "x.csv", capsys=capsys)
    assert rc == 2  # p.u is driven by src.y at every step: the override would do nothing
    assert_says(err, "'p.u' is an input connected to src.y", "would have no effect", "remove the connection")
    rc, _, err = cli("info", chain, "--param", "p.u=5", capsys=capsys)
    assert rc == 2 and "connected to src.y" in err
    rc, _, err = cli("simulate", chain, "--output", "", capsys=capsys)
    assert rc == 2
    assert_says(err, "--output '' names no file", "--output out/run.csv")
    rc, _, err = cli("simulate", chain, "--progress", "--quiet", capsys=capsys)
    assert rc == 2 and "--progress and --quiet contradict each other" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["system.ssp"]


RUN_THEN_SIGTERM = """
import os, signal, sys
from trailarm.cosim.master import Master
from trailarm.study.cli import entry
real = Master.run
def run(self, *a, **k):
    results = real(self, *a, **k)
    os.kill(os.getpid(), signal.SIGTERM)  # after the last step, before the command returns
    return results
Master.run = run
sys.argv = ["trailarm", *sys.argv[1:]]
entry()
"""


@row("R41")
def test_console_failures_and_late_signals_never_fail_a_written_result(chain, tmp_path):
    for n, redirect in enumerate(("closed", "full")):
        out = tmp_path / f"r{n}.csv"
        stdout = open("/dev/full", "w") if redirect == "full" else subprocess.DEVNULL  # noqa: SIM115
        cmd = [sys.executable, "-m", "trailarm", "simulate", str(chain), "--quiet", "--output", str(out)]
        if redirect == "closed":  # the shell's >&-: file descriptor 1 not open at all
            proc = subprocess.run(["sh", "-c", 'exec "$@" >&-', "sh", *cmd], cwd=REPO, stderr=subprocess.PIPE,
                                  text=True, timeout=120)
        else:
            proc = subprocess.run(cmd, cwd=REPO, stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=120)
            stdout.close()
        assert proc.returncode == 0, proc.stderr
        assert "Traceback" not in proc.stderr and "internal error" not in proc.stderr
        if redirect == "full":
            assert "warning: the console output could not be written" in proc.stderr
        assert json.loads(out.with_name(out.name + ".json").read_text())["status"] == "completed"
    proc = subprocess.run([sys.executable, "-c", RUN_THEN_SIGTERM, "simulate", str(chain), "--quiet", "--output",
                           str(tmp_path / "late.csv")], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr  # was 143 for a complete result
    assert "SIGTERM arrived after the last step; the results are complete" in proc.stderr
    assert json.loads((tmp_path / "late.csv.json").read_text())["status"] == "completed"


@row("R42")
def test_a_broken_fmu_binary_is_bad_input_with_the_loaders_message(chain, tmp_path):
    with zipfile.ZipFile(chain) as zf:
        fmu = zf.read("resources/TstPass.fmu")
    broken = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(fmu)) as src, zipfile.ZipFile(broken, "w") as dst:
        for name in src.namelist():
            dst.writestr(name, b"not an ELF file" if name.endswith(".so") else src.read(name))
    bad = rezip(chain, tmp_path / "bad.ssp", replace={"resources/TstPass.fmu": broken.getvalue()})
    proc = cli_proc("simulate", bad, "--output", tmp_path / "o.csv")
    assert proc.returncode == 2, proc.stderr  # was 3, "internal error ... please report it"
    assert_says(proc.stderr, "component 'p' (TstPass.fmu): the FMU's binary cannot be loaded on this platform",
                "TstPass.so", "rebuild or re-export the FMU")
    assert "internal error" not in proc.stderr
    assert not (tmp_path / "o.csv").exists()


@row("R43")
def test_what_a_killed_run_leaves_is_removed_by_the_next_run_or_clean(chain, tmp_path, private_tmp):
    out = tmp_path / "r.csv"
    env = {**os.environ, "TMPDIR": str(private_tmp)}

    def killed_run() -> int:
        proc = subprocess.Popen([sys.executable, "-m", "trailarm", "simulate", str(chain), "--stop-time", "1000",
                                 "--quiet", "--output", str(out)], cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        wait_for(lambda: any(tmp_path.glob(".r.csv.*.partial")))
        proc.kill()  # SIGKILL: no cleanup at all
        proc.wait(timeout=60)
        leftovers = [p.name for p in [*private_tmp.iterdir(), *tmp_path.glob(".r.csv*")]]
        assert any(f"pid{proc.pid}_" in n for n in leftovers) and f".r.csv.{proc.pid}.partial" in leftovers, \
            leftovers  # every temporary name carries the pid
        assert ".r.csv.lock" in leftovers
        return proc.pid

    killed_run()
    proc = cli_proc("simulate", chain, "--quiet", "--output", out, env=env)  # the next run cleans up
    assert proc.returncode == 0, proc.stderr
    assert list(private_tmp.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".r.csv")) == []
    pid = killed_run()
    proc = cli_proc("clean", tmp_path, env=env)  # or `trailarm clean`
    assert proc.returncode == 0, proc.stderr
    assert f".r.csv.{pid}.partial" in proc.stdout and f"pid{pid}_" in proc.stdout
    assert list(private_tmp.iterdir()) == [] and not list(tmp_path.glob(".r.csv.*"))
    live = private_tmp / f"cosim_ssp_pid{os.getpid()}_x"  # a live process's folder is never touched
    live.mkdir()
    assert cli_proc("clean", env=env).returncode == 0 and live.is_dir()


def test_report_param_typo_leaves_nothing_in_tmpdir(private_tmp):
    proc = cli_proc("report", "--param", "vehicle.road_hh=1", "--out", private_tmp.parent / "rep",
                    env={"TMPDIR": str(private_tmp)})
    assert proc.returncode == 2 and "did you mean 'vehicle.road_h'" in proc.stderr, proc.stderr
    assert list(private_tmp.iterdir()) == []


def _vehicle_spec(path: Path, grid: str = '"vehicle.road_h" = [0.01, 0.02, 0.03]') -> Path:
    path.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\n[grid]\n{grid}\n')
    return path


class FakeEngine:
    """Stands in for the Dask engine in-process (no FMU, no cluster): every job completes at once."""

    calls: list[int] = []

    def __init__(self, *a, **k):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def describe(self):
        return {"kind": "fake"}

    def map(self, jobs, on_result, should_stop=lambda: False):
        FakeEngine.calls.append(len(jobs))
        for j in range(len(jobs)):
            on_result(j, {"status": "completed", "error": "", "wall_time": 0.01, "cpu_time": 0.01, "worker": "w",
                          "metrics": {}})


@row("R44")
def test_sweeps_are_locked_journaled_and_checked_before_the_folder_is_made(tmp_path, monkeypatch):
    from trailarm.study import sweep as sweep_mod
    from trailarm.study.sweep_guard import SweepError, SweepLock, repair_journal

    spec = _vehicle_spec(tmp_path / "s.toml")
    out = tmp_path / "out"
    for address, says in (("tcp://127.0.0.1:1", "cannot reach the Dask scheduler"),
                          ("nonsense", "is not a Dask scheduler address")):
        proc = cli_proc("sweep", spec, "--out", out, "--scheduler", address)
        assert proc.returncode == 2, proc.stderr
        assert_says(proc.stderr, says, "tcp://")
        assert not out.exists()  # was: the folder with sweep.json stuck at "running"
    a_file = tmp_path / "file"
    a_file.write_text("x")
    proc = cli_proc("sweep", spec, "--out", a_file)
    assert proc.returncode == 2 and f"--out {a_file} is a file, not a folder" in proc.stderr, proc.stderr
    latin = tmp_path / "latin.toml"
    latin.write_bytes(b'description = "\xe9t\xe9"\n')
    proc = cli_proc("sweep", latin, "--out", out)
    assert proc.returncode == 2 and f"{latin}: not UTF-8 text" in proc.stderr, proc.stderr
    out.mkdir()
    with SweepLock(out):  # a sweep running on DIR: the second is refused at once, naming the first
        proc = cli_proc("sweep", spec, "--out", out)
    assert proc.returncode == 2, proc.stderr
    assert_says(proc.stderr, f"--out {out} is being used by another sweep (pid {os.getpid()})", "another --out")

    # journal: complete lines only; a torn tail is cut before appending, no resumed row is lost
    monkeypatch.setattr(sweep_mod, "Engine", FakeEngine)
    log: list[str] = []
    doc = sweep_mod.run_sweep(spec, out, progress=False, log=log.append)
    journal = out / "journal.jsonl"
    assert doc["counts"] == {"completed": 3}
    lines = journal.read_bytes().splitlines(keepends=True)
    journal.write_bytes(b"".join(lines[:2]) + lines[2][:25])  # killed while writing the third row
    assert repair_journal(journal.with_name("nothing.jsonl")) == 0
    doc = sweep_mod.run_sweep(spec, out, progress=False, log=log.append)
    assert any("removed a torn last line" in m for m in log)
    rows = [json.loads(line) for line in journal.read_text().splitlines()]  # every line parses
    assert len(rows) == 3 and doc["to_run"] == 1 and doc["counts"] == {"completed": 3}

    # disk full while journaling: the error names the path, nothing partial is left, the sweep resumes
    out2 = tmp_path / "out2"
    real_append = sweep_mod._append
    calls = []

    def full(path, row):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        real_append(path, row)

    monkeypatch.setattr(sweep_mod, "_append", full)
    with pytest.raises(SweepError, match=r"writing .*journal.jsonl failed: No space left on device.*run the same "
                                         r"sweep again"):
        sweep_mod.run_sweep(spec, out2, progress=False, log=log.append)
    assert json.loads((out2 / "sweep.json").read_text())["status"] == "failed"  # not stuck at "running"
    assert not list(out2.rglob("*.partial")) and not (out2 / ".sweep.lock").exists()
    monkeypatch.setattr(sweep_mod, "_append", real_append)
    FakeEngine.calls.clear()
    doc = sweep_mod.run_sweep(spec, out2, progress=False, log=log.append)
    assert FakeEngine.calls == [2] and doc["counts"] == {"completed": 3}  # only the unrecorded runs again

    def no_space(path, data):
        raise sweep_mod.write_failure(path, OSError(28, "No space left on device"))

    monkeypatch.setattr(sweep_mod, "_atomic_write", no_space)
    with pytest.raises(SweepError, match=r"writing .*out3/sweep.json failed: No space left on device"):
        sweep_mod.run_sweep(spec, tmp_path / "out3", progress=False, log=log.append)


@row("R45")
def test_a_package_with_two_entries_of_one_name_is_refused(chain, tmp_path, capsys):
    with zipfile.ZipFile(chain) as zf:
        entries = [(n, zf.read(n)) for n in zf.namelist()]
    dup = tmp_path / "dup.ssp"
    with zipfile.ZipFile(dup, "w") as zf:
        for name, data in entries:
            zf.writestr(name, data)
        with pytest.warns(UserWarning, match="Duplicate name"):
            zf.writestr("SystemStructure.ssd", b"<other/>")
    rc, _, err = cli("simulate", dup, "--output", tmp_path / "x.csv", capsys=capsys)
    assert rc == 2
    assert_says(err, "dup.ssp", "two entries named 'SystemStructure.ssd'", "repack it with one entry per name")


DIRECT_HOST = """
import os, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
fmu, name, value = sys.argv[1], sys.argv[2], int(sys.argv[3])
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="q")
s.instantiate(loggingOn=True)
s.setupExperiment(startTime=0.0)
s.setInteger([vr[name]], [value])
s.enterInitializationMode()
try:
    s.exitInitializationMode()
    print("ACCEPTED")
except Exception as exc:
    print("REFUSED", exc)
sys.stdout.flush()
os._exit(0)
"""


@pytest.mark.parametrize(("fmu", "name"), [("QuarterCar", "n_sub"), ("Vehicle", "road_seed"),
                                         ("AlqController", "gain_update_steps"),
                                         ("AlqControllerNative", "gain_update_steps")])
def test_the_fmus_refuse_values_outside_their_declared_range_from_any_host(fmu, name):
    """A host that ignores min/max (fmpy's raw calls here) gets fmi2Error at exitInitializationMode, never a run:
    the check that 1661992959 sub-steps (a wrapped 1e20) cannot hang the FMU."""
    path = REPO / "build" / "fmus" / f"{fmu}.fmu"
    for value, verdict in ((1661992959 if name == "n_sub" else -1, "REFUSED"), (1, "ACCEPTED")):
        proc = subprocess.run([sys.executable, "-c", DIRECT_HOST, str(path), name, str(value)], capture_output=True,
                              text=True, cwd=REPO, timeout=120)
        assert verdict in proc.stdout, proc.stdout + proc.stderr
        if verdict == "REFUSED":  # the model's own message where it has one (AlqParams), else the declared range
            text = proc.stdout + proc.stderr
            assert (f"{name} = {value} is outside its declared range" in text
                    or f"AlqParams.{name} must be >= 1 (got {value})" in text), text


@row("R43")
def test_a_sweep_killed_with_sigkill_leaves_nothing_after_the_resume(tmp_path, private_tmp):
    spec = tmp_path / "k.toml"
    spec.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\nrecord = ["vehicle.acc_driver"]\n[grid]\n'
                    f'"vehicle.road_h" = [0.01, 0.02, 0.03, 0.04]\n')
    out = tmp_path / "out"
    env = {**os.environ, "TMPDIR": str(private_tmp)}
    cmd = [sys.executable, "-m", "trailarm", "sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        wait_for(lambda: (out / "journal.jsonl").is_file() and (out / "journal.jsonl").stat().st_size > 0, 240)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its cluster, without any cleanup
        proc.wait(timeout=60)
    cache = private_tmp / f"trailarm-sweep-{os.getuid()}"
    assert (out / ".sweep.lock").exists() and any(cache.glob("runner-*"))  # what the kill left
    done = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert json.loads((out / "sweep.json").read_text())["counts"] == {"completed": 4}
    left = [p for p in [*out.rglob("*"), *private_tmp.rglob("*")]
            if re.search(r"\.partial$|\.lock$|runner-\d+-|_pid\d+_", p.name) and "dask-scratch-space" not in str(p)]
    assert left == []  # 0 stale files of dead processes (Dask's own global.lock/purge.lock excepted)
    rows = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
    done_keys = [r["key"] for r in rows if r["status"] == "completed"]
    # every run completed exactly once (none ran again after it had finished); an unfinished row of the killed sweep
    # may stand before a run's completed one (5 lines were seen once, under load): the resume ran that run again
    last = {r["key"]: r["status"] for r in rows}
    assert len(done_keys) == len(set(done_keys)) == 4 and set(last.values()) == {"completed"}, rows


@row("R12")
def test_keep_temp_prints_each_kept_folder_once_and_no_later_run_removes_them(chain, tmp_path, private_tmp):
    env = {**os.environ, "TMPDIR": str(private_tmp)}
    proc = cli_proc("simulate", chain, "--keep-temp", "--quiet", "--output", tmp_path / "k.csv", env=env)
    assert proc.returncode == 0, proc.stderr
    printed = re.findall(r"kept .* in (\S+)", proc.stderr)
    kept = sorted(str(p) for p in private_tmp.iterdir())
    assert sorted(printed) == kept and len(kept) == 3, (printed, kept)  # the package and two FMU extractions
    assert cli_proc("clean", env=env).returncode == 0  # its pid is dead now, but the folders were kept on purpose
    assert cli_proc("simulate", chain, "--quiet", "--output", tmp_path / "k2.csv", env=env).returncode == 0
    assert sorted(str(p) for p in private_tmp.iterdir()) == kept


@row("R44")
def test_a_run_whose_series_cannot_be_written_is_lost_with_the_path_and_rerun(tmp_path, monkeypatch):
    from trailarm.study import sweep as sweep_mod

    class SeriesEngine(FakeEngine):
        def map(self, jobs, on_result, should_stop=lambda: False):
            FakeEngine.calls.append(len(jobs))
            for j in range(len(jobs)):
                on_result(j, {"status": "completed", "error": "", "wall_time": 0.01, "cpu_time": 0.01,
                              "worker": "w", "metrics": {},
                              "series": {"names": ["vehicle.acc_driver"], "types": {}, "time": [0.0, 0.001],
                                         "data": {"vehicle.acc_driver": [0.0, 1.0]}}})

    spec = tmp_path / "s.toml"
    spec.write_text(f'system = "{VEHICLE_SSP}"\nstop_time = 2.0\nrecord = ["vehicle.acc_driver"]\n[grid]\n'
                    f'"vehicle.road_h" = [0.01, 0.02]\n')
    out = tmp_path / "out"
    monkeypatch.setattr(sweep_mod, "Engine", SeriesEngine)
    real = sweep_mod._write_series

    def full(path, series):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sweep_mod, "_write_series", full)
    doc = sweep_mod.run_sweep(spec, out, progress=False, log=lambda m: None)
    assert doc["counts"] == {"lost": 2}
    rows = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
    assert all(r["status"] == "lost" and "runs/" in r["error"] and "No space left on device" in r["error"]
               for r in rows), rows
    monkeypatch.setattr(sweep_mod, "_write_series", real)
    FakeEngine.calls.clear()
    doc = sweep_mod.run_sweep(spec, out, progress=False, log=lambda m: None)  # space again: the lost runs rerun
    assert FakeEngine.calls == [2] and doc["counts"] == {"completed": 2}
    assert len(list((out / "runs").glob("*.csv"))) == 2 and not list(out.rglob("*.partial"))
