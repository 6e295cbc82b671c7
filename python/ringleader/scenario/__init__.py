"""Scenario files: TOML -> validated, frozen dataclasses (``parse``), the safe force-expression
compiler (``expr``) and the errors of user input (``errors``).

The lowest layer of the package: it imports nothing else of ``ringleader`` (docs/design.md,
"Layers"). Everything public of :mod:`ringleader.scenario.parse` is importable from here
(``from ringleader.scenario import load_scenario``).
"""

from __future__ import annotations

from .errors import EXIT_BAD_INPUT, ExprError, OneLineParser
from .parse import *  # noqa: F401,F403  (the documented names, listed in parse.__all__)
from .parse import __all__ as _parse_all

__all__ = ["EXIT_BAD_INPUT", "ExprError", "OneLineParser", *_parse_all]
