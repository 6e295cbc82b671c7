"""The decentralized runtime with real processes: one `ringleader agent` per robot over Zenoh on
127.0.0.1, started and faulted by `ringleader swarm`. Each test runs a short mission at --speed 4
(mission time 4x wall time) and checks what a user relies on."""

import json
import math
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from swarm_util import (agent_pid, agent_pids, agent_stats, kill_swarm, process_state, results,
                        run_swarm, running_swarm, scenario, wait_for)


def _ok(r):
    assert r.returncode == 0, f"exit {r.returncode}\nstdout:\n{r.stdout}\nstderr:\n{r.stderr}"


def _csv(out):
    a = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    return a


def test_a_standby_interpreter_leaves_on_end_of_file_and_refuses_a_bad_command_line():
    cmd = [sys.executable, "-m", "ringleader.swarm.agent", "--standby"]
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
    # The last sample is the mission's end, with every robot that finished: the goodbyes they
    # said after their last tick come after it (docs/protocol.md "The goodbye").
    assert m["final_time"] == 16.0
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


ABSURD = r"""
import json, math, sys, time, zenoh
from ringleader.transport import codec
swarm, port, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
c = zenoh.Config()
c.insert_json5("mode", '"peer"')
c.insert_json5("scouting/multicast/enabled", "false")
c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
with zenoh.open(c) as s:
    pre = f"ringleader/{swarm}/state"
    st = lambda i, inc, seq, t, x, lx: codec.encode(i, inc, seq, t, x, 0.0, 0.0, 0.0, 10.0,
                                                    math.inf, lx, lx, 0.0, 0.0)
    end = time.time() + seconds
    seq = 0
    while time.time() < end:
        seq += 1
        s.put(f"{pre}/9", st(9, 1, seq, 0.02 * seq, 0.0, 1e300))          # an id never launched
        s.put(f"{pre}/2", st(2, 1, 10 ** 6 + seq, 1.0, 1e6, 0.0))         # a million units away
        s.put(f"{pre}/3", st(3, 0xFFFFFFFF, seq, 1.0, 0.5, 0.0))          # a forged restart
        time.sleep(0.01)
"""


