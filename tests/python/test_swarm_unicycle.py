"""Unicycle robots in ``ringleader swarm`` (issue 13): each robot process says state message v2
(its heading, 128 bytes) over Zenoh, over the mesh and through a relay, and the orchestrator
records what ``simulate`` records for a unicycle: the axle centre, theta, v, omega.

The real-process runs are short (t = 6 at x2; the safety counters' head-on pair t = 3) so that
this file stays well under a minute."""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

from swarm_util import agent_stats, refused_in_mission, results, run_swarm

UNICYCLES = """name = "{name}"
[robot]
mass = 1.0
damping = 1.0
kd = 9.0
max_force = 20.0
model = "unicycle"
lookahead = 0.2
max_speed = 4.0
max_turn_rate = 6.0
[formation]
radius = 3.0
ks = 100.0
kr = 10.0
charge = 10.0
[leader]
position = [0.0, 0.0]
velocity = [0.6, 0.3]
[[robots]]
position = [1.0, 0.0]
heading = 1.0
[[robots]]
position = [0.0, 1.5]
[[robots]]
position = [-1.0, 0.2]
heading = -2.0
[[robots]]
position = [0.3, -1.2]
heading = 2.5
[safety]
min_separation = 0.5
[network]
control_period = 0.02
silent_timeout = 1.0
[run]
t_end = {t_end}
{events}"""
STARTS = {1: (1.0, 0.0, 1.0), 2: (0.0, 1.5, 0.0), 3: (-1.0, 0.2, -2.0), 4: (0.3, -1.2, 2.5)}
LOOKAHEAD = 0.2


def _scenario(tmp_path, name="uni", t_end=6.0, events=""):
    p = tmp_path / f"{name}.toml"
    p.write_text(UNICYCLES.format(name=name, t_end=t_end, events=events))
    return p


def _csv(out):
    return np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)


def _lateral_motion(rows) -> float:
    """The largest sideways displacement of a robot between two samples, across its heading
    at the middle of the interval (a unicycle cannot move sideways: its axle's chord is along
    theta + omega h / 2, U5; a look-ahead point moves sideways by l omega h when it turns)."""
    th = np.unwrap(rows["theta"])
    dx, dy = np.diff(rows["x"]), np.diff(rows["y"])
    mid = th[:-1] + 0.5 * np.diff(th)
    return float(np.max(np.abs(-dx * np.sin(mid) + dy * np.cos(mid))))


@pytest.mark.parametrize("relays", [0, 1], ids=["mesh", "relayed"])
def test_a_unicycle_swarm_says_v2_forms_and_records_the_axle_and_heading(tmp_path, relays):
    p = _scenario(tmp_path, f"uni{relays}")
    out = tmp_path / "o"
    extra = ["--relays", str(relays)] if relays else []
    r = run_swarm(p, out, *extra, speed=2.0, timeout=120.0)
    assert r.returncode == 0, r.stderr[-3000:]
    m, n = results(out)
    assert m["formed"] is True and "verdict: formed" in r.stdout, r.stdout[-2000:]
    # trajectory.csv: simulate's unicycle columns
    assert (out / "trajectory.csv").read_text().splitlines()[0] == \
        "t,id,x,y,vx,vy,status,theta,v,omega"
    a = _csv(out)
    rob = a[a["id"] > 0]
    assert sorted(set(rob["id"].astype(int))) == [1, 2, 3, 4]
    for rid, (x0, y0, th0) in STARTS.items():  # t = 0: the axle where the scenario puts it
        first = rob[(rob["id"] == rid) & (rob["t"] == 0.0)]
        assert len(first) == 1, rid
        assert first["x"][0] == pytest.approx(x0, abs=1e-9)
        assert first["y"][0] == pytest.approx(y0, abs=1e-9)
        assert first["theta"][0] == pytest.approx(th0, abs=1e-9)
    th, v = rob["theta"], rob["v"]
    # the axle's velocity is along the heading (the CSV's 10 significant digits)
    np.testing.assert_allclose(rob["vx"], v * np.cos(th), atol=1e-7)
    np.testing.assert_allclose(rob["vy"], v * np.sin(th), atol=1e-7)
    assert np.max(np.abs(v)) > 0.5 and np.max(np.abs(rob["omega"])) > 1.0  # it drove and turned
    for rid in STARTS:  # and the rows are the axle's: no sideways motion between samples
        assert _lateral_motion(rob[rob["id"] == rid]) < 2e-3, rid
    # every robot said v2 (128 bytes) and every peer's states were taken, none refused (but the
    # end of the mission's race: swarm_util.refused_in_mission)
    stats = agent_stats(out)
    assert len(stats) == 4
    for s in stats:
        assert s["state_message_bytes"] == 128, s["id"]
        assert s["oversize_dropped"]["state"] == 0 and s["oversize_dropped"]["batch"] == 0
        peers = s["peers"]
        assert refused_in_mission(peers, len(stats) - 1) == {}, (s["id"], peers["rejected"])
        for j in STARTS:
            if j != s["id"]:
                # (of 301 ticks: a loaded machine loses some over the mesh, none refused)
                assert peers["peers"][str(j)]["accepted"] > 100, (s["id"], j)
        if relays:  # through the relay's batches (v2: 128-byte records)
            assert s["batches"] > 100 and s["bad_batches"] == 0
            assert peers["relay"]["malformed_batches"] == 0
    # [safety]: metrics.json has the safety filter's counts as simulate writes them, the
    # orchestrator's sums of the agents' statistics files (each robot's control ticks with the
    # flag: at most its ticks), in network.json's agents too (docs/metrics.md)
    by = m["safety_by_robot"]
    assert sorted(by, key=int) == ["1", "2", "3", "4"], by
    for s in stats:
        c = s["safety"]
        assert by[str(s["id"])] == c, (s["id"], by, c)
        assert 0 <= c["active"] <= s["ticks"] and 0 <= c["infeasible"] <= s["ticks"], s["id"]
    assert m["safety_active_steps"] == sum(c["active"] for c in by.values())
    assert m["safety_infeasible_steps"] == sum(c["infeasible"] for c in by.values())
    assert sorted((a["id"], a["safety"]["active"]) for a in n["agents"]) == \
        sorted((s["id"], s["safety"]["active"]) for s in stats)
    rej = n["observer_rejected"]
    for why in ("no_heading", "oversized", "truncated", "malformed", "implausible"):
        assert rej.get(why, 0) == 0, rej
    if relays:
        line = (out / "agents" / "relay1.log").read_text()
        got = re.search(r"forwarded (\d+) in (\d+) batches, dropped (\d+)", line)
        assert got, line
        assert int(got.group(1)) > 800 and int(got.group(3)) == 0, line


