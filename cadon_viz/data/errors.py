"""The one exception type the data layer raises for bad input."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cadon_viz.errors import UserError


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a dataset file.

    Attributes:
        path: The file (or folder) at fault.
        reason: What is wrong with it, in words a user can act on.
    """

    path: Path
    reason: str

    def __str__(self) -> str:
        return f"{self.path}: {self.reason}"


class DatasetError(UserError):
    """Raised for any unreadable, missing or malformed dataset file.

    The message always starts with the offending path, so a user knows which
    file to fix; ``problems`` holds every problem found when several were
    collected at once.
    """

    def __init__(self, path: Path | str, reason: str, problems: list[Problem] | None = None):
        self.path = Path(path)
        self.reason = reason
        self.problems = problems if problems is not None else [Problem(self.path, reason)]
        super().__init__(f"{self.path}: {reason}")

    def __reduce__(self):  # picklable, e.g. back from a worker process
        return (type(self), (self.path, self.reason, self.problems))
