"""``ringleader swarm``: the orchestrator. One ``ringleader agent`` process per robot, a common
clock, the scenario's events (faults included), and a record of every state message taken from
its own observer subscription (never from the robots' memory).

    ringleader swarm SCENARIO.toml [--out DIR] [--speed X] [--seed S] [impairment flags]

Writes into DIR (default out/<name>-swarm/): trajectory.csv, metrics.json, plot.svg (and
plot.png with ``--png``) and run.mcap as ``simulate`` does, plus network.json and swarm.gif;
each agent's log and statistics under DIR/agents/ (what an earlier run left in DIR goes first).
Exits 0 on success, 2 on bad input, 1 if a robot process died without being told (or the swarm
could not start, or a file could not be written), 130 / 143 on SIGINT / SIGTERM. On Ctrl-C,
SIGTERM or any failure it stops and reaps every process it started; on a signal it then writes
what it heard up to then (metrics.json ``"interrupted": true``, ``time_reached``). Every process
it starts is also killed by the kernel when the orchestrator dies (PR_SET_PDEATHSIG), a
SIGKILLed orchestrator included, stopped robots included.

What the observer hears is untrusted (docs/swarm.md, "What the observer keeps"): a state message
is kept only if it decodes, comes from a robot id and incarnation this orchestrator launched,
is stamped no later than the mission clock (plus a tolerance), and lies within the scenario's
plausibility bounds (:func:`plausibility_bounds`); everything else is counted by reason. What it
keeps is bounded: per robot only the latest message of each sample interval of trajectory.csv,
streamed to an unlinked temporary file in DIR and read back at the end.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import secrets
import signal
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from ..events import EventHandler, Timeline, dispatch
from ..report.gif import write_gif
from ..scenario.errors import OneLineParser, ScenarioError

__all__ = ["main", "Orchestrator", "Bounds", "plausibility_bounds", "ObserverLog",
           "die_with_parent", "keep_up_verdict"]

EXIT_BAD_INPUT = 2
SPAWN_BATCH = 6  # robot processes starting at once
FUTURE_TOL_WALL_S = 0.5  # a state stamped this far ahead of the observer's clock is refused
STALE_WALL_S = 2.0  # a state this much older than its robot's latest is dropped (out of order)
PRESENCE_MAX = 100_000  # liveliness changes kept (a flapping token may not grow the log)
ROBOT_NICE = 0  # robots yield to the shared processes (observer, relays, router) by this much; measured no gain at 64 (docs/performance.md)
STANDBY_POOL = 4  # warm interpreters kept ready for the add and restart events still to come
LIVE_PERIOD_S = 0.05  # wall seconds between two frames for the live page (--live): 20 Hz


class _Stop(Exception):
    pass


@dataclass
class _Agent:
    rid: int
    incarnation: int
    proc: subprocess.Popen
    endpoint: str
    log: Path
    stats: Path
    told_to_die: bool = False
    stopped: bool = False


def _last_words(log: Path) -> str:
    """': ' and the last line a dead robot wrote to its log (its own one-line reason, or a
    traceback's last line), at most 300 characters of it; '' if it wrote nothing."""
    try:
        with open(log, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 4096))
            tail = f.read().decode("utf-8", "replace")
    except OSError:
        return ""
    lines = [ln.strip() for ln in tail.splitlines() if ln.strip()]
    return f": {lines[-1][:300]}" if lines else ""


# -- processes die with the orchestrator ------------------------------------------------------

def die_with_parent(env: dict) -> dict:
    """``env`` for a process this orchestrator starts: the process asks the kernel for SIGKILL
    when the orchestrator dies (lifeline.py: PR_SET_PDEATHSIG, kept across exec, set by the
    child itself first thing; no ``preexec_fn``), so a SIGKILLed orchestrator takes its robots,
    standbys, relays and routers with it, stopped ones included (SIGKILL reaches a stopped
    process). Call Popen from the main thread (it lives as long as the process)."""
    from .lifeline import child_env

    return child_env(env)


# -- what the observer believes ----------------------------------------------------------------

@dataclass(frozen=True)
class Bounds:
    """Where a robot (or its copy of the leader) can plausibly be, and how fast it can move
    (mission units). A state message outside them is not kept."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    vmax: float

    def reject(self, st) -> Optional[str]:
        """None if the decoded state ``st`` (codec.State) is plausible; else "state" (the
        robot's own position or speed is not) or "leader" (only its copy of the leader)."""
        x0, x1, y0, y1, v = self.xmin, self.xmax, self.ymin, self.ymax, self.vmax
        _m, _v, _s, _i, _f, _inc, _seq, _t, x, y, vx, vy, _q, _r, lx, ly, lvx, lvy, _w = st
        v2 = v * v  # (a product of finite floats overflows to inf, no raise)
        if not (x0 <= x <= x1 and y0 <= y <= y1) or vx * vx + vy * vy > v2:
            return "state"
        if not (x0 <= lx <= x1 and y0 <= ly <= y1) or lvx * lvx + lvy * lvy > v2:
            return "leader"
        return None


def plausibility_bounds(scn) -> Bounds:
    """The bounds the observer holds the robots' states to: the robots' own
    (runtime.plausibility_bounds, docs/protocol.md "What a peer can make a robot do": the box
    about every start, added robot, obstacle and the leader's own path, widened by 10 formation
    radii + 10, and 10 x (the leader's peak speed + 1 + the terminal speed + the box's
    half-width); ``[network] workspace`` (the half-width) and ``max_speed`` override them), so
    that the record refuses what the robots refuse."""
    from ..sim.runtime import plausibility_bounds as robots_bounds

    b = robots_bounds(scn)
    e = float(b["extent"])
    v = float(b["max_speed"])
    if not (math.isfinite(e) and e > 0.0):
        raise ValueError(f"network.workspace: must be a finite half-width > 0, got {e!r}")
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"network.max_speed: must be a finite number > 0, got {v!r}")
    return Bounds(b["cx"] - e, b["cx"] + e, b["cy"] - e, b["cy"] + e, v)


class _Rows(np.ndarray):
    """Rows as an array whose truth is 'has rows' (report.trajectory.build_trajectory tests ``if rows``)."""

    def __bool__(self) -> bool:
        return self.shape[0] > 0


ROW_WIDTH = 13  # t_true, x, y, vx, vy, status, lx, ly, lvx, lvy, incarnation, seq, recv_wall
# a unicycle mission's rows: then the message v2's theta and lookahead (x, y, vx, vy are the
# look-ahead point's, as said; build_trajectory turns them into the axle's: docs/swarm.md)
ROW_WIDTH_UNICYCLE = ROW_WIDTH + 2
_V2_TAIL = struct.Struct("<dd")  # theta, lookahead: a state message v2's last 16 bytes