def test_a_restarted_unicycle_starts_at_its_last_axle_and_heading(tmp_path):
    # The orchestrator restarts a robot where it was last seen: for a unicycle its axle centre
    # (not the look-ahead point the message says) and the heading it last said (not the
    # scenario's start heading), as simulate's network mode does.
    p = _scenario(tmp_path, "urestart", t_end=5.0,
                  events='[[events]]\nt = 2.5\naction = "restart"\nrobot = 2\n')
    out = tmp_path / "o"
    r = run_swarm(p, out, speed=2.0, timeout=120.0)
    assert r.returncode == 0, r.stderr[-3000:]
    assert sorted(s["incarnation"] for s in agent_stats(out) if s["id"] == 2) == [2]
    _m, n = results(out)
    restart = [e for e in n["events"] if e["action"] == "restart"]
    assert len(restart) == 1 and "heading" in restart[0], n["events"]
    pos, heading = restart[0]["position"], restart[0]["heading"]
    # what it was told is where the old process was last seen: its last row before the restart
    a = _csv(out)
    q = a[(a["id"] == 2) & (a["t"] <= restart[0]["applied_at"] + 1e-9)]
    last = q[-1]
    assert math.hypot(pos[0] - last["x"], pos[1] - last["y"]) < 0.05, (pos, last)
    assert abs(math.remainder(heading - last["theta"], 2 * math.pi)) < 0.05, (heading, last)
    assert abs(math.remainder(heading - STARTS[2][2], 2 * math.pi)) > 0.1  # not its start
    # and the new process started there: axle and heading
    new = next(s for s in agent_stats(out) if s["id"] == 2)
    assert new["start_pose"] == pytest.approx([pos[0], pos[1], heading], abs=1e-12)


def _lockstep(scn, n_ticks):
    """The scenario's robots (RobotRuntime, the node every runtime runs) in one process, as
    simulate's network mode ticks them: (robot id, payload) of every message said, per tick."""
    from ringleader.sim.runtime import RobotRuntime

    robots = {r.id: RobotRuntime(scn, r.id, position=r.position, velocity=r.velocity)
              for r in scn.robots}
    said, ticks = [], []
    for k in range(n_ticks + 1):
        t = k * 0.02
        for o in robots.values():
            o.take_in([], said, t)
        said = [(rid, robots[rid].tick(t, advance=k < n_ticks)) for rid in sorted(robots)]
        ticks.append(said)
    return ticks


