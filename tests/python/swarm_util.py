"""Helpers for the tests that run real robot processes on 127.0.0.1."""

import collections
import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

BASE = """name = "{name}"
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
position = [{lx}, {ly}]
{leader}
{robots}
{events}
[network]
control_period = 0.02
silent_timeout = 1.0
{network}
[run]
t_end = {t_end}
"""

RING = [(1.0, 0.0), (0.0, 1.5), (-1.0, 0.2), (0.3, -1.2), (2.0, 2.0), (-2.0, -1.5)]


def scenario(tmp_path: Path, name: str, *, n: int = 5, events: str = "", network: str = "",
             t_end: float = 14.0, leader: str = "fixed = true", start=None, lpos=(0.0, 0.0)) -> Path:
    pts = start or RING[:n]
    robots = "\n".join(f"[[robots]]\nposition = [{x}, {y}]" for x, y in pts)
    text = BASE.format(name=name, robots=robots, events=events, network=network, t_end=t_end,
                       leader=leader, lx=lpos[0], ly=lpos[1])
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def agent_pids(swarm: str, module: bytes = b"ringleader.swarm.agent") -> list[int]:
    """PIDs of running `ringleader agent` (or other module's) processes of this swarm (/proc)."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            cmd = (Path("/proc") / d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if module in cmd and swarm.encode() in cmd:
            try:  # skip zombies
                st = (Path("/proc") / d / "stat").read_text().split()[2]
            except OSError:
                continue
            if st != "Z":
                out.append(int(d))
    return out


def agent_pid(swarm: str, rid: int):
    """The PID of robot rid's running `ringleader agent` process of this swarm, or None."""
    for pid in agent_pids(swarm):
        try:
            cmd = (Path("/proc") / str(pid) / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"--id" in cmd and cmd[cmd.index(b"--id") + 1:][:1] == [str(rid).encode()]:
            return pid
    return None


def process_state(pid):
    """A process's state letter from /proc (R, S, T stopped, Z zombie, ...); None if gone."""
    if pid is None:
        return None
    try:
        stat = (Path("/proc") / str(pid) / "stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[0]


def kill_swarm(swarm: str) -> None:
    for pid in agent_pids(swarm) + agent_pids(swarm, b"ringleader.swarm.relay"):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def run_swarm(path: Path, out: Path, *extra: str, speed: float = 4.0, timeout: float = 240.0,
              swarm: str = None):
    swarm = swarm or f"t{os.getpid()}-{path.stem}"
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(path), "--out", str(out),
           "--speed", str(speed), "--quiet", "--no-gif", "--swarm-name", swarm, *extra]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    finally:
        kill_swarm(swarm)
    return r


def results(out: Path):
    m = json.loads((out / "metrics.json").read_text())
    n = json.loads((out / "network.json").read_text())
    return m, n


def agent_stats(out: Path) -> list[dict]:
    return [json.loads(f.read_text()) for f in sorted((out / "agents").glob("robot*.json"))]


def wait_for(cond, timeout: float, what: str, step: float = 0.05):
    deadline = time.time() + timeout
    while time.time() < deadline:
        v = cond()
        if v:
            return v
        time.sleep(step)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def mission_running(proc) -> bool:
    """True once the orchestrator's progress line says the mission is past t = 0.5."""
    line = proc.stdout.readline()  # it prints a progress line every second
    if line.startswith("[swarm] t ="):
        return float(line.split("=")[1].split("/")[0]) > 0.5
    return False


@contextlib.contextmanager
def running_swarm(path: Path, out: Path, swarm: str, *extra: str, speed: float = 4.0):
    """`ringleader swarm` started in the background (progress lines on), yielded once its
    mission runs; on the way out every process of the swarm is gone, whatever happened."""
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(path), "--out", str(out),
           "--speed", str(speed), "--no-gif", "--swarm-name", swarm, *extra]
    orc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: mission_running(orc), 60, "the mission to start")
        yield orc
    finally:
        if orc.poll() is None:
            orc.kill()
        orc.communicate()
        kill_swarm(swarm)


def refused_in_mission(peers: dict, n_peers: int) -> dict:
    """A robot's refused peer messages (its statistics' ``peers["rejected"]``) less what the end
    of a mission explains: robots leave at slightly different moments, and a peer's liveliness
    token may be gone before its last states and its goodbye arrive, which the dead rule then
    refuses ("dead"; cpp/include/ringleader/peers.hpp). A few of those per peer (at most 4) are
    that race; more, or any other reason, is returned as refused."""
    rej = dict(peers.get("rejected", {}))
    if rej.get("dead", 0) <= 4 * n_peers:
        rej.pop("dead", None)
    return rej


class Batches:
    """Every batch published on ringleader/SWARM/batch/R, decoded, as it arrives (a Zenoh
    subscriber of ``session``; test_relay and test_split_relays)."""

    def __init__(self, session, swarm: str, relay: int = 1) -> None:
        self.got: collections.deque = collections.deque()
        self.cond = threading.Condition()
        self.sub = session.declare_subscriber(f"ringleader/{swarm}/batch/{relay}", self._on)

    def _on(self, smp) -> None:
        from ringleader.transport import codec

        with self.cond:
            self.got.append(codec.decode_batch(smp.payload.to_bytes()))
            self.cond.notify_all()

    def wait(self, n: int, timeout: float = 10.0) -> list:
        with self.cond:
            assert self.cond.wait_for(lambda: len(self.got) >= n, timeout), list(self.got)
            return list(self.got)