class ObserverLog:
    """What the observer keeps of the state messages it accepted, in memory bounded by the
    number of robots, not by the length of the run.

    trajectory.csv samples every ``ts`` = max(run.sample, control_period) and, at sample time
    t_k (``np.round(k * ts, 12)``), uses each robot's latest message stamped at or before
    t_k + 1e-9 (report.trajectory.build_trajectory). Of the messages stamped in (t_(k-1) + 1e-9, t_k + 1e-9]
    (bucket k), only the latest can ever be that one: the log keeps, per robot, the best message
    of its current bucket in memory and writes each finished bucket's to an unlinked temporary
    file (``folder``), read back by :meth:`records` at the end. The same trajectory results as
    keeping every message (a test holds it). A message for an earlier bucket than the robot's
    current one (out of order) is written as it is (build_trajectory takes the latest of what it
    is given), unless it is more than ``window`` mission seconds behind: then it is dropped and
    counted as ``stale``. Also kept per robot: the number of messages and the latest one.
    ``width``: the floats of a row (ROW_WIDTH; a unicycle mission's ROW_WIDTH_UNICYCLE)."""

    def __init__(self, ts: float, t_end: float, folder: Path, window: float,
                 flush_rows: int = 4096, width: int = ROW_WIDTH) -> None:
        self.width = int(width)
        self._row = struct.Struct(f"<{self.width + 1}d")  # on disk: robot id, then the row
        self.ts = float(ts)
        self.n = int(math.floor(t_end / self.ts + 1e-9))  # samples 0..n
        self.window_buckets = max(2, int(math.ceil(window / self.ts)))
        self._folder = folder
        self._file = tempfile.TemporaryFile(dir=folder, prefix=".observer-")
        self._buf = bytearray()  # rows packed as self._row (robot id, then the row), to be written
        self._in_buf = 0
        self._flush_rows = int(flush_rows)
        self._cur: dict[int, list] = {}  # robot id -> [bucket, its latest row]
        self.count: dict[int, int] = {}
        self.last: dict[int, tuple] = {}
        self.stale = 0
        self.late = 0
        self.written = 0

    def _time(self, k: int) -> float:
        """Sample time k as build_trajectory has it: ``np.round(k * ts, 12)``, computed as NumPy
        computes it (times 1e12, round half to even, divided by 1e12) without NumPy's
        per-call cost (a test compares the two)."""
        return round(k * self.ts * 1e12) / 1e12

    def bucket(self, t: float) -> int:
        """The first sample k with t <= t_k + 1e-9 (0 before the first, n + 1 after the last)."""
        if t <= 1e-9:
            return 0
        k = min(self.n + 1, max(0, int(math.ceil((t - 1e-9) / self.ts))))
        while k > 0 and t <= self._time(k - 1) + 1e-9:
            k -= 1
        while k <= self.n and t > self._time(k) + 1e-9:
            k += 1
        return k

    def add(self, rid: int, row: tuple) -> bool:
        """Take one accepted message's row; False if it was dropped as stale."""
        b = self.bucket(row[0])
        cur = self._cur.get(rid)
        if cur is None:
            self._cur[rid] = [b, row]
        elif b == cur[0]:
            if row[0] >= cur[1][0]:  # the latest of the bucket (ties: the later arrival)
                cur[1] = row
        elif b > cur[0]:
            self._write(rid, cur[1])
            cur[0], cur[1] = b, row
        elif cur[0] - b > self.window_buckets:
            self.stale += 1
            return False
        else:
            self.late += 1
            self._write(rid, row)
        self.count[rid] = self.count.get(rid, 0) + 1
        self.last[rid] = row
        return True

    def _write(self, rid: int, row: tuple) -> None:
        self._buf += self._row.pack(rid, *row)
        self._in_buf += 1
        if self._in_buf >= self._flush_rows:
            self._flush()

    def _flush(self) -> None:
        if self._in_buf:
            self._file.write(self._buf)
            self.written += self._in_buf
            self._buf = bytearray()
            self._in_buf = 0

    def records(self) -> "_RobotFiles":
        """{robot id: rows} of everything kept (the rows a trajectory is built from), a mapping
        that reads one robot's rows from disk when asked: the rows are sorted out into one
        unlinked file per robot, a chunk of the log at a time, so that no more than one robot's
        rows and one chunk are in memory at once (call once, at the end)."""
        for rid, (_b, row) in self._cur.items():
            self._write(rid, row)
        self._cur = {}
        self._flush()
        self._file.flush()
        rids = sorted(self.count)
        files: dict = {}
        width = self.width + 1
        for g in range(0, len(rids), FILES_AT_ONCE):  # (a bounded number of files open)
            group = rids[g:g + FILES_AT_ONCE]
            for rid in group:
                files[rid] = tempfile.TemporaryFile(dir=self._folder, prefix=".observer-")
            self._file.seek(0)
            while True:
                a = np.fromfile(self._file, dtype="<f8", count=CHUNK_ROWS * width)
                if a.size == 0:
                    break
                a = a.reshape(-1, width)
                ids = a[:, 0]
                for rid in group:
                    m = ids == rid
                    if m.any():
                        files[rid].write(a[m, 1:].tobytes())
            for rid in group:
                files[rid].flush()
        self._robot_files = _RobotFiles(files, self.width)
        return self._robot_files

    def close(self) -> None:
        rf = getattr(self, "_robot_files", None)
        for f in [self._file] + (list(rf.files()) if rf is not None else []):
            try:
                f.close()
            except OSError:
                pass


FILES_AT_ONCE = 256  # per-robot files open at once while sorting the log out
CHUNK_ROWS = 65536  # rows of the log read at once (7 MB)


class _RobotFiles(Mapping):
    """robot id -> its rows (an array), read from its own file when asked."""

    def __init__(self, files: dict, width: int = ROW_WIDTH) -> None:
        self._files = files
        self._width = width

    def __getitem__(self, rid: int):
        f = self._files[rid]
        f.seek(0)
        return np.fromfile(f, dtype="<f8").reshape(-1, self._width).view(_Rows)

    def __iter__(self):
        return iter(sorted(self._files))

    def __len__(self) -> int:
        return len(self._files)

    def __bool__(self) -> bool:
        return bool(self._files)

    def files(self):
        return self._files.values()


def _sanitize(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "-", name)[:40] or "swarm"


