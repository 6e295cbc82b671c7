"""The old path of :mod:`ringleader.report.output` (before the package's layers), kept for
scripts/reproduce.py; new code imports ``ringleader.report.output``."""

from __future__ import annotations

from .report.output import *  # noqa: F401,F403
from .report.output import __all__  # noqa: F401
