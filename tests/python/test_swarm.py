"""The decentralized runtime with real processes: one `ringleader agent` per robot over Zenoh on
127.0.0.1, started and faulted by `ringleader swarm`. Each test runs a short mission at --speed 4
(mission time 4x wall time) and checks what a user relies on."""

import math
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from swarm_util import (agent_pids, agent_stats, kill_swarm, results, run_swarm, running_swarm,
                        scenario, wait_for)


def _ok(r):
    assert r.returncode == 0, f"exit {r.returncode}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"


def _csv(out):
    a = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    return a


def test_a_standby_interpreter_leaves_on_end_of_file_and_refuses_a_bad_command_line():
    cmd = [sys.executable, "-m", "ringleader.agent", "--standby"]
    r = subprocess.run(cmd, input="", capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stderr == ""
    r = subprocess.run(cmd, input="not json\n", capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--standby" in r.stderr and "Traceback" not in r.stderr


def test_kill_one_of_five_a_square_forms_and_the_dead_robot_is_forgotten(tmp_path):
    p = scenario(tmp_path, "kill", events='[[events]]\nt = 6.0\naction = "kill"\nrobot = 5')
    out = tmp_path / "o"
    r = run_swarm(p, out)
    _ok(r)
    m, n = results(out)
    assert m["final_robot_ids"] == [1, 2, 3, 4]
    assert m["final_side_spread"] < 0.02  # a square
    f = n["faults"][0]
    assert f["action"] == "kill" and f["noticed_after_s"]["robots"] == 4
    assert f["noticed_after_s"]["max"] < 1.0  # forgotten within a second of mission time
    # network.json says when the square was reached (and held to the end, t = 14)
    assert f["reformed_after_s"] is not None and 0.0 < f["reformed_after_s"] < 8.0
    a = _csv(out)
    assert not np.any((a["id"] == 5) & (a["t"] > 7.0))  # no ghost row
    assert n["unexpected_deaths"] == []


def test_freeze_over_the_network_the_frozen_robot_stays_and_the_rest_form_a_triangle(tmp_path):
    # Scenario 2 over the network: a moving leader, robot 4 freezes and is left behind.
    p = scenario(tmp_path, "freeze", n=4, start=[(5, 5), (2, 4), (4, 4), (5, 1)], lpos=(4, 5),
                 leader='force = ["8", "8*sin(x/4)"]', t_end=30.0,
                 events='[[events]]\nt = 8.0\naction = "freeze"\nrobot = 4')
    out = tmp_path / "o"
    r = run_swarm(p, out, speed=5.0)
    _ok(r)
    m, n = results(out)
    assert m["final_robot_ids"] == [1, 2, 3, 4]  # still in the world (it publishes) ...
    assert m["final_frozen_ids"] == [4]
    assert sorted(m["final_active_ids"]) == [1, 2, 3]  # ... and the others form a triangle
    assert m["final_side_spread"] < 0.15
    a = _csv(out)
    last = a[a["t"] == a["t"].max()]
    frozen = last[last["id"] == 4][0]
    lead = last[last["id"] == 0][0]
    assert frozen["vx"] == 0.0 and frozen["vy"] == 0.0
    assert math.hypot(frozen["x"] - lead["x"], frozen["y"] - lead["y"]) > 10.0


def test_add_a_robot_makes_an_n_plus_1_gon(tmp_path):
    p = scenario(tmp_path, "add", n=4, t_end=16.0,
                 events='[[events]]\nt = 5.0\naction = "add"\nrobot = 5\nposition = [0.5, 0.5]')
    out = tmp_path / "o"
    r = run_swarm(p, out)
    _ok(r)
    m, n = results(out)
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5]
    assert m["final_side_spread"] < 0.02  # a pentagon


def test_restart_with_the_same_id_leaves_no_ghost_and_no_stale_state(tmp_path):
    p = scenario(tmp_path, "restart", n=4, t_end=18.0,
                 events='[[events]]\nt = 5.0\naction = "restart"\nrobot = 2')
    out = tmp_path / "o"
    r = run_swarm(p, out)
    _ok(r)
    m, n = results(out)
    stats = agent_stats(out)
    # when the new incarnation's first tick came (it ticks to t_end), for the failure message
    back = {s["id"]: 18.0 - 0.02 * s["ticks"] for s in stats}
    assert m["final_robot_ids"] == [1, 2, 3, 4]
    assert m["final_side_spread"] < 0.02, f"spread {m['final_side_spread']}; first ticks {back}"
    a = _csv(out)
    for t in np.unique(a["t"]):
        assert np.sum((a["t"] == t) & (a["id"] > 0)) <= 4  # never a ghost fifth robot
    incs = sorted(s["incarnation"] for s in stats if s["id"] == 2)
    assert incs == [2]  # the SIGKILLed first incarnation wrote nothing; the second ran to the end
    for s in stats:
        if s["id"] != 2:
            peer = s["peers"]["peers"]["2"]
            assert peer["incarnation"] == 2  # they follow the new process, not the old state


def test_30_percent_loss_and_50ms_latency_the_polygon_still_forms(tmp_path):
    p = scenario(tmp_path, "lossy", t_end=16.0)
    out = tmp_path / "o"
    r = run_swarm(p, out, "--loss", "0.3", "--latency", "50ms", "--seed", "3")
    _ok(r)
    m, n = results(out)
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5]
    assert m["final_side_spread"] < 0.05
    assert 0.6 < n["delivery_ratio"] < 0.8