def test_the_observer_builds_from_v2_messages_the_trajectory_simulate_builds(tmp_path):
    # The oracle: simulate's network mode, which records each unicycle's pose from the robot
    # itself (the node's axle, heading, v, omega); the observer has only the messages.
    from ringleader.scenario import load_scenario
    from ringleader.sim.netsim import simulate_network
    from ringleader.swarm.orchestrator import Orchestrator, _swarm_result, build_trajectory
    from ringleader.transport import codec

    scn = load_scenario(_scenario(tmp_path, "obs", t_end=3.0))
    want = simulate_network(scn)
    orc = Orchestrator(scn, out=tmp_path / "o", speed=1.0, cli_spec={}, seed=None, flags=[],
                       swarm_name="obs")

    class Link:
        def __init__(self) -> None:
            self.states: list = []

        def drain_states_raw(self):
            out, self.states = self.states, []
            return out

        def drain_presence(self):
            return []

    orc.link = Link()
    for rid in STARTS:
        orc.launched[rid] = {1}
    orc.t0 = time.time() - 4.0  # mission time 4: every stamp is in the past
    key = "ringleader/obs/state/{}".format
    for said in _lockstep(scn, 150):
        assert all(len(p) == codec.STATE_SIZE_V2 for _, p in said)
        orc.link.states = [(key(rid), p) for rid, p in said]
        orc._observe()
    # a unicycle's message without its heading (v1), or with another lookahead, is refused
    v1 = codec.encode(1, 1, 10_000, 2.0, 1.0, 0.0, 0.0, 0.0, 10.0, math.inf, 0.0, 0.0, 0.0, 0.0)
    other = codec.encode(2, 1, 10_000, 2.0, 1.0, 0.0, 0.0, 0.0, 10.0, math.inf, 0.0, 0.0, 0.0,
                         0.0, theta=0.0, lookahead=0.5)
    orc.link.states = [(key(1), v1), (key(2), other)]
    orc._observe()
    assert orc.observer_rejects == {"no_heading": 1, "implausible": 1}
    traj, _spread = build_trajectory(orc)
    w = want.traj
    np.testing.assert_array_equal(traj.t, w.t)
    np.testing.assert_array_equal(traj.ids, w.ids)
    np.testing.assert_allclose(traj.pos, w.pos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.vel, w.vel, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.pose, w.pose, rtol=0, atol=1e-9)
    # min_pair_distance of the look-ahead points, as simulate measures it
    stats = _swarm_result(scn, traj, orc, False, {}).stats
    assert stats["min_pair_distance"] == pytest.approx(want.stats["min_pair_distance"],
                                                       abs=1e-12)
    assert orc._last_position(1) == pytest.approx(tuple(traj.pos[traj.ids == 1][-1]),
                                                  abs=1e-12)  # a restart starts at the axle
    orc.log.close()


@pytest.mark.parametrize("model, value", [("unicycle", "nan"), ("point", "1.0")])
def test_a_bad_heading_flag_is_refused_with_one_line_naming_it(tmp_path, model, value):
    import subprocess
    import sys

    text = UNICYCLES.format(name="h", t_end=1.0, events="")
    if model == "point":  # the same mission with the paper's robots (no heading keys)
        text = re.sub(r'model = "unicycle"\n(.*\n){3}', "", text)
        text = re.sub(r"heading = .*\n", "", text).replace("[safety]\nmin_separation = 0.5\n", "")
    p = tmp_path / "h.toml"
    p.write_text(text)
    r = subprocess.run([sys.executable, "-m", "ringleader.swarm.agent", "--scenario", str(p),
                        "--id", "1", "--swarm", "h", f"--heading={value}"],
                       capture_output=True, text=True, timeout=60, check=False)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--heading" in lines[0] and "Traceback" not in r.stderr, r.stderr


HEAD_ON = """name = "{name}"
[robot]
mass = 1.0
damping = 1.0
kd = 9.0
max_force = 20.0
[[robots]]
position = [-2.0, 0.0]
force = ["20", "0"]
[[robots]]
position = [2.0, 0.0]
force = ["-20", "0"]
{safety}
[network]
control_period = 0.02
silent_timeout = 1.0
[run]
t_end = 3.0
"""


def test_a_swarm_counts_the_safety_filters_binding_ticks_per_robot(tmp_path):
    # Two point robots pushed at each other by their own forces (20 each, within max_force):
    # with min_separation 0.5 each robot's barrier binds from its first tick that knows the
    # other on (the pair's barrier caps the push even 4 apart), until the end, so both robots
    # count most of their ticks; without [safety] the keys are not in metrics.json. simulate's
    # network mode of the same file is the figure a real run comes near (the first ticks of a
    # real run may not know the other yet).
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    p = tmp_path / "headon.toml"
    p.write_text(HEAD_ON.format(name="headon", safety="[safety]\nmin_separation = 0.5"))
    sim = simulate(load_scenario(p)).stats["safety_by_robot"]
    assert sim[1]["active"] > 140 and sim[2]["active"] > 140, sim  # of 150 ticks
    out = tmp_path / "o"
    r = run_swarm(p, out, speed=2.0, timeout=120.0)
    assert r.returncode == 0, r.stderr[-3000:]
    m, _n = results(out)
    by = m["safety_by_robot"]
    assert sorted(by) == ["1", "2"], by
    for s in agent_stats(out):
        c = by[str(s["id"])]
        assert c == s["safety"], (c, s["safety"])
        assert s["ticks"] // 2 < c["active"] <= s["ticks"], (s["id"], c, s["ticks"])
        assert c["infeasible"] == 0
    assert m["safety_active_steps"] == by["1"]["active"] + by["2"]["active"]
    q = tmp_path / "off.toml"
    q.write_text(HEAD_ON.format(name="headoff", safety=""))
    r = run_swarm(q, tmp_path / "off", speed=4.0, timeout=120.0)
    assert r.returncode == 0, r.stderr[-3000:]
    m, _n = results(tmp_path / "off")
    assert not [k for k in m if k.startswith("safety_")], m
