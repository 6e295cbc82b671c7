"""The one-process runtimes: ``simulate``'s centralized stepper (``central``), its network mode
(``netsim``: every robot's node in one process) and the adapter over the core's robot node that
both the network mode and ``ringleader agent`` run (``runtime``).

``from ringleader.sim import simulate`` is the documented entry point (README).
"""

from __future__ import annotations

from .central import CENTRAL_ACTIONS, build_world, simulate
from ..results import SimResult

__all__ = ["CENTRAL_ACTIONS", "SimResult", "build_world", "simulate"]