def test_bursty_loss_the_polygon_still_forms(tmp_path):
    p = scenario(tmp_path, "bursty", t_end=16.0)
    out = tmp_path / "o"
    r = run_swarm(p, out, "--burst", "0.05,0.2", "--seed", "5")
    _ok(r)
    m, n = results(out)
    assert m["final_side_spread"] < 0.05
    dropped = sum(v.get("dropped_burst", 0) for v in n["links"].values())
    assert dropped > 100


def test_a_partition_is_noticed_and_its_heal_reunites_the_formation(tmp_path):
    # Each side of the partition settles as a pair on a diameter. Partitioned early, from these
    # starts, the two diameters are about 110 degrees apart at the heal: the four must then turn
    # to a square, which they can only do if they know each other again. (With the default ring
    # partitioned later, the diameters ended 1-2 degrees apart: the heal then started next to the
    # symmetric saddle where two robots nearly coincide, and how long it took to leave it
    # depended on rounding, not on the network: CI once found it unfinished at t_end.)
    ev = ('[[events]]\nt = 0.5\naction = "partition"\ngroups = [[1, 2], [3, 4]]\n'
          '[[events]]\nt = 9.0\naction = "heal"')
    p = scenario(tmp_path, "part", n=4, t_end=16.0, events=ev,
                 start=[(2.0, 0.0), (-2.0, 0.3), (1.8, 1.0), (-1.8, -0.7)])
    out = tmp_path / "o"
    r = run_swarm(p, out)
    _ok(r)
    m, n = results(out)
    stats = agent_stats(out)
    sent = {s["id"]: s["sent"] for s in stats}
    for s in stats:  # each side forgot the other side (silent: messages stopped)
        assert s["peers"]["forgotten"].get("expired", 0) >= 2, s["peers"]
        assert s["receive_path"]  # and the drops were counted on the path
        # ... and hears every other robot again after the heal, to the end of the mission (the
        # last message taken in from each is among its last 100 of 800: the heal is at 450;
        # not the table's size at exit, which robots leaving a tick earlier make racy)
        for j in sent:
            if j != s["id"]:
                assert s["peers"]["peers"][str(j)]["seq"] >= sent[j] - 100, (s["id"], j)
    dropped = sum(v.get("dropped_partition", 0) for v in n["links"].values())
    assert dropped > 100
    a = _csv(out)
    at = {int(r["id"]): r for r in a[np.abs(a["t"] - 9.0) < 1e-6]}
    diff = math.degrees(math.atan2(at[1]["y"], at[1]["x"]) - math.atan2(at[3]["y"], at[3]["x"]))
    assert abs(diff % 180.0 - 90.0) > 10.0  # at the heal: two diameters, not yet a square
    assert m["final_robot_ids"] == [1, 2, 3, 4] and m["final_side_spread"] < 0.02


def test_duplicated_and_reordered_messages_are_never_used_twice_or_backwards(tmp_path):
    p = scenario(tmp_path, "dup", n=4, t_end=12.0)
    out = tmp_path / "o"
    r = run_swarm(p, out, "--duplicate", "0.3", "--reorder", "0.3", "--jitter", "30ms",
                  "--seed", "11")
    _ok(r)
    m, n = results(out)
    assert n["rejected"].get("replayed", 0) > 100  # duplicates and late ones were refused
    assert m["final_side_spread"] < 0.02


