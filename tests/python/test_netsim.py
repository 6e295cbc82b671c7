"""simulate's network mode (one process, deterministic): the same RobotRuntime per robot as the
swarm, ticking at the control period with sample-and-hold knowledge and seeded impairments."""

import subprocess
import sys

import numpy as np
import pytest

from ringleader.output import run_metrics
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
    for s in res.network["robots"]:
        if s["id"] != 5:
            assert s["receive_path"]["5->%d" % s["id"]]["dropped_loss"] > 250
            assert any(f["peer"] == 5 for f in s["forgotten"])


def test_a_partition_splits_and_the_heal_reunites(tmp_path):
    ev = ('[[events]]\nt = 3.0\naction = "partition"\ngroups = [[1, 2], [3, 4]]\n'
          '[[events]]\nt = 6.0\naction = "heal"')
    p = scenario(tmp_path, "part", n=4, t_end=12.0, events=ev)
    res = simulate(load_scenario(p))
    for s in res.network["robots"]:
        assert sum(1 for f in s["forgotten"] if f["why"] == "silent") == 2
    assert _final(res)["final_side_spread"] < 0.02


def test_stop_and_resume_a_hung_robot_is_forgotten_then_comes_back(tmp_path):
    ev = ('[[events]]\nt = 3.0\naction = "stop"\nrobot = 4\n'
          '[[events]]\nt = 6.0\naction = "resume"\nrobot = 4')
    p = scenario(tmp_path, "stop", n=4, t_end=14.0, events=ev)
    res = simulate(load_scenario(p))
    for s in res.network["robots"]:
        if s["id"] != 4:
            t = [f["t"] for f in s["forgotten"] if f["peer"] == 4]
            assert t and 3.9 < t[0] < 4.2  # silent for silent_timeout = 1 s
            assert s["peers"]["peers"]["4"]["live"]  # and known again after the resume
    assert _final(res)["final_side_spread"] < 0.02


def test_clock_skew_shifts_a_leader_copy_and_the_agreement_bounds_it(tmp_path):
    p = scenario(tmp_path, "skew", n=4, t_end=12.0, leader='force = ["8", "0"]',
                 network='[network.skew]\n"2" = 0.2')
    res = simulate(load_scenario(p))
    spread = max(s for _, s in res.network["leader_copy_spread"])
    # a 0.2 s skew at the leader's speed 0.8 would put the copy 0.16 off; the agreement pulls
    # it toward the others' copies, so the spread is smaller, yet not zero
    assert 0.0 < spread < 0.16
    assert _final(res)["final_side_spread"] < 0.10  # still a (moving, sheared) square


def test_restart_in_the_network_mode_has_no_ghost(tmp_path):
    ev = '[[events]]\nt = 4.0\naction = "restart"\nrobot = 2'
    p = scenario(tmp_path, "restart", n=4, t_end=12.0, leader='force = ["4", "0"]', events=ev)
    res = simulate(load_scenario(p))
    for t, ids, *_ in res.traj.samples():
        assert np.sum(ids > 0) <= 4
    assert _final(res)["final_side_spread"] < 0.05
