"""The old path of :mod:`ringleader.report.plot` (before the package's layers), kept for
scripts/reproduce.py; new code imports ``ringleader.report.plot``."""

from __future__ import annotations

from .report.plot import *  # noqa: F401,F403
from .report.plot import __all__  # noqa: F401
