"""The old path of :mod:`ringleader.report.metrics` (before the package's layers), kept for
scripts/reproduce.py; new code imports ``ringleader.report.metrics``."""

from __future__ import annotations

from .report.metrics import *  # noqa: F401,F403
from .report.metrics import __all__  # noqa: F401
