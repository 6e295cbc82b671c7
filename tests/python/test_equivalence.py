"""simulate's network mode equals the centralized stepper where it should (issue 9, item 5).

Over an ideal network (control period = run.dt, no impairment) every robot node uses its peers'
states said at the previous tick: a one-period delay that is inherent to a network. The
centralized stepper has the same option (``[run] knowledge = "held"``: the others' states as of
the previous step, a leader copy per robot with its own team view), and the two must then agree
to rounding: the network mode is the same law, not an approximation of it. The leader agreement
is off in the network runs (leader_consensus = 0): it is what a network adds beyond the law (the
copies, each with its own team view near an obstacle, differ by ~1e-6 and the agreement would
pull them together, which the stepper does not model). The fresh stepper is the control: it is
measurably farther away.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from ringleader.scenario import load_scenario
from ringleader.sim import simulate

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper"


def _variant(src: Path, tmp: Path, name: str, *, network: bool, knowledge: str,
             t_end: float, extra: str = "") -> Path:
    text = src.read_text() + extra
    text = re.sub(r"(?m)^t_end\s*=.*$", f"t_end = {t_end}", text)
    if knowledge != "fresh":
        text = re.sub(r"(?m)^\[run\]\s*$", f'[run]\nknowledge = "{knowledge}"', text)
    if network:
        text += "\n[network]\ncontrol_period = 0.001\nleader_consensus = 0.0\n"
    p = tmp / f"{name}.toml"
    p.write_text(text)
    return p


def _final(res, t: float) -> dict[int, np.ndarray]:
    ids, pos, vel, _status = res.traj.at(t)
    return {int(i): np.concatenate([p, v]) for i, p, v in zip(ids, pos, vel) if i > 0}


def _worst(a: dict, b: dict) -> float:
    assert sorted(a) == sorted(b) and len(a) >= 4, (sorted(a), sorted(b))
    return max(float(np.max(np.abs(a[i] - b[i]))) for i in a)


OWN_FORCE = """
[[robots]]
id = 5
position = [-6.0, 30.0]
force = ["4", "-2"]
"""


@pytest.mark.parametrize("case, t, tol", [
    ("scenario1", 50.0, 1e-6),
    ("scenario2", 50.0, 1e-6),
    ("scenario3", 40.0, 1e-4),
    ("scenario3+own-force", 40.0, 1e-4),
])
def test_an_ideal_network_equals_the_stepper_with_held_knowledge(tmp_path, case, t, tol):
    base, _, own = case.partition("+")
    src = PAPER / f"{base}.toml"
    extra = OWN_FORCE if own else ""
    net = simulate(load_scenario(_variant(src, tmp_path, "net", network=True, knowledge="fresh",
                                          t_end=t, extra=extra)))
    held = simulate(load_scenario(_variant(src, tmp_path, "held", network=False,
                                           knowledge="held", t_end=t, extra=extra)))
    fresh = simulate(load_scenario(_variant(src, tmp_path, "fresh", network=False,
                                            knowledge="fresh", t_end=t, extra=extra)))
    a, h, f = _final(net, t), _final(held, t), _final(fresh, t)
    d_held, d_fresh = _worst(a, h), _worst(a, f)
    assert d_held <= tol, (case, d_held)
    # the control: the stepper with fresh knowledge is not the network's law (measured 1e-3 and
    # more), so the equality above is not a tolerance wide enough to hide any difference
    assert d_fresh > 100 * max(d_held, 1e-12) and d_fresh > 1e-5, (case, d_fresh, d_held)
    if own:
        assert 5 in a and math.isfinite(float(a[5][0]))
