"""A live 5-robot swarm (one `ringleader agent` process per robot, `ringleader swarm` on
127.0.0.1) while another process (tests/python/hostile.py) publishes faulty, forged and garbage
messages on its keys (issue 9, item 6). What a user relies on, whatever a peer sends: every robot
process runs to the end of the mission and exits 0 with no traceback, the orchestrator exits 0 and
writes valid JSON (no NaN/Infinity), the pentagon forms, no leader copy is dragged away, a forged
robot is heard again within silent_timeout + 1 s after the forgery stops, and a flood of ids does
not grow a robot's memory.

Each test runs one short mission at --speed 2 (the attacks of a test run together); the modes
and their messages are described in hostile.py."""

import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np

from swarm_util import agent_pids, kill_swarm, wait_for

HERE = Path(__file__).resolve().parent
HOSTILE = HERE / "hostile.py"

SPEED = 2.0
PERIOD = 0.02
SILENT = 1.0
IDS = [1, 2, 3, 4, 7]  # the mission's robots; 5, 6 and 8 are unused ids the attacker takes
SIDE_TOL = 0.02  # final side spread of a polygon about a fixed centre (as in test_swarm.py)
LEADER_TOL = 0.05  # the leader is fixed at (0, 0); its copies agree exactly without an attack

SCENARIO = """name = "{name}"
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
position = [0.0, 0.0]
fixed = true
[[robots]]
position = [1.0, 0.0]
[[robots]]
position = [0.0, 1.5]
[[robots]]
position = [-1.0, 0.2]
[[robots]]
position = [0.3, -1.2]
[[robots]]
id = 7
position = [2.0, 2.0]
[network]
control_period = {period}
silent_timeout = {silent}
[run]
t_end = {t_end}
"""


def _no_constant(name):
    raise ValueError(f"non-JSON constant {name}")


def strict_json(path: Path):
    """Parse a JSON file, refusing NaN and Infinity (which Python's json writes by default)."""
    return json.loads(path.read_text(), parse_constant=_no_constant)


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


def _rss_kb(pid: int):
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


class Run:
    """One attacked mission: what the orchestrator, the robots and the attacker left behind."""

    def __init__(self, out: Path, orc_rc: int, orc_err: str, report: dict, alive_after: list,
                 rss_before: dict, rss_after: dict, t_end: float):
        self.out = out
        self.rc = orc_rc
        self.err = orc_err
        self.report = report
        self.alive_after = alive_after
        self.rss_before = rss_before
        self.rss_after = rss_after
        self.t_end = t_end


def attacked_run(tmp_path: Path, name: str, modes: str, *args: str, t_end: float,
                 early: bool = False, rss: bool = False) -> Run:
    """Run the mission with `hostile.py --mode modes *args` attacking it. early: the attacker
    connects as soon as the orchestrator listens (before the robots are started), else once every
    robot process runs. rss: the robots' RSS is read when the attack begins and when it stops."""
    from ringleader.transport.zenoh_link import free_port

    scn = tmp_path / f"{name}.toml"
    scn.write_text(SCENARIO.format(name=name, period=PERIOD, silent=SILENT, t_end=t_end))
    out = tmp_path / "o"
    port = free_port()
    swarm = f"h{os.getpid()}-{name}"
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(scn), "--out", str(out),
           "--speed", str(SPEED), "--quiet", "--no-gif", "--swarm-name", swarm,
           "--port", str(port)]
    rep_path = tmp_path / "hostile.json"
    orc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    atk = None
    alive_after: list = []
    rss_before: dict = {}
    rss_after: dict = {}
    try:
        if early:
            wait_for(lambda: _listening(port) or orc.poll() is not None, 60,
                     "the orchestrator to listen")
        else:
            wait_for(lambda: len(agent_pids(swarm)) == len(IDS) or orc.poll() is not None, 90,
                     "every robot process")
        mark = tmp_path / "hostile.begins"
        with open(tmp_path / "hostile.log", "wb") as log:
            atk = subprocess.Popen([sys.executable, str(HOSTILE), "--swarm", swarm, "--connect",
                                    f"tcp/127.0.0.1:{port}", "--mode", modes,
                                    "--report", str(rep_path), "--mark", str(mark), *args],
                                   stdout=subprocess.DEVNULL, stderr=log)
        if rss:  # the robots' memory when the attack begins
            wait_for(lambda: mark.exists() or atk.poll() is not None, 90, "the attack to begin")
            rss_before = {p: _rss_kb(p) for p in agent_pids(swarm)}
        # the attack stops (at a mission time it was given, or after its wall duration) before
        # the mission ends: which robots are running then?
        stopped = Path(str(mark) + ".stopped")
        wait_for(lambda: stopped.exists() or atk.poll() is not None or orc.poll() is not None,
                 180, "the attack to stop")
        alive_after = agent_pids(swarm)
        if rss:
            rss_after = {p: _rss_kb(p) for p in alive_after}
        try:
            _so, se = orc.communicate(timeout=t_end / SPEED + 60.0)
        except subprocess.TimeoutExpired:
            orc.kill()
            _so, se = orc.communicate()
            se += f"\n(the orchestrator did not finish within {t_end / SPEED + 60.0:g} s: killed)"
        try:  # (it has stopped, or has nothing left to attack)
            atk.wait(timeout=30)
        except subprocess.TimeoutExpired:
            pass
    finally:
        for p in (atk, orc):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        kill_swarm(swarm)
    log = (tmp_path / "hostile.log").read_text()
    report = json.loads(rep_path.read_text()) if rep_path.exists() else None
    run = Run(out, orc.returncode, se, report, alive_after, rss_before, rss_after, t_end)
    run.attacker = (atk.returncode, log)
    return run