ROGUE = r"""
import json, math, random, struct, sys, time, zenoh
from ringleader.transport import codec
swarm, port, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
c = zenoh.Config()
c.insert_json5("mode", '"peer"')
c.insert_json5("scouting/multicast/enabled", "false")
c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
rng = random.Random(7)
with zenoh.open(c) as s:
    pre = f"ringleader/{swarm}"
    good = lambda i, seq, x: codec.encode(i, 999, seq, 0.0, x, 0.0, 0.0, 0.0, 10.0, math.inf,
                                          0.0, 0.0, 0.0, 0.0)
    end = time.time() + seconds
    seq = 0
    while time.time() < end:
        seq += 1
        s.put(f"{pre}/state/3", bytes(rng.getrandbits(8) for _ in range(rng.randrange(200))))
        s.put(f"{pre}/state/3", good(3, seq, 1.0)[:50])                       # truncated
        s.put(f"{pre}/state/3", good(3, seq, 1.0) + b"xx")                   # oversized
        s.put(f"{pre}/state/3", good(3, seq, float("nan")))                   # NaN
        s.put(f"{pre}/state/2", good(3, seq, 0.0))                            # spoofed id
        s.put(f"{pre}/state/junk", good(4, seq, 0.0))                         # no robot in key
        s.put(f"{pre}/ctl/all", b"\xff garbage")                              # bad control
        time.sleep(0.01)
"""


def test_a_peer_sending_garbage_nan_and_spoofed_ids_does_not_stop_the_formation(tmp_path):
    from ringleader.transport.zenoh_link import free_port

    p = scenario(tmp_path, "rogue", n=4, t_end=14.0)
    out = tmp_path / "o"
    port = free_port()
    swarm = f"t{os.getpid()}-rogue"
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(p), "--out", str(out), "--speed",
           "4", "--quiet", "--no-gif", "--swarm-name", swarm, "--port", str(port)]
    orc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rogue = None
    try:
        wait_for(lambda: len(agent_pids(swarm)) == 4, 60, "four agents")
        with open(tmp_path / "rogue.log", "wb") as log:
            rogue = subprocess.Popen([sys.executable, "-c", ROGUE, swarm, str(port), "6"],
                                     stdout=log, stderr=subprocess.STDOUT)
        so, se = orc.communicate(timeout=240)
    finally:
        if rogue is not None:
            rogue.kill()
            rogue.wait()
        if orc.poll() is None:
            orc.kill()
            orc.communicate()
        kill_swarm(swarm)
    assert orc.returncode == 0, se
    assert rogue.returncode in (0, -9), (tmp_path / "rogue.log").read_text()
    m, n = results(out)
    assert n["unexpected_deaths"] == []
    rej = n["rejected"]
    for why in ("truncated", "oversized", "nonfinite", "spoofed", "malformed"):
        assert rej.get(why, 0) > 0, (why, rej)
    assert m["final_robot_ids"] == [1, 2, 3, 4] and m["final_side_spread"] < 0.02


def test_a_sigkilled_orchestrator_leaves_nothing_running_after_the_mission(tmp_path):
    # The add event to come keeps a warm standby interpreter around: it must go too.
    p = scenario(tmp_path, "orphans", n=3, t_end=10.0,
                 events='[[events]]\nt = 9.0\naction = "add"\nrobot = 4\nposition = [1, 1]')
    swarm = f"t{os.getpid()}-orphans"
    with running_swarm(p, tmp_path / "o", swarm) as orc:
        assert len(agent_pids(swarm, b"--standby")) == 1
        orc.send_signal(signal.SIGKILL)
        orc.wait()
        # the standby reads end of file and leaves at once ...
        wait_for(lambda: not agent_pids(swarm, b"--standby"), 10, "the standby to leave")
        assert len(agent_pids(swarm)) == 3  # ... the robots go on without the orchestrator ...
        wait_for(lambda: not agent_pids(swarm), 30, "the agents to exit by themselves")


