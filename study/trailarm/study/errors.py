"""The application's own errors: each derives from :class:`trailarm.errors.TrailarmError` (the CLI maps exactly
those to exit code 2 with their one-line message) and from the built-in type callers already catch."""

from __future__ import annotations

from trailarm.errors import TrailarmError


class StudyError(TrailarmError):
    """Base class of the errors of :mod:`trailarm.study` (bad input a user can fix, a run that failed)."""


class UsageError(StudyError, ValueError):
    """A command-line or API argument that is invalid: the message names it and says what to give instead."""


class MissingInputError(StudyError, FileNotFoundError):
    """A file the command needs is missing (a build output, a results folder): the message says how to make it."""


class RunFailedError(StudyError, RuntimeError):
    """A simulation of a report, swap or sweep stopped, or its engine could not run it: the message names the run."""