class Orchestrator(EventHandler):
    def __init__(self, scn, *, out: Path, speed: float, cli_spec: dict, seed: Optional[int],
                 flags: list[str], router: Optional[str] = None, progress: bool = True,
                 gif: bool = True, png: bool = False, lease_ms: int = 1000,
                 swarm_name: Optional[str] = None,
                 port: Optional[int] = None, agent_mode: str = "peer", relays: int = 0,
                 robot_nice: int = 0, router_relay: bool = False, secure=None,
                 zenoh_config: Optional[str] = None, spawn_routers: int = 0,
                 router_events: Sequence = ()) -> None:
        from ..sim.runtime import NetworkModel, network_of

        self.scn = scn
        self.out = out
        self.speed = speed
        self.flags = flags
        # --router, repeatable: every process connects to all of them (redundant routers)
        self.routers = [router] if isinstance(router, str) else list(router or [])
        self.router = self.routers[0] if self.routers else None
        # --secure: the orchestrator's Security (transport/security.py); every process it starts
        # gets --secure DIR and takes its own certificate there; every endpoint is tls/
        self.secure = secure
        self.scheme = "tls" if secure is not None else "tcp"
        self.zenoh_config = zenoh_config
        self._net_flags = ((["--secure", secure.folder] if secure is not None else [])
                           + (["--zenoh-config", zenoh_config] if zenoh_config else []))
        # --routers K: routers this orchestrator starts (router k carries relay k with
        # --router-relay), taken down and back by --router-kill / --router-restart (routers.py)
        self.router_set = None
        self.router_events = list(router_events)
        self._first_relay = 2 if router_relay else 1
        if spawn_routers:
            from ..transport.zenoh_link import limit_runtime_threads
            from .routers import RouterSet

            carry = min(spawn_routers, relays) if router_relay else 0
            self.router_set = RouterSet(spawn_routers, out / "agents", scheme=self.scheme,
                                        net_flags=self._net_flags, relays=carry,
                                        lease_ms=lease_ms,
                                        env=die_with_parent(limit_runtime_threads()))
            self.routers = list(self.router_set.endpoints)
            self.router = self.routers[0]
            self._first_relay = carry + 1
        self.progress = progress
        self.gif = gif
        self.png = png
        self.lease_ms = lease_ms
        self.net = network_of(scn)
        self.model = NetworkModel.from_scenario(scn, cli_spec, seed)
        self.agent_mode = agent_mode
        self.robot_nice = int(robot_nice)
        self.relays = relays
        self.router_relay = bool(router_relay)  # relay 1 is the router (ringleader router --relay 1)
        self.relay_procs: list = []
        self.swarm = swarm_name or f"{_sanitize(scn.name)}-{os.getpid()}-{secrets.token_hex(3)}"
        self.port = port
        self.timeline = Timeline.of(scn)  # the events to come (a live view may add to it)
        self.ids = self.timeline.ids()
        self.agents: dict[int, _Agent] = {}
        self.dead_agents: list[_Agent] = []
        # The observer believes only robots it launched: id -> the incarnations it started.
        self.launched: dict[int, set] = {}
        self._skew = dict(self.net.skew)  # robot id -> clock offset (mission s)
        self._key_ids: dict = {}  # key expression -> robot id (or None)
        self.bounds = plausibility_bounds(scn)
        # A stamp may run ahead of the observer's clock by this much (mission s): the robots
        # tick on the same host clock; half a second of wall time is plenty.
        self.future_tol = FUTURE_TOL_WALL_S * speed + 2.0 * self.net.control_period
        out.mkdir(parents=True, exist_ok=True)
        # A unicycle's messages are v2 (its heading): kept with theta and lookahead, whose
        # lookahead must be the scenario's (the robots were launched with it)
        self.unicycle = bool(scn.robot.unicycle)
        self.lookahead = float(scn.robot.lookahead) if self.unicycle else 0.0
        self.controlled_traj = None  # a unicycle run's look-ahead points (build_trajectory)
        self.log = ObserverLog(max(scn.run.sample, self.net.control_period), scn.run.t_end, out,
                               window=STALE_WALL_S * speed + self.future_tol,
                               width=ROW_WIDTH_UNICYCLE if self.unicycle else ROW_WIDTH)
        self.presence_log: list[tuple[float, int, bool]] = []
        self.presence_dropped = 0
        self.event_log: list[dict] = []
        self.unexpected: list[str] = []
        self.observer_rejects: dict[str, int] = {}
        # sender's send -> observer's drain, wall seconds (fixed memory)
        from ..report.metrics import LogHistogram

        self.latency = LogHistogram()
        self.t0: Optional[float] = None
        self.link = None
        self.spawned = 0
        # Warm `ringleader agent --standby` interpreters (proc, log) for add and restart: a robot
        # that comes back at mission time t is up at once instead of a Python start-up later.
        self.standby: list = []
        self.standby_made = 0
        self.standby_used = 0
        self.stop_signal: Optional[int] = None  # set by a SIGINT / SIGTERM handler
        self.time_reached: Optional[float] = None  # mission time when it stopped early
        # --live (ringleader.live.attach sets these): the page's server, its frames, the check
        # of what it asks for; what it asked that was refused
        self.live = None
        self.live_feed = None
        self.live_checker = None
        self.live_refused: list[dict] = []
        self.agent_scenario = scn.path  # the robots' file (--live: with spare ids, docs/live.md)
        self._live_events: dict = {}  # id -> event added from the page, until it is applied
        self._live_next = 0.0

    # -- processes -----------------------------------------------------------------------------
    def _spawn(self, rid: int, *, position=None, joining=False, heading=None) -> _Agent:
        from ..transport.zenoh_link import free_port, limit_runtime_threads

        prev = self.agents.get(rid)
        inc = (prev.incarnation + 1) if prev else 1
        for a in self.dead_agents:
            if a.rid == rid:
                inc = max(inc, a.incarnation + 1)
        port = free_port()
        ep = f"{self.scheme}/127.0.0.1:{port}"
        adir = self.out / "agents"
        adir.mkdir(parents=True, exist_ok=True)
        log = adir / f"robot{rid}-{inc}.log"
        stats = adir / f"robot{rid}-{inc}.json"
        connect = ((self.router_set.order_for(rid) if self.router_set else list(self.routers))
                   if self.routers else [self.observer_ep])
        others = [a.endpoint for a in self.agents.values() if a.proc.poll() is None][-2:]
        cmd = [sys.executable, "-m", "ringleader.swarm.agent", "--scenario", self.agent_scenario,
               "--id", str(rid), "--swarm", self.swarm, "--listen", ep,
               "--speed", repr(self.speed), "--incarnation", str(inc),
               "--stats-out", str(stats), "--lease-ms", str(self.lease_ms),
               "--mode", self.agent_mode, *self.flags, *self._net_flags]
        if self.relays:  # split relays (routers.py): every relay's batches, else one at a time
            split = self.router_set is not None and self.router_set.split and \
                self.relays == self.router_set.split
            cmd += ["--relayed", "--relays", "0" if split else str(self.relays)]
        if self.robot_nice:
            cmd += ["--nice", str(self.robot_nice)]
        if self.agent_mode == "client":
            others = []  # a client talks to its router only
        for c in connect + others:
            cmd += ["--connect", c]
        if position is not None:
            cmd.append(f"--position={float(position[0])!r},{float(position[1])!r}")
        if heading is not None:  # a unicycle restarted: where it was heading
            cmd.append(f"--heading={float(heading)!r}")
        if joining:
            cmd.append("--joining")
        if self.t0 is not None:
            cmd += ["--t0", repr(self.t0)]
        self.launched.setdefault(rid, set()).add(inc)
        proc = self._take_standby(cmd[3:], log)
        if proc is None:
            fh = open(log, "wb")
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=fh,
                                    stderr=subprocess.STDOUT,
                                    env=die_with_parent(limit_runtime_threads()))
            fh.close()
        a = _Agent(rid, inc, proc, ep, log, stats)
        self.agents[rid] = a
        self.spawned += 1
        return a

    def _events_to_come(self) -> int:
        return self.timeline.count("add", "restart", since=self.mission_time())

    def _fill_standby(self, pending_events: int) -> None:
        """Keep min(events still to come, STANDBY_POOL) warm interpreters."""
        from ..transport.zenoh_link import limit_runtime_threads

        self.standby = [w for w in self.standby if w[0].poll() is None]
        while len(self.standby) < min(pending_events, STANDBY_POOL):
            adir = self.out / "agents"
            adir.mkdir(parents=True, exist_ok=True)
            self.standby_made += 1
            log = adir / f"standby{self.standby_made}.log"
            with open(log, "wb") as fh:
                proc = subprocess.Popen([sys.executable, "-m", "ringleader.swarm.agent", "--standby",
                                         "--swarm", self.swarm],
                                        stdin=subprocess.PIPE, stdout=fh,
                                        stderr=subprocess.STDOUT,
                                        env=die_with_parent(limit_runtime_threads()))
            self.standby.append((proc, log))

    def _take_standby(self, argv: list, log: Path):
        """Hand argv to a warm interpreter (its log renamed to ``log``); None if none is ready."""
        while self.standby:
            proc, wlog = self.standby.pop(0)
            if proc.poll() is not None:
                continue
            try:
                proc.stdin.write((json.dumps(argv) + "\n").encode())
                proc.stdin.close()
            except OSError:  # it died meanwhile: try the next, or start one cold
                continue
            try:
                os.replace(wlog, log)
            except OSError:
                pass
            self.standby_used += 1
            return proc
        return None

    def _kill(self, rid: int, why: str) -> Optional[_Agent]:
        a = self.agents.pop(rid, None)
        if a is None:
            return None
        a.told_to_die = True
        if a.stopped:
            self._signal(a, signal.SIGCONT)
        self._signal(a, signal.SIGKILL)
        try:
            a.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass
        self.dead_agents.append(a)
        return a

    @staticmethod
    def _signal(a: _Agent, sig) -> None:
        try:
            a.proc.send_signal(sig)
        except ProcessLookupError:
            pass

    def _spawn_relay(self, k: int) -> None:
        from ..transport.zenoh_link import free_port, limit_runtime_threads

        adir = self.out / "agents"
        adir.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "ringleader.swarm.relay", "--swarm", self.swarm, "--id", str(k),
               "--mode", self.agent_mode, *self._net_flags]
        for c in self.routers or [self.observer_ep]:
            cmd += ["--connect", c]
        ep = ""
        if self.agent_mode != "client":
            ep = f"{self.scheme}/127.0.0.1:{free_port()}"
            cmd += ["--listen", ep]
        log = adir / f"relay{k}.log"
        with open(log, "wb") as fh:
            proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=fh,
                                    stderr=subprocess.STDOUT,
                                    env=die_with_parent(limit_runtime_threads()))
        self.relay_procs.append(_Agent(-k, 1, proc, ep, log, adir / f"relay{k}.json"))

    def reap_all(self, grace: float = 3.0) -> None:
        """Stop every process we started: SIGCONT (if stopped), SIGTERM, then SIGKILL."""
        for proc, _ in self.standby:  # end of file: a warm interpreter leaves by itself
            try:
                proc.stdin.close()
            except OSError:
                pass
        live = [a for a in list(self.agents.values()) + self.dead_agents + self.relay_procs
                if a.proc.poll() is None]
        live += [_Agent(0, 0, proc, "", log, log) for proc, log in self.standby
                 if proc.poll() is None]
        self.standby = []
        if self.router_set is not None:  # (after the robots: reaped below, last)
            live_routers = self.router_set
        else:
            live_routers = None
        for a in live:
            a.told_to_die = True
            self._signal(a, signal.SIGCONT)
            self._signal(a, signal.SIGTERM)
        deadline = time.time() + grace
        for a in live:
            try:
                a.proc.wait(timeout=max(0.05, deadline - time.time()))
            except subprocess.TimeoutExpired:
                self._signal(a, signal.SIGKILL)
                try:
                    a.proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    pass
        if live_routers is not None:
            live_routers.reap()

    def _check_children(self) -> None:
        for rid, a in list(self.agents.items()):
            rc = a.proc.poll()
            if rc is not None and not a.told_to_die:
                mission_over = self.mission_time() >= self.scn.run.t_end
                if rc != 0 or not mission_over:
                    t = self.mission_time()
                    when = f"at mission time {t:.2f}" if math.isfinite(t) else "before the start"
                    self.unexpected.append(
                        f"robot {rid} (incarnation {a.incarnation}) exited with status {rc} "
                        f"{when} without being told"
                        f"{_last_words(a.log)} (log: {a.log})")
                self.agents.pop(rid)
                self.dead_agents.append(a)

    # -- clock -----------------------------------------------------------------------------------
    def mission_time(self) -> float:
        return -math.inf if self.t0 is None else (time.time() - self.t0) * self.speed

    def _wall_of(self, t: float) -> float:
        return self.t0 + t / self.speed

    # -- observer ------------------------------------------------------------------------------
    def _reject(self, why: str) -> None:
        self.observer_rejects[why] = self.observer_rejects.get(why, 0) + 1

    def _observe(self) -> None:
        """Take in every state message and presence change heard since the last call. Nothing a
        peer sends can raise here or grow what is kept beyond the robots launched."""
        from ..transport import codec

        now_wall = time.time()
        t_now = self.mission_time()
        horizon = t_now + self.future_tol
        launched = self.launched
        skew = self._skew
        key_ids = self._key_ids
        unicycle, lookahead = self.unicycle, self.lookahead
        tail = _V2_TAIL.unpack_from
        for key, payload in self.link.drain_states_raw():
            sid = key_ids.get(key, -1)
            if sid == -1:  # a key not seen before (a rogue peer could send many: bounded)
                sid = codec.id_from_key(key)
                if len(key_ids) < 4096:
                    key_ids[key] = sid
            st = codec.decode(payload, sid if sid is not None else 0)
            if isinstance(st, codec.Reject):
                self._reject(st.value)
                continue
            incs = launched.get(st.id)
            if incs is None:
                self._reject("unknown_robot")  # not a robot of ours (a flood of ids: a count)
                continue
            if st.incarnation not in incs:
                self._reject("unknown_incarnation")
                continue
            t_true = st.t - skew.get(st.id, 0.0)
            if not (-self.future_tol <= t_true <= horizon):
                self._reject("stamp")  # ahead of the mission clock, or before its start
                continue
            status = st.status
            why = self.bounds.reject(st)
            if why is not None:
                if why == "state":
                    self._reject("implausible")
                    continue
                # Its own state is plausible, its copy of the leader is not (a robot dragged by
                # a bad peer, say): recorded where it is, its copy left out of the leader's
                # record (status joining: present, its copy not used, as build_trajectory reads
                # it).
                self._reject("implausible_leader")
                if status == codec.STATUS_ACTIVE:
                    status = codec.STATUS_JOINING
            row = (t_true, st.x, st.y, st.vx, st.vy, status, st.lx, st.ly, st.lvx, st.lvy,
                   st.incarnation, st.seq, now_wall)
            if unicycle:  # its heading and lookahead (decode checked them: finite, l > 0)
                if st.version != codec.VERSION_2:
                    self._reject("no_heading")  # a v1 message of a unicycle: no axle in it
                    continue
                th, la = tail(payload, codec.STATE_SIZE)
                if abs(la - lookahead) > 1e-9 * lookahead or not -4.0 <= th <= 4.0:
                    # not the lookahead it was launched with, or a heading outside the core's
                    # [-pi, pi]
                    self._reject("implausible")
                    continue
                row += (th, la)
            if not self.log.add(st.id, row):
                self._reject("stale")
                continue
            if st.wall > 0.0:
                self.latency.add(now_wall - st.wall)
        for rid, alive in self.link.drain_presence():
            if rid not in launched:
                continue  # a token of no robot of ours
            if len(self.presence_log) >= PRESENCE_MAX:
                self.presence_dropped += 1
                continue
            self.presence_log.append((t_now, rid, alive))

    def _send(self, target: str, msg: dict, times: int = 2) -> None:
        from ..transport import codec

        raw = codec.encode_control(msg)
        for _ in range(times):
            self.link.send_control(target, raw)

    # -- events ----------------------------------------------------------------------------------
    def _last_position(self, rid: int):
        r = self.log.last.get(rid)
        if r is not None and self.unicycle:  # the axle centre (U2): where it restarts
            return (r[1] - r[14] * math.cos(r[13]), r[2] - r[14] * math.sin(r[13]))
        if r is not None:
            return (r[1], r[2])
        spec = next((r for r in self.scn.robots if r.id == rid), None)
        return spec.position if spec else (0.0, 0.0)

    def _apply(self, ev) -> None:
        t = self.mission_time()
        self._entry = {"t": ev.t, "applied_at": t, "action": ev.action, "robot": ev.robot}
        if self._live_events.pop(id(ev), None) is not None:
            self._entry["source"] = "live"  # asked for on the live page
        dispatch(self, ev, t)
        self.event_log.append(self._entry)

    # one method per action (ringleader.events.EventHandler), at mission time t
    def on_kill(self, ev, t) -> None:
        self._kill(ev.robot, "kill")

    def on_freeze(self, ev, t) -> None:
        self._send(str(ev.robot), {"cmd": ev.action})

    on_unfreeze = on_freeze

    def on_stop(self, ev, t) -> None:
        a = self.agents.get(ev.robot)
        if a is not None:
            self._signal(a, signal.SIGSTOP)
            a.stopped = True

    def on_resume(self, ev, t) -> None:
        a = self.agents.get(ev.robot)
        if a is not None:
            self._signal(a, signal.SIGCONT)
            a.stopped = False

    def on_add(self, ev, t) -> None:
        self._spawn(ev.robot, position=ev.position, joining=True)
        self._entry["position"] = list(ev.position)

    def on_restart(self, ev, t) -> None:
        pos = ev.position if ev.position is not None else self._last_position(ev.robot)
        last = self.log.last.get(ev.robot)  # a unicycle restarts with the heading it last said
        heading = last[13] if self.unicycle and last is not None else None
        self._kill(ev.robot, "restart")
        self._spawn(ev.robot, position=pos, joining=True, heading=heading)
        self._entry["position"] = list(pos)
        if heading is not None:
            self._entry["heading"] = heading

    def on_partition(self, ev, t) -> None:
        self._entry["groups"] = [list(g) for g in ev.groups]
        self._entry["oneway"] = bool(ev.oneway)
        self._send("all", {"cmd": "partition", "groups": [list(g) for g in ev.groups],
                           "oneway": bool(ev.oneway)})

    def on_heal(self, ev, t) -> None:
        self._send("all", {"cmd": "heal"})

    def on_impair(self, ev, t) -> None:
        self.model.apply_impair(ev)
        for rid in list(self.agents):
            self._send(str(rid), {"cmd": "impair",
                                  "spec": self.model.config_for(rid, self.ids).to_dict()})

    # -- the live page (--live: ringleader.live) -----------------------------------------------
    def _live_step(self) -> None:
        """Take what the pages asked for (each made an event and added to the timeline, which
        the loop applies as it applies a scripted one) and hand the server a frame of what the
        observer holds, at most every LIVE_PERIOD_S."""
        for req, answer in self.live.take_requests():
            answer(*self._live_action(req))
        now = time.time()
        if now >= self._live_next:
            self._live_next = now + LIVE_PERIOD_S
            self.live.publish(self.live_feed.frame())

    def _live_action(self, req) -> tuple[bool, str]:
        from ..live.steer import Refused, steer

        t = self.mission_time()
        try:
            if not 0.0 <= t < self.scn.run.t_end:
                raise Refused("the mission is not running")
            ev = steer(self.live_checker, self.timeline, req, t, alive=sorted(self.agents),
                       ids=self.ids, launched=set(self.launched))
        except Refused as e:
            self.live_refused.append({"t": t if t > -math.inf else None,
                                      "action": str(req.get("action"))[:20],
                                      "robot": req.get("robot") if isinstance(
                                          req.get("robot"), int) else None,
                                      "message": str(e)})
            return False, str(e)
        self._live_events[id(ev)] = ev
        return True, f"{ev.action} at t = {ev.t:.2f}"

    # -- progress ------------------------------------------------------------------------------
    def _progress_line(self) -> str:
        from ..report.metrics import formation_shape

        t = self.mission_time()
        pos, ids, st = [], [], []
        last = self.log.last
        for rid, r in last.items():
            if rid in self.agents and t - r[0] < 1.0:
                ids.append(rid)
                pos.append((r[1], r[2]))
                st.append(r[5])
        err = "-"
        if len(ids) >= 2:
            lead = [last[i][6:8] for i in ids]
            c = np.mean(np.array(lead), axis=0)
            allids = np.array([0] + ids)
            allpos = np.vstack([c, np.array(pos)])
            status = np.array([0] + [min(s, 1) for s in st], dtype=np.int8)
            sh = formation_shape(allids, allpos, status, True)
            e = max(sh.side_spread, sh.radius_spread)
            err = f"{e:.1%}" if e == e else "-"
        return (f"[swarm] t = {max(t, 0.0):7.2f} / {self.scn.run.t_end:g}  robots alive "
                f"{len(self.agents)}  messages seen {sum(self.log.count.values())}"
                f"  formation error {err}")

    # -- the run ---------------------------------------------------------------------------------
    def run(self) -> int:
        """Start the robots, run the mission, stop every process. A signal handler setting
        ``stop_signal`` ends the mission early: ``time_reached`` says where (None: before the
        start)."""
        from ..transport.zenoh_link import LinkConfig, SessionError, SwarmLink, free_port

        self.out.mkdir(parents=True, exist_ok=True)
        port = self.port or free_port()
        self.observer_ep = f"{self.scheme}/127.0.0.1:{port}"
        if self.router_set is not None:
            try:
                self.router_set.start_all()  # returns once every router accepts connections
            except RuntimeError as e:
                self.router_set.reap()
                print(f"ringleader swarm: {e}", file=sys.stderr, flush=True)
                raise SystemExit(1) from None
        try:
            self.link = SwarmLink(self.swarm, None,
                                  LinkConfig(listen=[self.observer_ep],
                                             connect=list(self.routers), lease_ms=self.lease_ms,
                                             security=self.secure, user_config=self.zenoh_config))
        except SessionError:  # (the observer's port in use: no robot started yet)
            if self.router_set is not None:
                self.router_set.reap()
            raise
        try:
            for k in range(self._first_relay, self.relays + 1):
                self._spawn_relay(k)
            # Start the robots a batch at a time (a few Python interpreters starting at once
            # already fill two cores; a herd of 64 would starve everyone, links included).
            want = {r.id for r in self.scn.robots}
            seen: set = set()
            pending = [r.id for r in self.scn.robots]
            deadline = time.time() + 30.0 + 0.5 * len(want)
            while seen != want:
                if self.stop_signal is not None:  # SIGINT / SIGTERM before the start
                    raise _Stop()
                while pending and len(set(self.agents) - seen) < SPAWN_BATCH:
                    self._spawn(pending.pop(0))
                for rid, alive in self.link.drain_presence():
                    (seen.add if alive else seen.discard)(rid)
                if self.live is not None:
                    self._live_step()
                self._check_children()
                if self.unexpected:
                    raise _Stop()
                if time.time() > deadline:
                    self.unexpected.append(f"robots {sorted(want - seen)} did not come up in time")
                    raise _Stop()
                time.sleep(0.01)
            self._fill_standby(self._events_to_come())
            # Let the gossip mesh connect every pair before the first tick (~2 s for 64 robots).
            self.t0 = time.time() + 1.0 + 0.03 * len(want)
            self._send("all", {"cmd": "start", "t0": self.t0}, times=3)
            if self.progress:
                print(f"[swarm] {len(want)} robot processes up (swarm '{self.swarm}'), "
                      f"speed x{self.speed:g}; writing to {self.out}", flush=True)
            t_end = self.scn.run.t_end
            last_progress = 0.0
            started: set = set()
            while True:
                t = self.mission_time()
                if t < 0.5 and started != want:  # repeat start until every robot publishes
                    started = set(self.log.count)
                    if t > 0.05:
                        self._send("all", {"cmd": "start", "t0": self.t0}, times=1)
                while self.router_events and t >= self.router_events[0].t:
                    rev = self.router_events.pop(0)  # --router-kill / --router-restart
                    self.router_set.apply(rev)
                    self.event_log.append({"t": rev.t, "applied_at": self.mission_time(),
                                           "action": rev.action, "robot": rev.router})
                while (ev := self.timeline.pop_due(t)) is not None:
                    self._apply(ev)
                    if ev.action in ("add", "restart"):
                        self._fill_standby(self.timeline.count("add", "restart"))
                self._observe()
                if self.live is not None:
                    self._live_step()
                self._check_children()
                if self.unexpected:
                    raise _Stop()
                if self.progress and time.time() - last_progress >= 1.0:
                    last_progress = time.time()
                    print(self._progress_line(), flush=True)
                if t >= t_end:
                    break
                if self.stop_signal is not None:  # SIGINT / SIGTERM: stop, keep what was heard
                    self.time_reached = t
                    raise _Stop()
                nxt_t = self.timeline.next_t()
                nxt = self._wall_of(nxt_t if nxt_t is not None else t_end)
                time.sleep(max(0.0, min(0.02, nxt - time.time())))
            # The agents leave by themselves at t_end; collect their last words.
            deadline = time.time() + 10.0
            while any(a.proc.poll() is None for a in self.agents.values()):
                self._observe()
                if time.time() > deadline or self.stop_signal is not None:
                    break
                time.sleep(0.02)
            self._observe()
            for a in list(self.agents.values()):
                rc = a.proc.poll()
                if rc not in (0, None):
                    self.unexpected.append(f"robot {a.rid} exited with status {rc} (log: {a.log})")
        except _Stop:
            pass
        finally:
            self.reap_all()
            self.link.close()
        return 1 if self.unexpected else 0