def test_swarm_and_simulate_at_the_same_period_end_in_the_same_formation(tmp_path):
    from ringleader.output import run_metrics
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate

    p = scenario(tmp_path, "same", n=5, t_end=12.0)
    out = tmp_path / "o"
    r = run_swarm(p, out)
    _ok(r)
    ms, _ = results(out)
    mi = run_metrics(simulate(load_scenario(p)))
    a, b = np.array(ms["final_sides"]), np.array(mi["final_sides"])
    assert a.shape == b.shape
    np.testing.assert_allclose(np.sort(a), np.sort(b), rtol=0.02)
    assert ms["final_radius_mean"] == pytest.approx(mi["final_radius_mean"], rel=0.02)
    # and the trajectories end close: at rest the two runs sit on the same polygon (docs/swarm.md
    # gives the transient, where tick timing on a busy machine moves the swarm by a few ticks)
    tr = _csv(out)
    sim = simulate(load_scenario(p)).traj
    worst = 0.0
    for t in (4.0, 8.0):
        ids, pos, *_ = sim.at(t)
        for i, q in zip(ids, pos):
            row = tr[(np.abs(tr["t"] - t) < 1e-6) & (tr["id"] == i)]
            if i > 0 and len(row):
                worst = max(worst, math.hypot(row["x"][0] - q[0], row["y"][0] - q[1]))
    assert worst < 0.2


def test_a_hung_robot_is_forgotten_after_the_timeout_and_rejoins_on_resume(tmp_path):
    ev = ('[[events]]\nt = 4.0\naction = "stop"\nrobot = 4\n'
          '[[events]]\nt = 8.0\naction = "resume"\nrobot = 4')
    p = scenario(tmp_path, "hang", n=4, t_end=16.0, events=ev)
    out = tmp_path / "o"
    r = run_swarm(p, out)
    _ok(r)
    m, n = results(out)
    f = next(x for x in n["faults"] if x["action"] == "stop")
    # noticed by the silent timeout (1 s of mission time) or the Zenoh lease, not at once
    assert 0.5 < f["noticed_after_s"]["min"] <= f["noticed_after_s"]["max"] < 4.0
    assert m["final_robot_ids"] == [1, 2, 3, 4] and m["final_side_spread"] < 0.02
    s4 = next(s for s in agent_stats(out) if s["id"] == 4)
    assert s4["hangs"] >= 1  # it knew it had been hung and did not replay the missed ticks


def _share_older_than_two_periods(stats) -> float:
    hist: dict = {}
    for s in stats:
        for k, v in s["age_periods"].items():
            hist[int(k)] = hist.get(int(k), 0) + v
    return sum(v for k, v in hist.items() if k > 2) / sum(hist.values())


def test_after_a_stall_of_the_whole_machine_robots_catch_up_in_step(tmp_path):
    # The machine stops: every robot SIGSTOPped at once for 0.16 s of mission time (8 ticks,
    # 80 ms of wall time at --speed 2), six times. Catching up (--catch-up in-step, the default), a robot waits for the peers
    # that are catching up too, so the states it uses stay within two control periods. The
    # same stalls with --catch-up free (missed ticks replayed back to back on what each robot
    # holds) are the control: there a robot runs ahead on its peers' states from before.
    ev = "".join(f'[[events]]\nt = {t + d:.2f}\naction = "{a}"\nrobot = {r}\n'
                 for t in (2.0, 3.2, 4.4, 5.6, 6.8, 8.0) for a, d in (("stop", 0.0),
                                                                      ("resume", 0.16))
                 for r in range(1, 6))
    p = scenario(tmp_path, "stall", n=5, t_end=10.0, events=ev)
    share = {}
    for policy in ("in-step", "free"):
        out = tmp_path / policy
        _ok(run_swarm(p, out, "--catch-up", policy, speed=2.0))
        m, _n = results(out)
        assert m["final_robot_ids"] == [1, 2, 3, 4, 5] and m["final_side_spread"] < 0.02
        stats = agent_stats(out)
        assert all(s["hangs"] == 0 for s in stats)  # stalls caught up, not taken for hangs
        share[policy] = _share_older_than_two_periods(stats)
        waits = sum(s["in_step_waits"] for s in stats)
        assert (waits > 0) == (policy == "in-step"), (policy, waits)
    assert share["in-step"] < 0.01, share
    assert share["free"] > 0.03, share


def test_killing_any_robot_leaves_the_others_following_their_leader(tmp_path):
    # Robot 1 (the first one started, the one the others first connected through) is killed
    # while the leader moves: the others keep following their own copies of it.
    p = scenario(tmp_path, "follow", n=5, t_end=16.0, leader='force = ["8", "0"]',
                 events='[[events]]\nt = 5.0\naction = "kill"\nrobot = 1')
    out = tmp_path / "o"
    r = run_swarm(p, out)
    _ok(r)
    m, n = results(out)
    t = m["final_time"]
    expect = 0.8 * (t - (1 - math.exp(-10 * t)) / 10)  # eq. (10) with f = 8, B + kd = 10
    assert m["leader_final_position"][0] == pytest.approx(expect, abs=0.05)
    assert m["final_robot_ids"] == [2, 3, 4, 5]
    assert max(m["final_radii"]) < 3.3  # still around the (moving) leader
    # No obstacle: every copy is the same computation. At the end (constant velocity) they agree
    # exactly; earlier, comparing messages of neighbouring ticks while the leader accelerates
    # shows a little (the spread is measured from the latest message of each robot).
    assert n["leader_copy_spread"]["final"] < 1e-6
    assert n["leader_copy_spread"]["max"] < 0.02