def test_absurd_and_forged_states_never_reach_what_the_orchestrator_writes(tmp_path):
    # Issue 9: a peer whose leader copy was 1e300 made the orchestrator die writing network.json
    # (inf is not JSON). Robots' own survival is the robot node's business (asserted by its own
    # tests); here: whatever the robots do, the orchestrator writes strict JSON and a record
    # holding only the robots it launched, within the scenario's bounds.
    from ringleader.transport.zenoh_link import free_port

    p = scenario(tmp_path, "absurd", n=3, t_end=12.0)
    out = tmp_path / "o"
    port = free_port()
    swarm = f"t{os.getpid()}-absurd"
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(p), "--out", str(out), "--speed",
           "4", "--quiet", "--no-gif", "--swarm-name", swarm, "--port", str(port)]
    orc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rogue = None
    try:
        wait_for(lambda: len(agent_pids(swarm)) == 3, 60, "three agents")
        rogue = subprocess.Popen([sys.executable, "-c", ABSURD, swarm, str(port), "4"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _so, se = orc.communicate(timeout=240)
    finally:
        if rogue is not None:
            rogue.kill()
            rogue.wait()
        if orc.poll() is None:
            orc.kill()
            orc.communicate()
        kill_swarm(swarm)
    assert orc.returncode in (0, 1) and "Traceback" not in se, se
    n = _strict_json(out / "network.json")
    _strict_json(out / "metrics.json")
    rej = n["observer_rejected"]
    for why in ("unknown_robot", "implausible", "unknown_incarnation"):
        assert rej.get(why, 0) > 50, (why, rej)
    assert sorted(n["messages_observed"]) == ["1", "2", "3"]
    a = _csv(out)
    assert set(np.unique(a["id"]).astype(int)) <= {0, 1, 2, 3}
    assert np.all(np.abs(a["x"]) < 100.0) and np.all(np.abs(a["y"]) < 100.0)


def test_a_sigkilled_orchestrator_takes_every_process_it_started_with_it(tmp_path):
    # Issue 9: a robot stopped by a `stop` event stayed stopped for ever when the orchestrator
    # was SIGKILLed, and the running ones went on to t_end. Now the kernel kills every process
    # the orchestrator started when it dies (PR_SET_PDEATHSIG): robots, the stopped one, the
    # warm standby (for the add event to come) and the relay.
    ev = ('[[events]]\nt = 1.0\naction = "stop"\nrobot = 2\n'
          '[[events]]\nt = 50.0\naction = "add"\nrobot = 4\nposition = [1, 1]')
    p = scenario(tmp_path, "orphans", n=3, t_end=60.0, events=ev)
    swarm = f"t{os.getpid()}-orphans"
    with running_swarm(p, tmp_path / "o", swarm, "--relays", "1", speed=2.0) as orc:
        stopped = wait_for(lambda: agent_pid(swarm, 2) if process_state(agent_pid(swarm, 2)) == "T"
                           else None, 30, "robot 2 to be stopped")
        procs = agent_pids(swarm) + agent_pids(swarm, b"ringleader.swarm.relay")
        assert len(agent_pids(swarm, b"--standby")) == 1 and len(procs) == 5, procs
        orc.send_signal(signal.SIGKILL)
        orc.wait()
        wait_for(lambda: not [q for q in procs if process_state(q) not in (None, "Z")], 5,
                 f"every process of the swarm to go (robot 2, stopped, was pid {stopped})")


def test_a_child_told_to_die_with_its_parent_does_even_if_the_parent_went_first(tmp_path):
    # lifeline.py: the child asks for PR_SET_PDEATHSIG itself (no preexec_fn in a process with
    # threads). A parent SIGKILLed after the child asked takes it along; a child whose parent
    # is gone before it asks (here: the pid it was told is not its parent's) ends at once.
    import time

    child = ("import time\nfrom ringleader.swarm.lifeline import hold_on\nhold_on()\n"
             "print('holding', flush=True)\ntime.sleep(120)\n")
    parent = ("import subprocess, sys, os, time\n"
              "from ringleader.swarm.lifeline import child_env\n"
              f"p = subprocess.Popen([sys.executable, '-c', {child!r}], "
              "env=child_env(dict(os.environ)), stdout=subprocess.PIPE)\n"
              "assert p.stdout.readline() == b'holding\\n'\n"
              "print(p.pid, flush=True)\ntime.sleep(120)\n")
    mid = subprocess.Popen([sys.executable, "-c", parent], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(mid.stdout.readline())
        assert process_state(pid) not in (None, "Z")
        mid.send_signal(signal.SIGKILL)
        mid.wait()
        wait_for(lambda: process_state(pid) in (None, "Z"), 10, "the child to die with its parent")
    finally:
        mid.kill()
        mid.wait()
        mid.stdout.close()
    env = dict(os.environ, RINGLEADER_DIE_WITH="1")  # (pid 1 is not this test's)
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-c", child], env=env, capture_output=True, timeout=60)
    assert r.returncode == -signal.SIGKILL and b"holding" not in r.stdout
    assert time.monotonic() - t0 < 30
    # started by hand (no variable): nothing happens
    r = subprocess.run([sys.executable, "-c", child.replace("time.sleep(120)", "pass")],
                       capture_output=True, timeout=60)
    assert r.returncode == 0 and r.stdout == b"holding\n"


def test_a_robot_started_by_hand_keeps_going_when_whoever_started_it_is_gone(tmp_path):
    # No orchestrator: `ringleader agent --t0` started by a shell that exits at once runs its
    # mission to the end (it is not tied to its parent's life), and says so in its statistics.
    import time

    from ringleader.transport.zenoh_link import free_port

    p = scenario(tmp_path, "byhand", n=1, t_end=3.0)
    stats = tmp_path / "robot1.json"
    agent = [sys.executable, "-m", "ringleader.swarm.agent", "--scenario", str(p), "--id", "1",
             "--swarm", f"t{os.getpid()}-byhand", "--listen", f"tcp/127.0.0.1:{free_port()}",
             "--t0", repr(time.time() + 1.0), "--stats-out", str(stats)]
    sh = subprocess.run(["sh", "-c", " ".join(f"'{a}'" for a in agent) + " >/dev/null 2>&1 &"],
                        timeout=30)
    assert sh.returncode == 0  # the parent is gone ...
    wait_for(stats.exists, 60, "the robot's statistics at the end of its mission")
    st = json.loads(stats.read_text())
    assert st["ticks"] > 50  # ... and the robot ran its mission (it may have started late) ...
    assert max(int(k) for k in st["worst_lateness_by_second"]) == 3  # ... to its end, t = 3


def test_swarm_and_simulate_at_the_same_period_end_in_the_same_formation(tmp_path):
    from ringleader.report.output import run_metrics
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
        assert orc.returncode == 143 and "stopped" in se  # 128 + SIGTERM, as a shell says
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
    assert agent_pids(f"t{os.getpid()}-rrelay", b"ringleader.swarm.relay") == []  # no relay process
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
        relay = agent_pids(swarm, b"ringleader.swarm.relay")
        assert len(relay) == 2
        os.kill(relay[0], signal.SIGKILL)
        _so, se = orc.communicate(timeout=120)
        assert orc.returncode == 0, se
    m, n = results(out)
    assert m["final_robot_ids"] == [1, 2, 3, 4, 5] and m["final_side_spread"] < 0.02
    for s in agent_stats(out):
        assert s["batches"] > 100 and s["direct_ticks"] == 0  # the survivor was enough
        assert s["peers"]["accepted"] > 4 * 200


# -- the observer: untrusted input, bounded memory (no processes) -----------------------------

def _strict_json(path):
    import json

    def no(c):
        raise AssertionError(f"{path.name}: JSON constant {c}")

    return json.loads(path.read_text(), parse_constant=no)


class _FakeLink:
    """What the orchestrator's observer drains, given (key, payload) and presence changes."""

    def __init__(self):
        self.states, self.presence = [], []

    def drain_states_raw(self):
        out, self.states = self.states, []
        return out

    def drain_presence(self):
        out, self.presence = self.presence, []
        return out


def _orchestrator(tmp_path, n=3, t_end=14.0, speed=1.0):
    import time

    from ringleader.scenario import load_scenario
    from ringleader.swarm.orchestrator import Orchestrator

    scn = load_scenario(scenario(tmp_path, "obs", n=n, t_end=t_end))
    orc = Orchestrator(scn, out=tmp_path / "o", speed=speed, cli_spec={}, seed=None, flags=[],
                       swarm_name="obs")
    orc.link = _FakeLink()
    for rid in range(1, n + 1):
        orc.launched[rid] = {1}
    orc.t0 = time.time() - 5.0 / speed  # mission time 5
    return orc


def _state(rid, seq, t, x=1.0, y=0.0, *, inc=1, lx=0.0, ly=0.0, vx=0.0, lvx=0.0, status=0):
    import time

    from ringleader.transport import codec

    return codec.encode(rid, inc, seq, t, x, y, vx, 0.0, 10.0, math.inf, lx, ly, lvx, 0.0,
                        status=status, wall=time.time())


def test_the_observer_keeps_only_plausible_states_of_the_robots_it_launched(tmp_path):
    # Issue 9: a peer with an unused id and a leader copy of 1e300 made the orchestrator die
    # writing network.json (inf). Now every such message is refused and counted, and what the
    # orchestrator writes is strict JSON.
    from ringleader.report.output import finite_json, write_json
    from ringleader.swarm.orchestrator import build_trajectory, network_report

    orc = _orchestrator(tmp_path)
    k = lambda i: f"ringleader/obs/state/{i}"  # noqa: E731
    good = [(k(i), _state(i, s, 0.02 * s, x=float(i))) for s in range(1, 200) for i in (1, 2, 3)]
    bad = [
        (k(9), _state(9, 1, 1.0, lx=1e300)),                  # a robot we never launched
        (k(2), _state(2, 500, 3.0, lx=1e300, ly=-1e300)),     # ours, only its leader copy absurd
        (k(2), _state(2, 501, 3.0, x=1e6)),                   # ours, a million units away
        (k(2), _state(2, 502, 3.0, vx=1e8)),                  # ours, too fast
        (k(3), _state(3, 7, 3.0, inc=0xFFFFFFFF)),            # an incarnation never launched
        (k(1), _state(1, 900, 1e6)),                          # stamped far ahead of the clock
        (k(1), _state(1, 901, float("nan"))),                 # NaN
        (k(1), b"\x00" * 40),                                 # garbage
    ]
    bad += [(k(1000 + j), _state(1000 + j, 1, 1.0)) for j in range(5000)]  # a flood of ids
    orc.link.states = good + bad
    orc.link.presence = [(9, True), (2000, True), (1, True)]
    orc._observe()
    rej = orc.observer_rejects
    assert rej["unknown_robot"] == 5001
    assert rej["implausible"] == 2
    assert rej["implausible_leader"] == 1  # kept where it is, its copy of the leader left out
    assert rej["unknown_incarnation"] == 1
    assert rej["stamp"] == 1
    assert rej["nonfinite"] == 1 and rej["truncated"] == 1
    assert sorted(orc.log.count) == [1, 2, 3]  # nothing kept of any other id
    assert [p[1] for p in orc.presence_log] == [1]
    traj, spread = build_trajectory(orc)
    assert set(np.unique(traj.ids)) == {0, 1, 2, 3}
    assert np.all(np.abs(traj.pos) < 10.0) and spread  # the leader (id 0) included
    net, nulled = finite_json(network_report(orc, traj, spread))
    assert nulled == 0 and net["messages_observed"] == {"1": 199, "2": 200, "3": 199}
    write_json(tmp_path / "network.json", net)
    assert _strict_json(tmp_path / "network.json")["observer_rejected"]["unknown_robot"] == 5001
    orc.log.close()


def test_the_observer_log_gives_the_trajectory_that_every_message_gives(tmp_path):
    # The observer keeps one message per robot and sample interval instead of all of them; the
    # oracle is report.trajectory.build_trajectory fed every message, in arrival order (out-of-order
    # arrivals, equal stamps and a gap included).
    from ringleader.report.trajectory import build_trajectory as build
    from ringleader.swarm.orchestrator import ObserverLog

    orc = _orchestrator(tmp_path, t_end=6.0)
    net, scn = orc.net, orc.scn
    ts = max(scn.run.sample, net.control_period)
    rng = np.random.default_rng(3)
    every: dict = {}
    log = ObserverLog(ts, scn.run.t_end, tmp_path, window=1.0, flush_rows=7)
    for rid in (1, 2, 3):
        t = np.sort(rng.uniform(-0.01, 6.2, 2000))  # several per sample interval
        t = t[(t < 2.0) | (t > 2.7)]  # a robot silent for a while
        t = np.sort(np.r_[t, t[::37]], kind="stable")  # equal stamps, one after the other
        order = np.arange(t.size)
        for j in range(0, t.size - 3, 11):  # some arrive a little out of order
            order[j], order[j + 3] = order[j + 3], order[j]
        for j in order:
            row = (float(t[j]), float(rid), float(j), 0.0, 0.0, 0.0, float(j), 0.0, 0.0, 0.0,
                   1.0, float(j), 0.0)
            every.setdefault(rid, []).append(row)
            assert log.add(rid, row)
    presence = [(1.0, 2, False), (1.5, 2, True)]
    want_traj, want_spread = build(scn, net, every, presence)
    got_traj, got_spread = build(scn, net, log.records(), presence)
    assert log.written < sum(len(v) for v in every.values()) / 2  # it did keep fewer
    assert log.late > 0
    for a in ("t", "ids", "pos", "vel", "status"):
        np.testing.assert_array_equal(getattr(got_traj, a), getattr(want_traj, a))
    assert got_spread == want_spread
    for step in (0.02, 0.01, 0.03, 0.007, 1 / 3):  # the sample times, as build_trajectory has them
        k = np.arange(0, 400_000, 13)
        lg = ObserverLog(step, 1e5, tmp_path, window=1.0)
        assert [lg._time(int(i)) for i in k] == np.round(k * step, 12).tolist()
        lg.close()
    log.close()
    orc.log.close()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_array_trajectory_builder_gives_netsims_numbers(seed):
    # The orchestrator builds its trajectory with report.trajectory.trajectory_from_messages (arrays);
    # the oracle is build_trajectory (a Python loop per sample and robot), on records
    # with every status, silences longer than the timeout, stamps before the start and token
    # changes (in and out of time order), with and without a leader.
    import types

    from ringleader.report.trajectory import trajectory_from_messages
    from ringleader.report.trajectory import build_trajectory as build

    rng = np.random.default_rng(seed)
    records = {}
    for rid in (1, 2, 3, 5, 8):
        t = np.sort(rng.uniform(-0.05, 6.3, int(rng.integers(0, 400))))
        if rid == 3:
            t = t[(t < 1.0) | (t > 3.5)]  # silent for longer than the timeout
        rows = []
        for j, tj in enumerate(t):
            st = int(rng.choice([0, 0, 0, 0, 1, 2, 3]))
            x, y, vx, vy, lx, ly, lvx, lvy = rng.normal(0.0, 3.0, 8)
            rows.append((float(tj), x, y, vx, vy, float(st), lx, ly, lvx, lvy, 1.0, float(j),
                         0.0))
        records[rid] = [rows[i] for i in rng.permutation(len(rows))]  # any arrival order
    presence = [(0.5, 2, False), (1.2, 2, True), (2.0, 5, False), (1.9, 5, True),
                (4.0, 8, False)]
    for sample, timeout, lead in ((0.02, 1.0, True), (0.05, 0.3, True), (0.03, 1.0, False)):
        scn = types.SimpleNamespace(run=types.SimpleNamespace(sample=sample, t_end=6.0),
                                    leader=object() if lead else None)
        net = types.SimpleNamespace(control_period=0.02, silent_timeout=timeout)
        want, want_spread = build(scn, net, records, presence)
        got, got_spread = trajectory_from_messages(
            records, presence, sample=max(sample, 0.02), t_end=6.0, silent_timeout=timeout,
            has_leader=lead)
        assert len(want) > 100
        for a in ("t", "ids", "pos", "vel", "status"):
            np.testing.assert_array_equal(getattr(got, a), getattr(want, a), err_msg=a)
        assert got_spread == want_spread


def test_the_observer_memory_does_not_grow_with_the_length_of_the_run(tmp_path):
    # Issue 9: one row per state message heard, for the whole run. Now a robot costs the same
    # memory at the end of a long run as after a minute of it.
    import tracemalloc

    from ringleader.swarm.orchestrator import ObserverLog

    log = ObserverLog(0.02, 3600.0, tmp_path, window=2.0, flush_rows=256)
    row = lambda t: (t, 1.0, 2.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.0, 0.0, 1.0, 0.0, 0.0)  # noqa: E731

    def feed(k0, k1):
        for k in range(k0, k1):
            for rid in range(1, 5):
                log.add(rid, row(k * 0.02))

    feed(0, 3000)  # a minute of mission time at 50 Hz, 4 robots
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    feed(3000, 15000)  # four minutes more
    grown = tracemalloc.get_traced_memory()[0] - base
    tracemalloc.stop()
    assert log.count[1] == 15000 and log.written > 50_000  # it went to the file
    assert grown < 100_000, f"{grown} bytes more after 48000 messages"
    recs = log.records()
    assert sorted(recs) == [1, 2, 3, 4] and len(recs[3]) == 15000
    log.close()


def test_a_log_histogram_gives_percentiles_within_its_bin_width():
    from ringleader.report.metrics import LogHistogram

    rng = np.random.default_rng(1)
    x = rng.lognormal(-4.0, 1.5, 20000)  # latencies around 20 ms, seconds
    h = LogHistogram()
    for v in x:
        h.add(float(v))
    for bad in (float("nan"), float("inf"), -1e300, 1e300):
        h.add(bad)
    assert h.out_of_range == 4 and h.n == x.size
    for q in (50, 90, 99):
        assert h.percentile(q) == pytest.approx(np.percentile(x, q), rel=0.012)
    assert LogHistogram().percentile(50) is None


def test_the_observer_holds_states_to_the_robots_bounds_which_hold_an_honest_run(tmp_path):
    # The observer refuses what the robots refuse (runtime.plausibility_bounds); the oracle for
    # "honest": the centralized simulation of the paper's Scenario 1 (a moving leader,
    # obstacles, saturation): every sample of it lies within them.
    import dataclasses

    from conftest import PAPER
    from ringleader.sim.runtime import plausibility_bounds as robots_bounds
    from ringleader.scenario import load_scenario
    from ringleader.sim import simulate
    from ringleader.swarm.orchestrator import plausibility_bounds

    scn = load_scenario(PAPER / "scenario1.toml")
    b, r = plausibility_bounds(scn), robots_bounds(scn)
    assert (b.xmin, b.xmax, b.vmax) == (r["cx"] - r["extent"], r["cx"] + r["extent"],
                                        r["max_speed"])
    tr = simulate(scn).traj
    assert np.all((tr.pos[:, 0] >= b.xmin) & (tr.pos[:, 0] <= b.xmax))
    assert np.all((tr.pos[:, 1] >= b.ymin) & (tr.pos[:, 1] <= b.ymax))
    assert np.max(np.hypot(tr.vel[:, 0], tr.vel[:, 1])) <= b.vmax
    assert b.xmax < 1e5 and b.vmax < 1e5  # ... and a million units away is not
    # [network] workspace (a half-width) and max_speed override them
    from ringleader.sim.runtime import network_of

    class Net:  # the scenario's [network] section with the two keys set
        def __init__(self, **keys):
            self.__dict__.update(keys)

        def __getattr__(self, name):
            return getattr(network_of(scn), name)

    o = plausibility_bounds(dataclasses.replace(scn, network=Net(workspace=50.0, max_speed=3.0)))
    assert (o.xmax - o.xmin, o.ymax - o.ymin, o.vmax) == (100.0, 100.0, 3.0)
    with pytest.raises(ValueError, match="network.max_speed"):
        plausibility_bounds(dataclasses.replace(scn, network=Net(max_speed=-1.0)))


def test_output_files_are_replaced_whole_or_not_at_all(tmp_path):
    from ringleader.report.output import atomic_path, write_json

    f = tmp_path / "network.json"
    assert write_json(f, {"a": [1.0, float("inf")], "b": float("nan")}) == 2
    assert _strict_json(f) == {"a": [1.0, None], "b": None}
    with pytest.raises(RuntimeError):
        with atomic_path(f) as tmp:
            tmp.write_text("{half")
            raise RuntimeError("killed half-way")
    assert _strict_json(f) == {"a": [1.0, None], "b": None}  # the old file, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["network.json"]  # no temp file left
    assert oct(f.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m