# -- results ----------------------------------------------------------------------------------

def build_trajectory(orc: Orchestrator, t_end: Optional[float] = None):
    """Trajectory rows (and the leader copies' spread) from what the observer kept: the rule of
    report.trajectory.build_trajectory, shared with simulate's network mode, computed in arrays
    (report.trajectory.trajectory_from_messages: the same numbers, a fraction of the memory and time).

    A unicycle mission (simulate's network mode records the same): the trajectory shows the
    axle centres with ``pose`` (theta, v, omega), from each message v2's look-ahead state,
    heading and lookahead (report.trajectory.unicycle_rows); ``orc.controlled_traj`` is the
    trajectory of the look-ahead points, the ones the law and the safety filter act on, which
    min_pair_distance and min_clearance measure (as simulate's do)."""
    from ..report.trajectory import pose_rows, trajectory_from_messages, unicycle_rows

    scn, net = orc.scn, orc.net

    def build(records):
        return trajectory_from_messages(records, orc.presence_log,
                                        sample=max(scn.run.sample, net.control_period),
                                        t_end=scn.run.t_end if t_end is None else t_end,
                                        silent_timeout=net.silent_timeout,
                                        has_leader=scn.leader is not None)

    records = orc.log.records()
    if not getattr(orc, "unicycle", False):
        return build(records)
    poses = {}
    for rid in records:  # one robot's rows at a time (read from its file)
        poses[rid] = unicycle_rows(_in_time_order(records[rid]))[1]
    traj, spread = build(_Mapped(records, lambda a: unicycle_rows(_in_time_order(a))[0]))
    orc.controlled_traj, _ = build(_Mapped(records, lambda a: a[:, :ROW_WIDTH]))
    return dataclasses.replace(traj, pose=pose_rows(traj, poses)), spread


