"""simulate's network mode (one process, deterministic): the same RobotRuntime per robot as the
swarm, ticking at the control period with sample-and-hold knowledge and seeded impairments."""

import subprocess
import sys

import numpy as np
import pytest

from ringleader.report.output import run_metrics
from ringleader.scenario import load_scenario
from ringleader.sim import simulate
from swarm_util import scenario


def _final(res):
    return run_metrics(res)


def test_same_file_same_bytes(tmp_path):
    p = scenario(tmp_path, "det", n=5, t_end=6.0, network="loss = 0.2\nlatency = \"30ms\"\nseed = 4")
    outs = []
    for k in range(2):
        r = subprocess.run([sys.executable, "-m", "ringleader.cli", "simulate", str(p), "--out",
                            str(tmp_path / f"o{k}"), "--no-plot"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        outs.append((tmp_path / f"o{k}" / "trajectory.csv").read_bytes())
    assert outs[0] == outs[1]


def test_no_impairment_matches_the_centralized_stepper_at_rest(tmp_path):
    # At the end of a fixed-centre run both runtimes sit at the same regular polygon.
    p = scenario(tmp_path, "same", n=5, t_end=12.0)
    net = _final(simulate(load_scenario(p)))
    import dataclasses

    central = _final(simulate(dataclasses.replace(load_scenario(p), network=None)))
    assert len(net["final_sides"]) == len(central["final_sides"]) == 5
    np.testing.assert_allclose(np.sort(net["final_sides"]), np.sort(central["final_sides"]),
                               rtol=1e-4)


def test_loss_lowers_delivery_but_the_polygon_forms(tmp_path):
    p = scenario(tmp_path, "loss", n=5, t_end=12.0, network="loss = 0.3\nseed = 2")
    res = simulate(load_scenario(p))
    m = _final(res)
    assert m["final_side_spread"] < 0.02
    got = sum(v["delivered"] for s in res.network["robots"] for v in s["receive_path"].values())
    offered = sum(v["offered"] for s in res.network["robots"] for v in s["receive_path"].values())
    assert 0.65 < got / offered < 0.75


def test_an_impair_event_changes_the_links_from_then_on(tmp_path):
    ev = '[[events]]\nt = 4.0\naction = "impair"\nloss = 1.0\nfrom = [5]'
    p = scenario(tmp_path, "impair", n=5, t_end=10.0, events=ev)
    res = simulate(load_scenario(p))
    # robot 5's messages stop reaching anyone at t = 4: the others forget it and form a square
    # around the leader... while robot 5 still hears them and is pushed out of their polygon.
    ids, pos, _vel, _st = res.traj.at(res.t_end)
    at = {int(i): pos[k] for k, i in enumerate(ids)}
    d = sorted(float(np.linalg.norm(at[a] - at[b])) for a in (1, 2, 3, 4) for b in (1, 2, 3, 4)
               if a < b)
    assert max(d[:4]) - min(d[:4]) < 0.01 * d[0]  # four equal sides ...
    assert d[4] == pytest.approx(d[0] * 2 ** 0.5, rel=0.01)  # ... and two equal diagonals
    others = [s for s in res.network["robots"] if s["id"] != 5]
    assert sorted(s["id"] for s in others) == [1, 2, 3, 4]
    for s in others:
        assert s["receive_path"]["5->%d" % s["id"]]["dropped_loss"] > 250
        assert any(f["peer"] == 5 for f in s["forgotten"])


def test_a_partition_splits_and_the_heal_reunites(tmp_path):
    ev = ('[[events]]\nt = 3.0\naction = "partition"\ngroups = [[1, 2], [3, 4]]\n'
          '[[events]]\nt = 6.0\naction = "heal"')
    p = scenario(tmp_path, "part", n=4, t_end=12.0, events=ev)
    res = simulate(load_scenario(p))
    robots = res.network["robots"]
    assert sorted(s["id"] for s in robots) == [1, 2, 3, 4]
    for s in robots:  # each forgets the other group (silent), and only it
        other = [3, 4] if s["id"] in (1, 2) else [1, 2]
        assert sorted(f["peer"] for f in s["forgotten"] if f["why"] == "silent") == other
    assert _final(res)["final_side_spread"] < 0.02  # without the heal: 2.0 (two 2-gons)


def test_stop_and_resume_a_hung_robot_is_forgotten_then_comes_back(tmp_path):
    ev = ('[[events]]\nt = 3.0\naction = "stop"\nrobot = 4\n'
          '[[events]]\nt = 6.0\naction = "resume"\nrobot = 4')
    p = scenario(tmp_path, "stop", n=4, t_end=14.0, events=ev)
    res = simulate(load_scenario(p))
    others = [s for s in res.network["robots"] if s["id"] != 4]
    assert sorted(s["id"] for s in others) == [1, 2, 3]
    for s in others:
        t = [f["t"] for f in s["forgotten"] if f["peer"] == 4]
        assert t and 3.9 < t[0] < 4.2  # silent for silent_timeout = 1 s
        assert s["peers"]["peers"]["4"]["live"]  # and known again after the resume
    assert _final(res)["final_side_spread"] < 0.02


def test_clock_skew_shifts_a_leader_copy_by_the_leader_speed_times_the_skew(tmp_path):
    skew = 0.2  # s: robot 2's clock is ahead by this much
    p = scenario(tmp_path, "skew", n=4, t_end=12.0, leader='force = ["8", "0"]',
                 network=f'[network.skew]\n"2" = {skew}')
    res = simulate(load_scenario(p))
    ids, _pos, vel, _st = res.traj.at(res.t_end)
    v = float(np.linalg.norm(vel[ids == 0][0]))  # the leader's speed (0.8 = 8 / (B + kd))
    spread = [s for t, s in res.network["leader_copy_spread"] if t >= 1.0]
    assert len(spread) > 500  # a sample every control period
    # robot 2's copy is v x skew ahead of the three others' (as the observer sees it, at true
    # time), so the greatest distance of a copy from the mean of the four is 3/4 of that.
    # The agreement does not change it: each heard copy is compared with one's own copy at the
    # sender's stamp, in the sender's clock, so a skew is invisible to it (measured: the same
    # spread, 0.1200, with leader_consensus = 0.1 and = 0; the agreement is tested below).
    # Measured 0.11994 .. 0.12001 for t >= 1 s.
    assert min(spread) == pytest.approx(0.75 * v * skew, rel=0.01)
    assert max(spread) == pytest.approx(0.75 * v * skew, rel=0.01)
    assert _final(res)["final_side_spread"] < 0.10  # still a (moving, sheared) square


AGREE = """name = "agree"
[robot]
mass = 1.0
damping = 1.0
kd = 9.0
max_force = 20.0
[formation]
radius = 3.0
ks = 100.0
kr = 10.0
charge = 10.0
[leader]
position = [4.0, 5.0]
force = ["8", "8"]
[avoidance]
ra = 1.0
kp = 10.0
tau = 4.0
field = "rotational"
[[obstacles]]
center = [23.0, 27.0]
half_size = [3.0, 2.0]
[network]
control_period = 0.02
silent_timeout = 1.0
loss = 0.2
latency = "20ms"
seed = 2
leader_consensus = {consensus}
[run]
t_end = 60.0
"""


def test_the_leader_agreement_pulls_the_copies_together_at_an_obstacle(tmp_path):
    # The demo's six robots past its obstacle, 20 % loss, 20 ms latency: near the obstacle each
    # robot's leader feedback (IV-B) uses its own view of the team, so the copies drift apart;
    # the agreement (leader_consensus = 0.1) is run against the same scenario without it (0).
    # Measured over seeds 1..20 (netsim, 0.7 s a run): the time-mean spread 4.0e-4 .. 9.7e-4
    # with the agreement, 6.5e-3 .. 1.2e-2 without, a factor 8.0 .. 25.7 (seed 2: 18.0); at
    # t_end (the obstacle behind) <= 5.1e-14 with it, 8.9e-3 .. 3.3e-2 without. The maximum is
    # not asserted: in 3 of the 20 seeds a transient peak was higher with the agreement.
    robots = "\n".join(f"[[robots]]\nposition = [{x}, {y}]"
                       for x, y in ((5, 5), (2, 4), (4, 4), (5, 1), (3, 7), (6, 3)))
    spread = {}
    for g in ("0.1", "0"):
        p = tmp_path / f"agree{g}.toml"
        p.write_text(AGREE.format(consensus=g) + robots + "\n")
        res = simulate(load_scenario(p))
        spread[g] = np.array([s for _t, s in res.network["leader_copy_spread"]])
        assert len(spread[g]) == 3001  # a sample every control period, t = 0 .. 60
    on, off = spread["0.1"], spread["0"]
    assert off[-1] > 5e-3  # without the agreement the copies stay apart: there is a disagreement
    assert on.mean() < off.mean() / 4  # the agreement cuts the mean spread by 4x at least ...
    assert on[-1] < 1e-6  # ... and once the obstacle is behind, the copies agree (to rounding)


def test_restart_in_the_network_mode_has_no_ghost(tmp_path):
    ev = '[[events]]\nt = 4.0\naction = "restart"\nrobot = 2'
    p = scenario(tmp_path, "restart", n=4, t_end=12.0, leader='force = ["4", "0"]', events=ev)
    res = simulate(load_scenario(p))
    samples = list(res.traj.samples())
    assert len(samples) == 601  # a sample every control period
    for t, ids, *_ in samples:
        assert sorted(ids[ids > 0].tolist()) == [1, 2, 3, 4]
    # the restart did happen: the old robot 2 stopped, the new one (incarnation 2) runs ...
    stats = res.network["robots"]
    assert sorted((s["id"], s["incarnation"]) for s in stats) == [
        (1, 1), (2, 1), (2, 2), (3, 1), (4, 1)]
    for s in (s for s in stats if s["id"] != 2):
        # ... each other robot forgot the old one when its token went (t = 4), refused the old
        # one's message in flight then ("dead": no ghost), and took the new one as a restart
        assert [(f["peer"], f["why"]) for f in s["forgotten"]] == [(2, "liveliness")]
        assert s["peers"]["rejected"].get("dead", 0) >= 1
        known = s["peers"]["peers"]["2"]
        assert known["incarnation"] == 2 and known["live"] and known["restarts"] == 1
    assert _final(res)["final_side_spread"] < 0.05


def test_an_impair_of_every_link_after_one_of_some_links_merges_over_both(tmp_path):
    # (this raised TypeError in NetworkModel.apply_impair, ending simulate and swarm)
    from ringleader.sim.runtime import NetworkModel

    ev = ('[[events]]\nt = 0.2\naction = "impair"\nfrom = [1]\nlatency = "20ms"\n'
          '[[events]]\nt = 0.4\naction = "impair"\nloss = 0.1')
    p = scenario(tmp_path, "impairs", n=3, t_end=1.0, events=ev)
    scn = load_scenario(p)
    m = NetworkModel.from_scenario(scn)
    for e in scn.events:
        m.apply_impair(e)
    one_two = m._spec(1, 2)
    assert one_two.latency == 0.02 and one_two.loss == 0.1  # both events on link 1 -> 2
    two_one = m._spec(2, 1)
    assert two_one.latency == 0.0 and two_one.loss == 0.1  # the second only
    res = simulate(scn)  # and the run goes through
    assert res.network["robots"]


def _safety_variant(tmp_path, name, *, network, knowledge="fresh", t_end=40.0, dt=0.01,
                    extra=""):
    """Scenario 3 with min_separation 0.5 (scenarios/robots/scenario3_safety.toml) at dt, the
    network mode's control period = dt without loss and without the leader agreement (what the
    stepper's held knowledge models: test_equivalence.py)."""
    import re
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "scenarios" / "robots" / "scenario3_safety.toml"
    text = re.sub(r"(?m)^t_end\s*=.*$", f"t_end = {t_end}", src.read_text())
    text = re.sub(r"(?m)^dt\s*=.*$", f"dt = {dt}", text)
    text = text.replace("[run]\n", f'[run]\nknowledge = "{knowledge}"\n') + extra
    if network:
        text += f"\n[network]\ncontrol_period = {dt}\nleader_consensus = 0.0\n"
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return load_scenario(p)


def test_the_safety_counts_of_an_ideal_network_equal_the_stepper_with_held_knowledge(tmp_path):
    # Over an ideal network (control period = dt) every node filters at each tick with its
    # peers' states of the previous tick, carried forward along their velocity: the stepper
    # with [run] knowledge = "held" runs that same law and filter on the same numbers, so it
    # finds the filter binding at the same robot-steps, robot by robot (docs/metrics.md).
    net = simulate(_safety_variant(tmp_path, "net", network=True))
    held = simulate(_safety_variant(tmp_path, "held", network=False, knowledge="held"))
    fresh = simulate(_safety_variant(tmp_path, "fresh", network=False))
    assert net.runtime == "network" and held.runtime == "central"
    steps = round(40.0 / 0.01)
    keys = ("safety_active_steps", "safety_infeasible_steps", "safety_by_robot")
    a, h, f = ({k: r.stats[k] for k in keys} for r in (net, held, fresh))
    assert a == h
    assert sorted(a["safety_by_robot"]) == [1, 2, 3, 4]
    assert 0 < a["safety_active_steps"] <= 4 * steps
    assert sum(c["active"] for c in a["safety_by_robot"].values()) == a["safety_active_steps"]
    assert sum(c["active"] > 0 for c in a["safety_by_robot"].values()) >= 2
    # the control: fresh knowledge is another law (the filter sees the others now), and its
    # counts differ, so the equality above is not one that any two runs would show
    assert f["safety_by_robot"] != a["safety_by_robot"]


def test_the_network_modes_safety_counts_keep_a_killed_robots_ticks(tmp_path):
    # A robot killed at t = 30 stops counting, but its counts stay in the run's (its runtime's
    # statistics at its death): those of the same run ended at t = 30 (the same ticks).
    kill = '\n[[events]]\nt = 30.0\naction = "kill"\nrobot = 4\n'
    upto = simulate(_safety_variant(tmp_path, "upto", network=True, t_end=30.0))
    res = simulate(_safety_variant(tmp_path, "kill", network=True, extra=kill))
    by = res.stats["safety_by_robot"]
    assert sorted(by) == [1, 2, 3, 4]
    assert by[4] == upto.stats["safety_by_robot"][4] and by[4]["active"] > 0
    assert by[1]["active"] > upto.stats["safety_by_robot"][1]["active"]  # the others went on
    assert res.stats["safety_active_steps"] == sum(c["active"] for c in by.values())