def _robot_stats(out: Path) -> dict:
    """{robot id: its statistics at exit} (agents/robotK-I.json, parsed strictly)."""
    stats = {}
    for f in sorted((out / "agents").glob("robot*.json")):
        s = strict_json(f)
        stats[s["id"]] = s
    return stats


def _final_shape(out: Path):
    """The last sample's formation of the mission's robots only (trajectory.csv), and its
    side spread: a check of the robots that does not depend on what else the observer took in."""
    from ringleader.report.metrics import formation_shape

    a = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    last = a[a["t"] == a["t"].max()]
    keep = np.isin(last["id"], IDS)
    pos = np.column_stack([last["x"][keep], last["y"][keep]])
    ids = last["id"][keep].astype(np.int64)
    sh = formation_shape(ids, pos, np.zeros(len(ids), dtype=np.int8), False)
    return sorted(int(i) for i in ids), sh


def check_survived(run: Run) -> dict:
    """Every robot ran to the end and exited 0 without a traceback; the orchestrator exited 0;
    every JSON file is valid JSON. Returns the robots' statistics."""
    assert run.rc == 0, f"the orchestrator exited {run.rc}:\n{run.err[-3000:]}"
    assert "Traceback" not in run.err, run.err[-3000:]
    assert len(run.alive_after) == len(IDS), (
        f"robot processes running when the attack stopped: {len(run.alive_after)} of {len(IDS)}")
    for f in sorted((run.out / "agents").glob("robot*.log")):
        text = f.read_text(errors="replace")
        assert "Traceback" not in text, f"{f.name}:\n{text[-3000:]}"
    m = strict_json(run.out / "metrics.json")
    n = strict_json(run.out / "network.json")
    assert n["unexpected_deaths"] == [], n["unexpected_deaths"]
    stats = _robot_stats(run.out)
    assert sorted(stats) == IDS, sorted(stats)
    for rid, s in stats.items():  # it ticked to the end of the mission (none skipped by a hang)
        assert s["ticks"] >= 0.9 * run.t_end / PERIOD, (rid, s["ticks"], s.get("hangs"))
    run.metrics, run.network = m, n
    rc, log = run.attacker  # and the attack did run (else the above proves nothing)
    assert rc == 0 and run.report is not None, f"the attacker failed (exit {rc}):\n{log[-3000:]}"
    return stats


def check_pentagon(run: Run) -> None:
    ids, sh = _final_shape(run.out)
    assert ids == IDS, f"robots in the last sample: {ids}"
    spread = float((sh.sides.max() - sh.sides.min()) / sh.sides.mean())
    assert spread < SIDE_TOL, f"the robots' final sides {sh.sides} (spread {spread:.3f})"
    m = run.metrics  # and the report says so (it lists only the mission's robots)
    assert m["final_robot_ids"] == IDS, m["final_robot_ids"]
    assert m["final_side_spread"] < SIDE_TOL, m["final_side_spread"]


def check_leader(run: Run) -> None:
    """The leader is fixed at (0, 0): every robot's last copy is still there, and so are the
    report's leader and the copies' spread."""
    seen = run.report["seen"]
    for rid in IDS:
        s = seen.get(str(rid))
        assert s is not None and "lx" in s, f"robot {rid} never seen active: {seen}"
        d = math.hypot(s["lx"], s["ly"])
        assert d < LEADER_TOL, f"robot {rid}'s leader copy dragged to ({s['lx']}, {s['ly']})"
    lx, ly = run.metrics["leader_final_position"]
    assert math.hypot(lx, ly) < LEADER_TOL, run.metrics["leader_final_position"]
    spread = run.network["leader_copy_spread"]
    assert spread["max"] is not None and spread["max"] < LEADER_TOL, spread