def _in_time_order(a: np.ndarray) -> np.ndarray:
    """A robot's rows sorted by stamp, ties in arrival order (trajectory_from_messages' order,
    so that pose_rows picks the pose of the row the trajectory shows)."""
    return a[np.argsort(a[:, 0], kind="stable")]


class _Mapped(Mapping):
    """robot id -> fn(its rows), computed when asked (the rows read from disk one robot at a
    time, as _RobotFiles does)."""

    def __init__(self, records: Mapping, fn) -> None:
        self._records, self._fn = records, fn

    def __getitem__(self, rid: int):
        return self._fn(self._records[rid])

    def __iter__(self):
        return iter(self._records)

    def __len__(self) -> int:
        return len(self._records)


def _pct(xs, q):
    """The q-th percentile of the finite numbers in xs (None, NaN and inf left out), or None."""
    xs = [float(x) for x in xs if isinstance(x, (int, float)) and not isinstance(x, bool)
          and math.isfinite(x)]
    return float(np.percentile(xs, q)) if xs else None


#: The machine kept up if at most this share of the robots' ticks ran more than a control period
#: late (pooled over every robot): otherwise the run is not the mission the scenario describes.
LATE_TICKS_MAX = 0.01


def network_report(orc: Orchestrator, traj, spread, series=None) -> dict:
    """network.json's contents. ``series``: the formation error series of ``traj``
    (formation_error_series), if the caller has it."""
    from ..report.metrics import formation_verdict

    stats = []
    for f in sorted((orc.out / "agents").glob("robot*.json")):
        try:
            stats.append(json.loads(f.read_text()))
        except (OSError, ValueError):
            pass
    links: dict = {}
    for s in stats:
        for k, v in s.get("receive_path", {}).items():
            d = links.setdefault(k, {})
            for kk, vv in v.items():
                if isinstance(vv, (int, float)):
                    d[kk] = d.get(kk, 0) + vv
    for s in stats:  # per link, the states the receiver's peer table accepted of the sender
        for j, p in s.get("peers", {}).get("peers", {}).items():  # (the live page's numerator)
            if isinstance(p, dict) and type(p.get("accepted")) is int:
                d = links.setdefault(f"{j}->{s['id']}", {})
                d["accepted"] = d.get("accepted", 0) + p["accepted"]
    sent = {}
    for s in stats:
        sent[str(s["id"])] = sent.get(str(s["id"]), 0) + int(s.get("sent", 0))
    rejected: dict = {}
    for s in stats:
        for k, v in s.get("peers", {}).get("rejected", {}).items():
            rejected[k] = rejected.get(k, 0) + v
    offered = sum(v.get("offered", 0) for v in links.values())
    delivered = sum(v.get("delivered", 0) for v in links.values())
    faults = []
    evs = orc.event_log
    series = None
    for i, e in enumerate(evs):
        if e["action"] not in ("kill", "stop", "restart", "partition", "freeze", "add"):
            continue
        t_ev = e["applied_at"]
        t_next = evs[i + 1]["t"] if i + 1 < len(evs) else math.inf
        notice = []
        for s in stats:
            skew = orc.net.skew_of(s["id"])
            for f in s.get("forgotten", []):
                if e["robot"] and f["peer"] != e["robot"]:
                    continue
                tf = f["t"] - skew
                if tf >= t_ev - 1e-9:
                    notice.append(tf - t_ev)
                    break
        if series is None:
            from ..report.metrics import formation_error_series

            series = formation_error_series(traj, orc.scn.leader is not None)
        v = formation_verdict(*series, since=e["t"], until=t_next)  # docs/metrics.md
        faults.append({**e, "noticed_after_s": {"min": min(notice) if notice else None,
                                                  "max": max(notice) if notice else None,
                                                  "robots": len(notice)},
                       "reformed": v.formed, "reformed_steady_error": v.steady_error,
                       "reformed_after_s": (v.at - e["t"]) if v.at is not None else None})
    sp = [s for _, s in spread]
    ticks = sum(int(s.get("ticks") or 0) for s in stats)
    late = sum(int(s.get("late_ticks") or 0) for s in stats)
    return {
        "ticks": ticks,
        "late_ticks": late,
        "late_tick_share": (late / ticks) if ticks else None,
        "kept_up": (late <= LATE_TICKS_MAX * ticks) if ticks else None,
        "swarm": orc.swarm,
        "speed": orc.speed,
        "control_period_s": orc.net.control_period,
        "silent_timeout_s": orc.net.silent_timeout,
        "processes_spawned": orc.spawned,
        "unexpected_deaths": orc.unexpected,
        "messages_observed": {str(k): v for k, v in sorted(orc.log.count.items())},
        "observer_rejected": dict(sorted(orc.observer_rejects.items())),
        "observer_kept": {"rows": orc.log.written, "late": orc.log.late,
                          "presence_dropped": orc.presence_dropped},
        "observer_bounds": {"x": [orc.bounds.xmin, orc.bounds.xmax],
                            "y": [orc.bounds.ymin, orc.bounds.ymax], "speed": orc.bounds.vmax},
        "observer_latency_wall_s": {"p50": orc.latency.percentile(50),
                                    "p99": orc.latency.percentile(99),
                                    "out_of_range": orc.latency.out_of_range},
        "sent": sent,
        "offered": offered,
        "delivered": delivered,
        "delivery_ratio": (delivered / offered) if offered else None,
        "rejected": rejected,
        "links": dict(sorted(links.items())),
        "state_age_s": {"p50": _pct([s.get("age_p50") for s in stats], 50),
                        "p99": _pct([s.get("age_p99") for s in stats], 99)},
        "tick_lateness_s": {"p50": _pct([s.get("tick_lateness_p50_s") for s in stats], 50),
                            "p99": _pct([s.get("tick_lateness_p99_s") for s in stats], 99)},
        "leader_copy_spread": {"max": max(sp) if sp else None, "p99": _pct(sp, 99),
                               "final": sp[-1] if sp else None},
        "faults": faults,
        "events": orc.event_log,
        "live_refused": orc.live_refused,
        **({"live_links": orc.live_feed.links.summary()} if orc.live_feed is not None else {}),
        "agents": [{"id": s["id"], "incarnation": s["incarnation"], "sent": s.get("sent"),
                    "ticks": s.get("ticks"), "hangs": s.get("hangs"),
                    "age_p99": s.get("age_p99"),
                    # its control ticks with the safety filter's flags (runtime.py); summed by
                    # _swarm_result into metrics.json's safety keys (docs/metrics.md)
                    "safety": _safety_of(s)} for s in stats],
    }


