"""run.mcap (report/mcap.py): written by every `simulate` run (and every `swarm` run:
test_live.py), read back with the mcap package's reader; its messages agree with
trajectory.csv sample for sample."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

import mcap.reader as mcap_reader
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def read_mcap(path: Path):
    """(messages per topic, {topic: [(log_time ns, decoded JSON)]}, {topic: schema name})."""
    msgs: dict = defaultdict(list)
    schemas = {}
    with open(path, "rb") as f:
        reader = mcap_reader.make_reader(f)
        summary = reader.get_summary()
        counts = {summary.channels[c].topic: n
                  for c, n in summary.statistics.channel_message_counts.items()}
        for schema, channel, message in reader.iter_messages():
            schemas[channel.topic] = schema.name
            assert channel.message_encoding == "json"
            msgs[channel.topic].append((message.log_time, json.loads(message.data)))
    return counts, msgs, schemas


def read_csv(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def check_against_trajectory(out: Path) -> dict:
    """The assertions shared by the simulate and swarm tests; returns the messages."""
    counts, msgs, schemas = read_mcap(out / "run.mcap")
    rows = read_csv(out / "trajectory.csv")
    t, ids = rows[:, 0], rows[:, 1].astype(int)
    times = np.unique(t)
    robot_times = np.unique(t[ids >= 1])
    leader_times = np.unique(t[ids == 0])
    assert schemas["/robots"] == "foxglove.PosesInFrame"
    assert schemas["/robots/scene"] == "foxglove.SceneUpdate"
    assert schemas["/leader"] == "foxglove.PoseInFrame"
    assert schemas["/obstacles"] == "foxglove.SceneUpdate"
    assert counts["/robots"] == robot_times.size
    assert counts["/robots/scene"] == robot_times.size
    assert counts["/leader"] == leader_times.size
    assert counts["/formation_error"] == times.size
    assert counts["/obstacles"] == 1
    # every sample: the same robots at the same places, in increasing id order
    by_t = {}
    for k in range(rows.shape[0]):
        by_t.setdefault(round(t[k] * 1e9), []).append(rows[k])
    for (ns, poses), (ns2, scene) in zip(msgs["/robots"], msgs["/robots/scene"]):
        assert ns == ns2
        want = [r for r in by_t[ns] if r[1] >= 1]
        got = [(p["position"]["x"], p["position"]["y"]) for p in poses["poses"]]
        assert np.allclose(got, [(r[2], r[3]) for r in want], rtol=1e-8, atol=1e-8)
        assert [e["id"] for e in scene["entities"]] == [f"robot-{int(r[1])}" for r in want]
        assert [e["metadata"][0]["value"] for e in scene["entities"]] == [
            "frozen" if r[6] == 1 else "active" for r in want]
    for ns, lead in msgs["/leader"]:
        r = [r for r in by_t[ns] if r[1] == 0][0]
        assert lead["pose"]["position"]["x"] == pytest.approx(r[2], rel=1e-8, abs=1e-8)
    return msgs


def test_simulate_writes_an_mcap_whose_channels_match_the_trajectory(tmp_path):
    out = tmp_path / "demo"
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate",
                        str(ROOT / "scenarios" / "demo.toml"), "--out", str(out), "--no-plot",
                        "--t-end", "85"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "run.mcap" in r.stdout
    msgs = check_against_trajectory(out)
    # a robot that is killed is deleted from the scene when it leaves the record
    rows = read_csv(out / "trajectory.csv")
    last6 = rows[rows[:, 1] == 6][-1, 0]
    dels = [(ns, d["id"]) for ns, m in msgs["/robots/scene"] for d in m["deletions"]]
    assert ("robot-6" in [i for _, i in dels])
    assert min(ns for ns, i in dels if i == "robot-6") > round(last6 * 1e9)
    # the scenario's two events (kill 6 at 62, add 7 at 80), at their times
    ev = [(ns, m["message"]) for ns, m in msgs["/events"]]
    assert ev == [(62_000_000_000, "kill robot 6"), (80_000_000_000, "add robot 7")]
    # the obstacle with its rectangle, ellipse and active region
    (_, obst), = msgs["/obstacles"]
    (ent,) = obst["entities"]
    assert ent["cubes"][0]["size"]["x"] == pytest.approx(6.0)
    assert len(ent["lines"]) == 2
    # the network mode's delivery (10 % loss in the demo's [network])
    (_, net), = msgs["/network"]
    assert 0.85 < net["delivery_ratio"] < 0.95
    # e(t): finite numbers once the robots are in formation
    errs = [m["error"] for _, m in msgs["/formation_error"]]
    assert Counter(type(e) for e in errs[-10:]) == Counter({float: 10})


def test_a_polygon_obstacle_is_its_polygon_in_the_mcap(tmp_path):
    """A polygon obstacle is written as its polygon (a closed line through its vertices and a
    filled fan), not its bounding box; its ellipse is the polygon's, turned by its angle."""
    import math

    from ringleader.scenario import load_scenario

    src = ROOT / "scenarios" / "robots" / "hexagon.toml"
    out = tmp_path / "hex"
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate", str(src), "--out",
                        str(out), "--no-plot", "--t-end", "2"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    (ob,) = load_scenario(src).obstacles
    _counts, msgs, _schemas = read_mcap(out / "run.mcap")
    (_, obst), = msgs["/obstacles"]
    (ent,) = obst["entities"]
    assert ent["cubes"] == []  # no bounding box
    outline, ellipse, active = ent["lines"]
    assert outline["type"] == 1  # LINE_LOOP: closed
    assert [(p["x"], p["y"]) for p in outline["points"]] == [tuple(v) for v in ob.polygon]
    (fan,) = ent["triangles"]
    assert len(fan["points"]) == 3 * (len(ob.polygon) - 2)
    # every point of the ellipse line on the polygon's ellipse A^2 u^2 + B^2 w^2 = 1 (level 1),
    # of the active region on level 1 + ra^2 = 2; the hexagon's is all but a circle: a
    # triangle's, turned, too
    from ringleader import _core
    from ringleader.report.mcap import write_mcap
    from ringleader.results import Trajectory

    tri = [(0.0, 0.0), (4.0, 1.0), (1.0, 3.0)]
    fit = _core.polygon_ellipse([list(v) for v in tri])
    assert abs(math.sin(fit["angle"])) > 0.1
    z = np.zeros((1, 2))
    write_mcap(tmp_path / "tri.mcap", Trajectory(t=np.zeros(1), ids=np.ones(1, np.int64),
                                                 pos=z + 9.0, vel=z, status=np.zeros(1, np.int8)),
               scenario_name="tri", obstacles=[{"polygon": tri}], ra=1.0)
    (_, tri_obst), = read_mcap(tmp_path / "tri.mcap")[1]["/obstacles"]
    (tri_ent,) = tri_obst["entities"]
    assert [(p["x"], p["y"]) for p in tri_ent["lines"][0]["points"]] == tri
    for ell, lines in ((ob.ellipse, (ellipse, active)),
                       ((*fit["center"], fit["a2"], fit["b2"], fit["angle"]),
                        tri_ent["lines"][1:])):
        cx, cy, a2, b2, ang = ell
        for line, level in zip(lines, (1.0, 2.0)):
            for p in line["points"]:
                dx, dy = p["x"] - cx, p["y"] - cy
                u = math.cos(ang) * dx + math.sin(ang) * dy
                w = -math.sin(ang) * dx + math.cos(ang) * dy
                assert a2 * u * u + b2 * w * w == pytest.approx(level, rel=1e-9)
