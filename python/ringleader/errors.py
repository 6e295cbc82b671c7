"""Error types for user input (scenario files and force expressions).

The CLI catches :class:`ScenarioError`, prints ``str(e)`` as one line on stderr and exits 2.
"""

from __future__ import annotations

__all__ = ["ExprError", "ScenarioError"]


class ExprError(ValueError):
    """A force expression is not in the allowed language or exceeds the core's capacity."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message


class ScenarioError(Exception):
    """A scenario is invalid.

    Attributes:
        file: the scenario file (as given by the caller).
        key: dotted path of the offending key, e.g. ``robots[2].position`` (0-based array
            indices) or ``formation.radius``; ``""`` for whole-file problems; ``--t-end`` /
            ``--dt`` for bad command-line overrides.
        message: what is wrong.
    """

    def __init__(self, file: str, key: str, message: str) -> None:
        super().__init__(file, key, message)
        self.file = str(file)
        self.key = str(key)
        self.message = str(message)

    def __str__(self) -> str:
        if self.key:
            return f"{self.file}: {self.key}: {self.message}"
        return f"{self.file}: {self.message}"