def _safety_of(s: dict) -> Optional[dict]:
    """An agent's safety counts from its statistics file, or None if it has none well formed
    (an older agent; a file edited by hand): {"active": ticks, "infeasible": ticks}."""
    c = s.get("safety")
    if not isinstance(c, dict):
        return None
    a, i = c.get("active"), c.get("infeasible")
    if type(a) is not int or type(i) is not int or a < 0 or i < 0:
        return None
    return {"active": a, "infeasible": i}


def main(argv: Optional[Sequence[str]] = None) -> int:
    from .agent import add_impairment_flags

    p = OneLineParser(prog="ringleader swarm",
                                description="one process per robot over Zenoh, faults injected")
    p.add_argument("scenario")
    p.add_argument("--out", help="output folder (default out/<name>-swarm/)")
    p.add_argument("--speed", type=float, default=1.0, help="mission time / wall time")
    p.add_argument("--router", action="append", default=None,
                   help="connect everything through this Zenoh router endpoint (repeatable: "
                   "every process connects to all of them)")
    p.add_argument("--relays", type=int, default=0,
                   help="start this many relays (ringleader relay) and have the robots take "
                   "each other's states from their batches: far fewer messages than the mesh")
    p.add_argument("--routers", type=int, default=0,
                   help="start K routers on 127.0.0.1 (each connected to the others; with "
                   "--router-relay router k is relay k) and connect everything through them")
    p.add_argument("--router-kill", action="append", default=[], metavar="T:K",
                   help="SIGKILL router K (of --routers) at mission time T (repeatable)")
    p.add_argument("--router-restart", action="append", default=[], metavar="T:K",
                   help="start router K again (the same port) at mission time T (repeatable)")
    p.add_argument("--router-relay", action="store_true",
                   help="the --router is relay 1 itself (ringleader router --relay 1): start "
                   "relays 2..K only")
    p.add_argument("--agent-mode", choices=["peer", "client"], default="peer",
                   help="Zenoh mode of the robots: peer (a mesh, the default) or client (all "
                   "traffic through --router: fewer links, the router a single point of failure "
                   "for the network)")
    p.add_argument("--robot-nice", type=int, default=ROBOT_NICE,
                   help=f"niceness added to each robot process (default {ROBOT_NICE}): the robots "
                   "tick together, and the shared processes (this observer, relays, a router) "
                   "must not starve while they do; 0 to turn off")
    p.add_argument("--catch-up", choices=["in-step", "free"], default=None,
                   help="how a robot behind its schedule runs its missed ticks (ringleader agent "
                   "--catch-up; default in-step)")
    p.add_argument("--swarm-name", help="key-expression prefix ringleader/NAME (default: unique)")
    p.add_argument("--port", type=int, help="the orchestrator's Zenoh listen port on 127.0.0.1 "
                   "(default: a free one); other processes may connect to it")
    p.add_argument("--live", metavar="[HOST:]PORT",
                   help="serve a page that shows the run as it goes and steers it (HOST "
                   "default 127.0.0.1; docs/live.md)")
    p.add_argument("--foxglove", metavar="[HOST:]PORT",
                   help="serve the run to Foxglove through its WebSocket protocol (needs the "
                   "foxglove-sdk package; docs/live.md)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-gif", action="store_true")
    p.add_argument("--png", action="store_true",
                   help="also write plot.png, the same figure as plot.svg through matplotlib")
    add_impairment_flags(p)
    from .keys import add_security_flags

    add_security_flags(p)
    args = p.parse_args(argv)
    return run_swarm(args)