def test_sigterm_stops_and_reaps_every_robot_process(tmp_path):
    p = scenario(tmp_path, "term", n=3, t_end=60.0)
    swarm = f"t{os.getpid()}-term"
    with running_swarm(p, tmp_path / "o", swarm, speed=1.0) as orc:
        orc.send_signal(signal.SIGTERM)
        _so, se = orc.communicate(timeout=30)
        assert orc.returncode == 130 and "stopped" in se
        assert agent_pids(swarm) == []  # nothing left, at once (no wait for the mission's end)


def test_a_robot_that_dies_untold_makes_the_swarm_exit_non_zero(tmp_path):
    p = scenario(tmp_path, "untold", n=3, t_end=12.0)
    swarm = f"t{os.getpid()}-untold"
    with running_swarm(p, tmp_path / "o", swarm, speed=2.0) as orc:
        os.kill(agent_pids(swarm)[0], signal.SIGKILL)  # not an event of the scenario
        _so, se = orc.communicate(timeout=60)
        assert orc.returncode == 1 and "without being told" in se
        assert agent_pids(swarm) == []


def test_a_router_that_is_also_the_relay_carries_the_polygon(tmp_path):
    # `ringleader router --relay 1`: the router batches the robots' states itself (no relay
    # process); the robots, its clients, take one batch per tick from it and never fall back.
    from ringleader.transport.zenoh_link import free_port

    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    router = subprocess.Popen([sys.executable, "-m", "ringleader.cli", "router", "--listen", ep,
                               "--relay", "1"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True)
    try:
        assert "relay 1" in router.stdout.readline()
        p = scenario(tmp_path, "rrelay", n=5, t_end=12.0)
        out = tmp_path / "o"
        r = run_swarm(p, out, "--router", ep, "--agent-mode", "client", "--relays", "1",
                      "--router-relay")
        _ok(r)
    finally:
        router.terminate()
        rest, _ = router.communicate(timeout=30)
    assert router.returncode == 0
    m, _n = results(out)
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5] and m["final_side_spread"] < 0.02
    stats = agent_stats(out)
    for s in stats:
        assert s["batches"] > 100 and s["direct_ticks"] == 0
        assert s["peers"]["accepted"] > 4 * 200
    assert agent_pids(f"t{os.getpid()}-rrelay", b"ringleader.relay") == []  # no relay process
    assert "relay 1 forwarded" in rest and "dropped 0" in rest


def test_router_relay_flags_are_checked(tmp_path):
    p = scenario(tmp_path, "rrflags", n=3)
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "swarm", str(p), "--relays", "1",
                        "--router-relay"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--router-relay: needs --router" in r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "router", "--relay", "0"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--relay: must be 1..65535" in r.stderr
    r = subprocess.run([sys.executable, "-m", "ringleader.cli", "relay", "--swarm", "x", "--id",
                        "1", "--flush", "soon"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--flush" in r.stderr and "Traceback" not in r.stderr


def test_relayed_robots_form_the_polygon_and_survive_losing_a_relay(tmp_path):
    # Robots take each other's states from two relays' batches (far fewer messages than the
    # mesh); one relay is killed mid-run: the other carries on, nothing is lost.
    p = scenario(tmp_path, "relays", n=5, t_end=14.0)
    swarm = f"t{os.getpid()}-relays"
    out = tmp_path / "o"
    with running_swarm(p, out, swarm, "--relays", "2") as orc:
        relay = agent_pids(swarm, b"ringleader.relay")
        assert len(relay) == 2
        os.kill(relay[0], signal.SIGKILL)
        _so, se = orc.communicate(timeout=120)
        assert orc.returncode == 0, se
    m, n = results(out)
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5] and m["final_side_spread"] < 0.02
    for s in agent_stats(out):
        assert s["batches"] > 100 and s["direct_ticks"] == 0  # the survivor was enough
        assert s["peers"]["accepted"] > 4 * 200
