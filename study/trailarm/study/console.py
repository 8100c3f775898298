"""Console output that never turns a written result into a failure (issue 21, item 4; R41).

Once a command has written its results, a console problem -- stdout closed (``>&-``: ``sys.stdout`` is None), a
full device (``> /dev/full``), a closed pipe (``| head``) -- must not change the exit code or print a traceback: the
text is dropped, and one warning goes to stderr if stderr can still take it.
"""

from __future__ import annotations

import sys

_warned = False


def _stream(err: bool):
    return sys.stderr if err else sys.stdout


def say(text: str, err: bool = False) -> bool:
    """Print ``text`` (to stderr with ``err``); False (and one warning on stderr) if the console refused it."""
    global _warned
    stream = _stream(err)
    if stream is None:
        return False
    try:
        print(text, file=stream)
        stream.flush()
        return True
    except (OSError, ValueError) as exc:  # ENOSPC, EPIPE, EIO; ValueError: a closed file
        if not err and not _warned:
            _warned = True
            say(f"warning: the console output could not be written ({exc.__class__.__name__}: {exc}); the results "
                f"are not affected", err=True)
        return False


def flush_all() -> None:
    """Flush stdout and stderr, ignoring a closed, missing or full console (the process is ending)."""
    for stream in (sys.stdout, sys.stderr):
        if stream is None:
            continue
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
