"""The project's own error types. The CLI prints one line for these and exits non-zero."""

from __future__ import annotations

import sys
from pathlib import Path


class CkanioError(Exception):
    """Base class: anything the user can fix (bad file, bad argument, missing run)."""


class _PathError(CkanioError):
    """``<path>: <problem>``; picklable, so it crosses from a worker process intact."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __reduce__(self):
        return type(self), (self.path, self.problem)


class DataError(_PathError):
    """A data file is missing, malformed, or holds samples we refuse to use.

    The message always names the file and the problem: ``DataError(path, "missing key 'synced/time'")``
    reads ``<path>: missing key 'synced/time'``.
    """


class RunError(_PathError):
    """A run folder is missing, incomplete or corrupt."""


class OutputError(_PathError):
    """An output folder or file cannot be written without touching something ckanio did not create."""


class UsageError(CkanioError):
    """A request that cannot be carried out as given (unknown model, a loss the model cannot do,
    a bad setting); raised by the resolve step before anything is written."""


def warn(where: str | Path, message: str) -> None:
    """A warning the user should read (data skipped, a setting ignored): one line on stderr, ``warning: WHERE: MESSAGE``."""
    print(f"warning: {where}: {message}", file=sys.stderr, flush=True)
