"""The project's own error types. The CLI prints one line for these and exits non-zero."""

from __future__ import annotations

from pathlib import Path


class CkanioError(Exception):
    """Base class: anything the user can fix (bad file, bad argument, missing run)."""


class DataError(CkanioError):
    """A data file is missing, malformed, or holds samples we refuse to use.

    The message always names the file and the problem: ``DataError(path, "missing key 'synced/time'")``
    reads ``<path>: missing key 'synced/time'``.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class RunError(CkanioError):
    """A run folder is missing, incomplete or corrupt."""

    def __init__(self, path: str | Path, problem: str) -> None:
        self.path = str(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")
