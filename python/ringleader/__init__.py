"""ringleader: decentralized formation control of mobile-robot teams.

The control law of Rezaee & Abdollahi (IEEE TIE 2014) in a C++17/Eigen core (``ringleader._core``),
with scenario files, a deterministic simulator, metrics, plots and the ``ringleader`` CLI.

The compiled names (``World``, ``WorldF32``, ``Controller``) are loaded on first use, so the pure
Python modules (scenario loading, metrics, plots) import without the compiled core.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = [
    "Controller",
    "STATUS_FLAGS",
    "World",
    "WorldF32",
    "ScenarioError",
    "load_scenario",
    "simulate",
    "__version__",
]

_CORE_NAMES = {"Controller", "STATUS_FLAGS", "World", "WorldF32", "ellipse_of_rectangle"}


def __getattr__(name: str):  # PEP 562: lazy access to the compiled core and heavier modules
    if name in _CORE_NAMES:
        from . import _core

        return getattr(_core, name)
    if name == "ScenarioError":
        from .scenario import ScenarioError

        return ScenarioError
    if name == "load_scenario":
        from .scenario import load_scenario

        return load_scenario
    if name == "simulate":
        from .sim import simulate

        return simulate
    raise AttributeError(f"module 'ringleader' has no attribute {name!r}")