def _flags_from(args) -> list[str]:
    out = []
    for name in ("loss", "latency", "jitter", "duplicate", "reorder", "burst"):
        v = getattr(args, name, None)
        if v is not None:
            out += [f"--{name}", str(v)]
    if getattr(args, "seed", None) is not None:
        out += ["--seed", str(args.seed)]
    if getattr(args, "catch_up", None) is not None:
        out += ["--catch-up", args.catch_up]
    return out


def run_swarm(args, *, summary: bool = True) -> int:
    from .agent import impairment_overrides
    from ..scenario import load_scenario

    try:
        scn = load_scenario(args.scenario)
        from .agent import MAX_SPEED, MIN_SPEED

        if not (MIN_SPEED <= args.speed <= MAX_SPEED):  # (what each robot accepts)
            raise ValueError(f"--speed: must be {MIN_SPEED:g}..{MAX_SPEED:g}, got {args.speed!r}")
        name = getattr(args, "swarm_name", None)
        if name is not None and not re.fullmatch(r"[A-Za-z0-9_-]{1,64}", name):
            raise ValueError("--swarm-name: letters, digits, _ and - only (1-64)")
        if not 0 <= getattr(args, "robot_nice", ROBOT_NICE) <= 19:
            raise ValueError("--robot-nice: must be 0..19")
        spawn = getattr(args, "routers", 0) or 0
        if spawn and args.router:
            raise ValueError("--routers: starts its own routers; not with --router")
        if not 0 <= spawn <= 16:
            raise ValueError("--routers: 0..16")
        from .routers import parse_router_events

        router_events = parse_router_events(getattr(args, "router_kill", []),
                                            getattr(args, "router_restart", []), spawn)
        if getattr(args, "router_relay", False) and not ((args.router or spawn) and args.relays):
            raise ValueError("--router-relay: needs --router and --relays K >= 1")
        if getattr(args, "agent_mode", "peer") == "client" and not (args.router or spawn):
            raise ValueError("--agent-mode client: needs --router or --routers (clients talk to "
                             "a router only)")
        if getattr(args, "live", None):
            from ..live.server import parse_listen

            parse_listen(args.live)
        if getattr(args, "foxglove", None):
            from ..live.server import parse_listen

            parse_listen(args.foxglove, "--foxglove")
        cli, seed = impairment_overrides(args)
        from .keys import check_swarm_security

        secure = check_swarm_security(args, scn)  # (None without --secure)
        out = Path(args.out) if args.out else Path("out") / f"{scn.name}-swarm"
        from ..report.output import clear_outputs

        # The folder never mixes two runs' files: what an earlier run wrote goes first.
        clear_outputs(out, SWARM_FILES, folders=("agents",))
        orc = Orchestrator(scn, out=out, speed=args.speed, cli_spec=cli, seed=seed,
                           flags=_flags_from(args), router=args.router, progress=not args.quiet,
                           gif=not args.no_gif, png=getattr(args, "png", False),
                           swarm_name=getattr(args, "swarm_name", None),
                           port=getattr(args, "port", None),
                           agent_mode=getattr(args, "agent_mode", "peer"),
                           relays=getattr(args, "relays", 0) or 0,
                           robot_nice=getattr(args, "robot_nice", ROBOT_NICE),
                           router_relay=getattr(args, "router_relay", False), secure=secure,
                           zenoh_config=getattr(args, "zenoh_config", None),
                           spawn_routers=spawn, router_events=router_events)
    except (ScenarioError, ValueError) as e:
        print(f"ringleader: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    live = None
    try:
        if getattr(args, "live", None):
            from ..live import attach

            try:
                live = attach(orc, args.live)
            except ValueError as e:
                print(f"ringleader: {e}", file=sys.stderr)
                return EXIT_BAD_INPUT
            except OSError as e:  # (live.server.ListenError: the port in use)
                print(f"ringleader: {e}", file=sys.stderr)
                return 1
            print(f"[swarm] live page: {live.url}", flush=True)
        if getattr(args, "foxglove", None):
            from ..live import attach_foxglove

            try:
                fox = attach_foxglove(orc, args.foxglove)
            except ValueError as e:
                print(f"ringleader: {e}", file=sys.stderr)
                return EXIT_BAD_INPUT
            except OSError as e:  # (live.server.ListenError: the port in use)
                print(f"ringleader: {e}", file=sys.stderr)
                return 1
            print(f"[swarm] Foxglove: {fox.url} (open connection, Foxglove WebSocket)",
                  flush=True)
        return _run_and_write(orc, scn, out, summary)
    finally:
        if orc.live is not None:
            orc.live.stop()
        elif live is not None:
            live.stop()
        orc.log.close()


SWARM_FILES = ("trajectory.csv", "metrics.json", "plot.svg", "plot.png", "network.json",
               "swarm.gif",
               "run.mcap", "live-scenario.toml")


def _run_and_write(orc: "Orchestrator", scn, out: Path, summary: bool) -> int:
    """Run the mission and write its files. SIGINT or SIGTERM stops the mission: every process
    is reaped and what the observer heard up to then is written (metrics.json ``interrupted``,
    ``time_reached``), exit 130 / 143; a second signal while writing stops at once (the files
    written so far are whole: each is written atomically)."""
    from ..report.metrics import formation_error_series
    from ..report.output import atomic_path, finite_json, write_json, write_results
    from ..transport.zenoh_link import SessionError

    def on_signal(signum, frame):
        if orc.stop_signal is None:
            orc.stop_signal = signum
            return
        raise KeyboardInterrupt()

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    wall0 = time.time()
    try:
        try:
            rc = orc.run()
        except SessionError as e:  # the observer's session refused (--port in use)
            orc.reap_all()
            print(f"ringleader swarm: {e}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:  # a second signal before the processes were reaped
            orc.reap_all()
            print("ringleader swarm: interrupted; every robot process was stopped, nothing "
                  "written", file=sys.stderr)
            return 128 + int(orc.stop_signal or signal.SIGINT)
        interrupted = orc.stop_signal is not None
        status = 128 + int(orc.stop_signal) if interrupted else rc
        if interrupted:
            print("ringleader swarm: interrupted at mission time "
                  + (f"{max(0.0, orc.time_reached):.2f}" if orc.time_reached is not None
                     else "- (before the start)")
                  + "; every robot process was stopped; writing what was recorded",
                  file=sys.stderr)
        for msg in orc.unexpected:
            print(f"ringleader swarm: {msg}", file=sys.stderr)
        reached = None
        if interrupted:
            reached = max(0.0, orc.time_reached) if orc.time_reached is not None else -1.0
        traj, spread = (build_trajectory(orc, t_end=reached) if reached is None or reached >= 0
                        else (None, []))
        nulled: dict = {}
        if traj is None or traj.n_samples == 0:  # network.json still says what was heard
            empty = traj if traj is not None else _empty_trajectory()
            net, nulled["network.json"] = finite_json(network_report(orc, empty, spread))
            net["nonfinite_nulled"] = nulled
            write_json(out / "network.json", net)
            write_json(out / "metrics.json", {
                "scenario": scn.name, "interrupted": interrupted, "n_samples": 0,
                "time_reached": reached if reached is not None and reached >= 0 else None,
                "mission_t_end": scn.run.t_end,
                "verdict": "verdict: " + ("INTERRUPTED before anything was recorded"
                                          if interrupted else "no usable state message")})
            print("ringleader swarm: no usable state message was observed (network.json: "
                  f"observer_rejected {net['observer_rejected']})", file=sys.stderr)
            return status if interrupted else 1
        series = formation_error_series(traj, scn.leader is not None)
        net, nulled["network.json"] = finite_json(network_report(orc, traj, spread, series))
        net["nonfinite_nulled"] = nulled  # values written as null because they were not finite
        res = _swarm_result(scn, traj, orc, interrupted, net)
        m = write_results(res, out, plot=True, png=orc.png, nulled=nulled, series=series)
        write_json(out / "network.json", net)
        if orc.gif:
            with atomic_path(out / "swarm.gif") as tmp:
                write_gif(traj, scn, tmp, events=orc.event_log)
        if summary:
            print(_summary(scn, m, net, out, time.time() - wall0, orc))
        for w in m["warnings"]:
            print(f"ringleader swarm: warning: {w}", file=sys.stderr)
        return status
    except KeyboardInterrupt:  # a second signal while writing: stop now
        print("ringleader swarm: interrupted again while writing; the files written are whole, "
              "the others are missing", file=sys.stderr)
        return 128 + int(orc.stop_signal or signal.SIGINT)
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def keep_up_verdict(net: dict, speed: float) -> tuple[list, list]:
    """(warnings, verdict clauses) on whether the machine kept up, from network.json's
    ``kept_up`` and ``late_tick_share`` (:func:`network_report`; LATE_TICKS_MAX)."""
    kept_up = net.get("kept_up")
    if kept_up is False:
        share = net["late_tick_share"]
        return ([f"the machine could not keep up: {100 * share:.3g} % of the robots' ticks ran "
                 f"more than a control period late (at --speed {speed:g}; at most "
                 f"{100 * LATE_TICKS_MAX:g} % is keeping up): the run is not the mission the "
                 "scenario describes"], ["the machine could NOT keep up"])
    if kept_up:
        return [], ["the machine kept up"]
    return [], []


def _empty_trajectory():
    from ..results import Trajectory

    z = np.zeros(0)
    return Trajectory(t=z, ids=np.zeros(0, np.int64), pos=np.zeros((0, 2)),
                      vel=np.zeros((0, 2)), status=np.zeros(0, np.int8))


def _swarm_result(scn, traj, orc: Orchestrator, interrupted: bool, net: dict):
    """The run as a SimResult (results.py, ``runtime`` "swarm"): what report.output writes."""
    from ..report.trajectory import sampled_stats
    from ..results import SimResult
    from ..sim.runtime import safety_totals

    warnings, clauses = keep_up_verdict(net, orc.speed)
    ctl = getattr(orc, "controlled_traj", None)  # unicycles: the look-ahead points
    stats = sampled_stats(traj if ctl is None else ctl, scn)
    # the safety filter's counts, summed over the agents' statistics files (network.json's
    # agents: every incarnation that wrote one; a robot SIGKILLed writes none, docs/metrics.md)
    stats.update(safety_totals(a for a in net.get("agents", []) if isinstance(a, dict)))
    return SimResult(scenario=scn, traj=traj, stats=stats,
                     dt=orc.net.control_period, t_end=float(traj.times()[-1]),
                     events=list(orc.event_log), interrupted=interrupted, runtime="swarm",
                     network=net, warnings=warnings, verdict_extra=clauses)


def _summary(scn, m, net, out: Path, wall: float, orc: Orchestrator) -> str:
    sides = m.get("final_sides") or []
    lines = [
        f"{scn.name}: {orc.spawned} robot processes over Zenoh, mission t = 0 .. "
        f"{m['time_reached']:g}" + (f" (of {scn.run.t_end:g}: interrupted)" if m["interrupted"]
                                     else "") + f" at x{orc.speed:g} in {wall:.1f} s wall",
        f"  robots at the end: {m['final_robot_ids']} (active {m['final_active_ids']})",
        "  final sides: " + ", ".join(f"{s:.3f}" for s in sides)
        + (f"  (spread {m['final_side_spread']:.1%})" if m.get("final_side_spread") is not None else ""),
    ]
    if m.get("min_clearance"):
        lines.append("  least clearance to each obstacle: "
                     + ", ".join(f"{c:.3f}" for c in m["min_clearance"])
                     + ("  (COLLIDED)" if m.get("collided") else "  (never touched)"))
    dr = net.get("delivery_ratio")
    lines.append(f"  delivery after impairments: {dr:.1%}" if dr is not None else "  delivery: -")
    age = net["state_age_s"]
    if age["p50"] is not None:
        lines.append(f"  age of neighbour states used: p50 {age['p50']:.3f}, p99 {age['p99']:.3f} "
                     "(mission s)")
    ls = net["leader_copy_spread"]
    if ls["max"] is not None:
        lines.append(f"  leader copies apart by at most {ls['max']:.4f} (p99 {ls['p99']:.4f})")
    for f in net["faults"]:
        na = f["noticed_after_s"]
        ra = f["reformed_after_s"]
        noticed = ("" if f["action"] in ("add", "freeze") else "noticed after "
                   + (f"{na['max']:.3f} s, " if na["max"] is not None else "-, "))
        lines.append(f"  {f['action']} robot {f['robot']} at t = {f['t']:g}: {noticed}re-formed "
                     "after " + (f"{ra:.1f} s" if ra is not None else
                                 "- (not before the next event or the end)"))
    if net.get("late_tick_share") is not None:
        lines.append(f"  ticks more than a control period late: {net['late_tick_share']:.2%}")
    if orc.unexpected:
        lines.append(f"  UNEXPECTED: {len(orc.unexpected)} robot process(es) died")
    lines.append(f"  wrote {out}/trajectory.csv, plot.svg, "
                 + ("plot.png, " if orc.png else "") + "metrics.json, network.json, run.mcap"
                 + (", swarm.gif" if orc.gif else ""))
    lines.append(m["verdict"])
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
