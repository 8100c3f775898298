"""``python -m trailarm ...`` -- the same command line as the ``trailarm`` console script."""

from trailarm.study.cli import entry

if __name__ == "__main__":
    entry()
