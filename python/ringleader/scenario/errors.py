"""Error types for user input (scenario files and force expressions).

The CLI catches :class:`ScenarioError`, prints ``str(e)`` (always one line) on stderr and exits 2.
"""

from __future__ import annotations

import argparse

__all__ = ["ExprError", "OneLineParser", "ScenarioError", "EXIT_BAD_INPUT"]

EXIT_BAD_INPUT = 2


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit status 2, like a bad
    scenario: "ringleader swarm: argument --speed: ..." (no usage block)."""

    def error(self, message: str) -> None:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: {message}\n")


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
        """One line, always: characters that are not printable (a newline in a quoted TOML key
        or in a file name, an escape sequence) are shown escaped, and a very long key or
        message is cut."""
        file, key, msg = _one_line(self.file), _one_line(self.key, 200), _one_line(self.message,
                                                                                 1000)
        if key:
            return f"{file}: {key}: {msg}"
        return f"{file}: {msg}"


def _one_line(s: str, limit: int = 0) -> str:
    if not s.isprintable():
        s = "".join(c if c.isprintable() else repr(c)[1:-1] for c in s)
    if limit and len(s) > limit:
        s = s[:limit] + "..."
    return s
