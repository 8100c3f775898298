"""The CLI's exit codes for errors (issue 17): the project's own errors (``trailarm.errors.TrailarmError``) are user
errors, exit 2 with their one-line message; anything else is a bug, exit 3 with one line that names it as an
internal error, and the traceback only under the global ``--debug`` flag."""

from __future__ import annotations

import pytest

from trailarm.errors import TrailarmError
from trailarm.study import cli


@pytest.fixture
def command(monkeypatch):
    """Replace ``trailarm build``'s command function by one that raises the given exception."""
    monkeypatch.delenv("TRAILARM_DEBUG", raising=False)

    def install(exc: BaseException) -> None:
        def failing_build(args):
            raise exc
        monkeypatch.setattr(cli, "cmd_build", failing_build)
    return install


def test_a_bug_exits_3_with_one_line_naming_an_internal_error(command, capsys):
    command(ZeroDivisionError("float division by zero\nwith a second line"))
    assert cli.main(["build"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert err.startswith("trailarm build: internal error: ZeroDivisionError: float division by zero (+1 more lines)")
    assert "--debug" in err and "Traceback" not in err


def test_debug_flag_prints_the_traceback_of_an_internal_error(command, capsys):
    command(KeyError("missing_key"))
    assert cli.main(["--debug", "build"]) == 3
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "failing_build" in err
    assert err.rstrip().splitlines()[-1].startswith("trailarm build: internal error: KeyError: 'missing_key'")


def test_only_the_projects_errors_are_user_errors(command, capsys):
    command(TrailarmError("spec.toml: key 'x' is unknown; remove it"))
    assert cli.main(["build"]) == 2
    assert capsys.readouterr().err == "trailarm build: error: spec.toml: key 'x' is unknown; remove it\n"
    # a built-in ValueError/OSError/RuntimeError the project did not raise on purpose is a bug, not a user error
    for exc in (ValueError("math domain error"), RuntimeError("boom"), OSError("disk")):
        command(exc)
        assert cli.main(["build"]) == 3, exc
        assert "internal error" in capsys.readouterr().err
