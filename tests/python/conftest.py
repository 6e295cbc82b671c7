"""Shared fixtures. The tests run against the installed package (pip install .)."""

import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper"


@pytest.fixture(scope="session")
def paper_runs():
    """The six paper scenarios, each simulated once per test session (deterministic)."""
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = simulate(load_scenario(PAPER / f"{name}.toml"))
        return cache[name]

    return get
