"""``python -m cosim`` = the ``trailarm`` command."""

import sys

from cosim.cli import main

sys.exit(main())
