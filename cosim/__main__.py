"""``python -m cosim`` = the ``trailarm`` command."""

from cosim.cli import entry

entry()