def test_absurd_leader_copies_garbage_and_bad_control_messages_crash_nobody(tmp_path):
    # The attacker is up before the robots: its bad control messages (a start with t0 = 1e300
    # among them) reach them before the orchestrator's start; then, with the mission running,
    # peers 5 and 6 say a leader at 1e300 and at 1e6 stamped 1e6 s ahead, among garbage on
    # every key, until t = 11 of 14.
    run = attacked_run(tmp_path, "absurd", "absurd-leader,garbage,control", "--stop-t", "11",
                       "--duration", "40", t_end=14.0, early=True)
    stats = check_survived(run)
    sent = run.report["sent"]  # (it did attack)
    assert sent["absurd-leader"] > 500 and sent["garbage"] > 1000 and sent["control"] > 500, sent
    # (Whether its first messages come before the orchestrator's start is a race with the
    # orchestrator, which does not wait for it: on a loaded machine the attacker's first
    # messages came at mission time 1.2. So the test does not assert it; every robot counting
    # bad control messages, below, is what it asserts.)
    check_pentagon(run)
    check_leader(run)
    rej = run.network["rejected"]
    for why in ("truncated", "oversized", "malformed", "nonfinite", "spoofed"):
        assert rej.get(why, 0) > 0, (why, rej)
    assert all(s["bad_control"] > 0 for s in stats.values()), {
        r: s["bad_control"] for r, s in stats.items()}
    for rid, s in stats.items():  # the absurd states were refused (and counted), not used
        for fake in run.report["ids"]["absurd-leader"]:
            p = s["peers"]["peers"].get(str(fake), {})
            assert p.get("accepted", 0) == 0, (f"robot {rid} took in {p['accepted']} absurd "
                                               f"states of peer {fake}")


def test_a_forged_newer_incarnation_deafens_the_robots_to_robot_3_only_while_it_lasts(tmp_path):
    # Robot 3's own messages, echoed with incarnation 0xFFFFFFFF from t = 3 to 9; the mission
    # ends silent_timeout + 1 s after that: by then every robot must be hearing the real robot 3
    # again (its last accepted message is of the real incarnation and sent after the forgery).
    stop = 9.0
    run = attacked_run(tmp_path, "forge", "forge-incarnation", "--start-t", "3", "--stop-t",
                       str(stop), "--duration", "40", t_end=stop + SILENT + 1.0)
    stats = check_survived(run)
    rep = run.report
    assert rep["sent"]["forge-incarnation"] > 200, rep["sent"]
    real = stats[3]["incarnation"]
    assert rep["victim_incarnation"] == real and rep["victim_seq_at_stop"] > 0, rep
    for rid, s in stats.items():
        if rid == 3:
            continue
        p = s["peers"]["peers"]["3"]
        assert p["incarnation"] == real and p["seq"] > rep["victim_seq_at_stop"], (
            f"robot {rid} still deaf to robot 3 at t_end = stop + {SILENT + 1.0:g}: last "
            f"accepted {p}, real incarnation {real}, real seq at the stop "
            f"{rep['victim_seq_at_stop']}")
    check_pentagon(run)
    check_leader(run)


def test_a_dragging_peer_a_fast_peer_and_a_forged_sequence_move_no_leader(tmp_path):
    # From t = 2 to 12 of 14: peer 6 says the swarm's own leader copy + (0.25, 0) at every tick
    # (a mean of the copies would follow it away: ~0.2 per second), peer 5 a valid state at 100
    # times the control rate (both unused ids within the mission's), and robot 3's messages come
    # again with its sequence numbers counting up to 0xFFFFFFFF.
    stop = 12.0
    run = attacked_run(tmp_path, "drag", "drag,fast,forge-seq", "--start-t", "2", "--stop-t",
                       str(stop), "--duration", "40", "--ids", "6,6,5", t_end=stop + SILENT + 1.0)
    stats = check_survived(run)
    rep = run.report
    span = (rep["last_t"] - rep["first_t"]) / SPEED  # wall seconds of attack
    assert rep["sent"]["drag"] > 0.8 * span * SPEED / PERIOD, (rep["sent"], span)
    assert rep["sent"]["fast"] > 20 * span * SPEED / PERIOD, (rep["sent"], span)
    check_leader(run)
    check_pentagon(run)
    for rid, s in stats.items():
        if rid != 3:
            p = s["peers"]["peers"]["3"]
            assert p["seq"] < 0xFFFF0000 and p["seq"] > rep["victim_seq_at_stop"], (
                f"robot {rid} still deaf to robot 3 at t_end = stop + {SILENT + 1.0:g}: last "
                f"accepted {p}, real seq at the stop {rep['victim_seq_at_stop']}")


def test_a_flood_of_thousands_of_ids_neither_moves_the_robots_nor_grows_their_memory(tmp_path):
    # 5000 distinct ids (1000..5999), each a valid-looking state among the robots with the
    # robots' charge, 2000 messages per wall second from t = 2 to 12 of 14 (5 s of wall time).
    # (Before the robot node, a robot's RSS grew by 1-2 MB over those 10 s without a flood and
    # by 20-27 MB with it: one receive stream was kept per sender id ever seen.)
    run = attacked_run(tmp_path, "flood", "flood-ids", "--start-t", "2", "--stop-t", "12",
                       "--duration", "40", t_end=14.0, rss=True)
    check_survived(run)
    assert run.report["sent"]["flood-ids"] > 5000, run.report["sent"]
    check_pentagon(run)
    check_leader(run)
    grew = {p: (run.rss_after[p] - run.rss_before[p]) / 1024.0 for p in run.rss_after
            if run.rss_before.get(p) and run.rss_after.get(p)}
    assert len(grew) == len(IDS), (run.rss_before, run.rss_after)
    assert max(grew.values()) < 5.0, f"RSS growth per robot during the flood (MB): {grew}"
