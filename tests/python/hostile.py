"""A hostile peer for a running ringleader swarm: a separate process with its own Zenoh session that
publishes, per mode, what a faulty or hostile peer could send (issue 9, item 6; docs/protocol.md
gives the keys and the state message v1). Used by tests/python/test_hostile.py and
benchmarks/bench_flood.py; not part of the package.

    python tests/python/hostile.py --swarm NAME --connect tcp/127.0.0.1:PORT \\
        --mode MODE[,MODE...] [--duration S] [--start-t T] [--stop-t T] [--victim 3]
        [--ids 5,6,8] [--linger S] [--report FILE] [--mark FILE]
        [--secure DIR [--identity robot-2]]
    (or, from tests/python: python -m hostile ...)

--secure DIR: against a secure swarm (ringleader swarm --secure DIR), as a holder of one of its
certificates (--identity, default robot-2: a robot whose key was stolen): mutual TLS with
DIR/IDENTITY.pem, every --connect a tls/ endpoint, the swarm's own access control in its session
(docs/security.md). It then watches the robots by one subscription per robot of DIR's roster
(state/<id>, as the robots subscribe: the access control allows a robot no state/*). What it
puts is what that identity may not (another robot's key, control) or may (its own key): the
swarm's routers and robots decide what is heard, and the robots' counters show it.

Modes (several may run at once, comma-separated):

  absurd-leader      peers with unused ids (--ids, first two) whose own state is plausible but
                     whose leader copy is absurd and finite: 1e300 (the first id), 1e6 with a
                     stamp 1e6 s ahead (the second)
  forge-incarnation  the victim's own messages (--victim), echoed with incarnation 0xFFFFFFFF
  forge-seq          the victim's own messages echoed with its real incarnation and sequence
                     numbers from 0xFFFFFFFF - 500 up to 0xFFFFFFFF (then repeated)
  garbage            random bytes, truncated, oversized (113 bytes .. 1 MiB) and NaN payloads,
                     bad headers, spoofed ids, on the robots' keys and on state keys naming no
                     robot; garbage relay batches; liveliness tokens on keys naming no robot
  flood-ids          valid-looking states from thousands of distinct ids (--flood-ids, from
                     --flood-first), --flood-rate messages per wall second
  fast               a valid-looking peer (the ids' third) at --fast-factor (100) times the
                     control rate
  drag               a peer (the ids' first, or second with absurd-leader) whose leader copy is
                     always the swarm's current copy (from the robots' own messages) plus
                     --drag-offset, stamped at the same tick, trying to drag the leader
  watch              nothing: only watch the swarm (a baseline for the benchmarks)
  control            malformed control payloads on ctl/all and ctl/<id>, and start commands
                     with t0 = 1e300, -1e300, 1e20 (it does not forge well-formed freeze, leave,
                     impair or partition commands: that is issue 10, authentication)

The fake peers of absurd-leader, drag and fast carry charge 0 and sit well outside the formation:
they push nobody, so only their leader copy or their rate is hostile; the flood's ids carry the
robots' charge at positions among them (hostile if a robot took them in).

Timing: mission time is learned from the robots' own messages (their stamp t and their wall
clock at send give t0 and the speed), so --start-t/--stop-t are mission seconds. --duration is
wall seconds from the start of the attack. The modes that need the swarm's messages (forge-*,
drag, fast, absurd-leader) wait for them; garbage, control and flood-ids begin at once (before
the mission starts, if the attacker is up before the start command).

At exit it prints one JSON object (and writes it to --report): messages sent per mode, the
mission time the attack began (null: before any robot published, so before the mission
started), of the first and last attack message while the mission time was known, the learned speed and period, and the last
state each honest robot was seen to publish while active (its position and leader copy), taken
until --linger wall seconds after the attack or until every robot said 'leaving'.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import struct
import sys
import time
from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

__all__ = ["MODES", "FORGED_INCARNATION", "MissionClock", "Attack", "main"]

MODES = ("absurd-leader", "forge-incarnation", "forge-seq", "garbage", "flood-ids", "fast", "drag",
         "control", "watch")
FORGED_INCARNATION = 0xFFFFFFFF
FORGED_SEQ_TOP = 0xFFFFFFFF
FORGED_SEQ_FROM = 0xFFFF0000  # an honest robot never gets near (at 50 Hz: 2.7 years)
FORGED_SEQ_START = 0xFFFFFFFF - 500  # forge-seq's first: at the top after 10 s at 50 Hz
MAX_U32 = 0xFFFFFFFF
NEEDS_SWARM = frozenset({"absurd-leader", "forge-incarnation", "forge-seq", "fast", "drag"})


@dataclass
class MissionClock:
    """The swarm's mission clock, learned from the robots' messages: a robot stamps t = (wall -
    t0) x speed + skew, and its wall clock at send is in the message, so two messages of one robot
    a while apart give the speed, and any message the current mission time."""

    speed: Optional[float] = None      # given (--speed) or learned
    period: Optional[float] = None     # control period, mission s (given or learned)
    _first: dict = field(default_factory=dict)   # id -> (t, wall, seq)
    _last: Optional[tuple] = None                # (t, wall) of the newest message
    _given_speed: bool = False

    def see(self, sid: int, t: float, wall: float, seq: int) -> None:
        if not (math.isfinite(t) and math.isfinite(wall) and wall > 0.0):
            return
        f = self._first.get(sid)
        if f is None:
            self._first[sid] = (t, wall, seq)
        else:
            dw, dt, ds = wall - f[1], t - f[0], seq - f[2]
            if dw > 0.5 and dt > 0.0 and not self._given_speed:
                self.speed = dt / dw
            if self.period is None and ds > 10 and dt > 0.0:
                self.period = dt / ds
        if self._last is None or wall > self._last[1]:
            self._last = (t, wall)

    def known(self) -> bool:
        return self._last is not None and self.speed is not None

    def now(self) -> Optional[float]:
        """Mission time now, or None before it is known."""
        if not self.known():
            return None
        t, w = self._last
        return t + (time.time() - w) * self.speed

    def control_rate(self) -> float:
        """Control ticks per wall second (50 Hz x speed by default)."""
        return (self.speed or 1.0) / (self.period or 0.02)


@dataclass
class Seen:
    """The last state a robot was seen to publish while active, and whether it said leaving."""

    msg: object = None
    leaving: bool = False
    messages: int = 0


class Attack:
    """One attacker: a Zenoh session on the swarm's keys, the modes, their counters."""

    def __init__(self, swarm: str, connect: Sequence[str], modes: Sequence[str], *,
                 victim: int = 3, ids: Sequence[int] = (5, 6, 8), seed: int = 7,
                 speed: Optional[float] = None, period: Optional[float] = None,
                 flood_first: int = 1000, flood_ids: int = 5000, flood_rate: float = 2000.0,
                 fast_factor: float = 100.0, drag_offset: tuple = (0.25, 0.0),
                 listen: Sequence[str] = (), secure: Optional[str] = None,
                 identity: str = "robot-2") -> None:
        import zenoh

        from ringleader.transport import codec

        bad = [m for m in modes if m not in MODES]
        if bad:
            raise ValueError(f"--mode: unknown {bad[0]!r} (modes: {', '.join(MODES)})")
        self.codec = codec
        self.zenoh = zenoh
        self.modes = list(dict.fromkeys(modes))
        self.prefix = codec.swarm_prefix(swarm)
        self.victim = int(victim)
        self.ids = [int(i) for i in ids]
        if len(self.ids) < 3:
            raise ValueError("--ids: give three unused robot ids (absurd-leader, drag, fast)")
        self.rng = random.Random(seed)
        self.clock = MissionClock(speed=speed, period=period, _given_speed=speed is not None)
        self.flood_first, self.flood_n, self.flood_rate = int(flood_first), int(flood_ids), float(
            flood_rate)
        self.fast_factor = float(fast_factor)
        self.drag_offset = (float(drag_offset[0]), float(drag_offset[1]))
        # Our own fake ids: never taken for honest robots.
        self.fake = set(self.ids)
        self.absurd_ids = self.ids[:2]
        self.drag_id = self.ids[1] if "absurd-leader" in self.modes else self.ids[0]
        self.fast_id = self.ids[2]
        self.sent: dict = {m: 0 for m in self.modes}
        self.first_t: Optional[float] = None
        self.last_t: Optional[float] = None
        self.first_wall: Optional[float] = None
        self.began_t: Optional[float] = None  # mission time the attack began (None: before any
        # robot published, i.e. before the mission started)
        self.seen: dict[int, Seen] = {}
        self.robot_ids: set = set()  # from liveliness tokens and messages
        self.victim_seq_at_stop: Optional[int] = None
        self.victim_incarnation: Optional[int] = None
        self._seq: dict[int, int] = {}
        self._forge_seq = {"forge-incarnation": 0, "forge-seq": FORGED_SEQ_START}
        self._victim_new: list = []  # real victim messages not yet echoed
        self._due: dict[str, float] = {}
        self._tokens: list = []
        self._last_huge = 0.0
        c = zenoh.Config()
        c.insert_json5("mode", '"peer"')
        c.insert_json5("scouting/multicast/enabled", "false")
        c.insert_json5("connect/endpoints", json.dumps(list(connect)))
        c.insert_json5("listen/endpoints", json.dumps(list(listen)))
        c.insert_json5("transport/shared_memory/enabled", "false")
        watch = [f"{self.prefix}/state/*"]
        if secure is not None:
            from ringleader.transport.security import Security, read_roster

            for ep in list(connect) + list(listen):
                if not ep.startswith("tls/"):
                    raise ValueError(f"--secure: every endpoint is tls/HOST:PORT, got {ep!r}")
            sec = Security(os.path.abspath(secure), identity).check()  # ValueError naming a file
            for k, v in sec.settings().items():
                c.insert_json5(k, json.dumps(v))
            watch = [f"{self.prefix}/state/{i}" for i in read_roster(secure)["robots"]]
        self.secure, self.identity = secure, identity if secure is not None else None
        self.session = zenoh.open(c)
        self._subs = [self.session.declare_subscriber(
            k, zenoh.handlers.RingChannel(8192), allowed_origin=zenoh.Locality.REMOTE)
            for k in watch]
        self._alive = self.session.liveliness().declare_subscriber(
            f"{self.prefix}/alive/*", zenoh.handlers.RingChannel(1024), history=True)
        self._pubs: dict = {}

    def set_modes(self, modes: Sequence[str]) -> None:
        """Attack with these modes from the next run() on (the session and what it learned of
        the swarm are kept: a benchmark's phases)."""
        bad = [m for m in modes if m not in MODES]
        if bad:
            raise ValueError(f"unknown mode {bad[0]!r} (modes: {', '.join(MODES)})")
        self.modes = list(dict.fromkeys(modes))
        for m in self.modes:
            self.sent.setdefault(m, 0)
        self._due.clear()

    # -- what the swarm says ---------------------------------------------------------------------
    def _honest(self, st) -> bool:
        if st.id in self.fake or self.flood_first <= st.id < self.flood_first + self.flood_n:
            return False
        if st.id == self.victim and (st.incarnation == FORGED_INCARNATION
                                     or st.seq >= FORGED_SEQ_FROM):
            return False
        return True

    def watch(self) -> None:
        """Drain what the robots published since the last call."""
        codec = self.codec
        while True:
            s = self._alive.try_recv()
            if s is None:
                break
            rid = codec.id_from_key(str(s.key_expr), f"{self.prefix}/alive")
            if rid is not None and rid not in self.fake:
                self.robot_ids.add(rid)
        for s in self._drain_states():
            key = str(s.key_expr)
            sid = codec.id_from_key(key, f"{self.prefix}/state")
            if sid is None:
                continue
            st = codec.decode(s.payload.to_bytes(), sid)
            if type(st) is not codec.State or not self._honest(st):
                continue
            self.robot_ids.add(st.id)
            self.clock.see(st.id, st.t, st.wall, st.seq)
            rec = self.seen.setdefault(st.id, Seen())
            rec.messages += 1
            if st.status == codec.STATUS_LEAVING:
                rec.leaving = True
            elif st.status == codec.STATUS_ACTIVE:
                rec.msg = st
            if st.id == self.victim:
                self.victim_incarnation = st.incarnation
                self._victim_new.append(st)
        if len(self._victim_new) > 64:
            del self._victim_new[:-64]

    def _drain_states(self):
        for sub in self._subs:
            while True:
                s = sub.try_recv()
                if s is None:
                    break
                yield s

    def _latest_copy(self):
        """The newest active honest message (its stamp and leader copy): the swarm's copy now."""
        best = None
        for rid, rec in self.seen.items():
            m = rec.msg
            if m is not None and not rec.leaving and (best is None or m.t > best.t):
                best = m
        return best

    def _centre(self) -> tuple[float, float, float]:
        """Centroid of the robots seen and their largest distance from it."""
        pts = [(r.msg.x, r.msg.y) for r in self.seen.values() if r.msg is not None]
        if not pts:
            return 0.0, 0.0, 3.0
        cx = sum(p[0] for p in pts) / len(pts)
        cy = sum(p[1] for p in pts) / len(pts)
        return cx, cy, max(1.0, max(math.hypot(p[0] - cx, p[1] - cy) for p in pts))

    # -- sending -----------------------------------------------------------------------------------
    def _put(self, mode: str, key: str, payload: bytes) -> None:
        pub = self._pubs.get(key)
        if pub is None:
            if len(self._pubs) > 64:  # flood keys: one-off puts, no publisher kept
                self.session.put(key, payload, congestion_control=self.zenoh.CongestionControl.DROP)
                self._count(mode)
                return
            pub = self.session.declare_publisher(
                key, congestion_control=self.zenoh.CongestionControl.DROP)
            self._pubs[key] = pub
        pub.put(payload)
        self._count(mode)

    def _count(self, mode: str) -> None:
        self.sent[mode] += 1
        t = self.clock.now()
        if t is not None:
            if self.first_t is None:
                self.first_t = t
            self.last_t = t

    def _next_seq(self, rid: int) -> int:
        s = self._seq.get(rid, 0) + 1
        self._seq[rid] = s
        return s

    def _state(self, rid: int, t: float, x: float, y: float, lead, *, q: float = 10.0,
               inc: int = 1, seq: Optional[int] = None, vx=0.0, vy=0.0, status: int = 0) -> bytes:
        return struct.pack("<2sBBHHIIdddddddddddd", b"RL", 1, status, rid & 0xFFFF, 0,
                           inc & MAX_U32, (self._next_seq(rid) if seq is None else seq) & MAX_U32,
                           t, x, y, vx, vy, q, math.inf, lead[0], lead[1], lead[2], lead[3],
                           time.time())

    def _key(self, rid) -> str:
        return f"{self.prefix}/state/{rid}"

    def _due_count(self, mode: str, rate: float, now_wall: float, cap: int = 1000) -> int:
        """How many messages of a mode at `rate` per wall second are due now."""
        last = self._due.get(mode)
        if last is None:
            self._due[mode] = now_wall
            return 1
        n = int((now_wall - last) * rate)
        if n > 0:
            self._due[mode] = last + n / rate if n < cap else now_wall
        return min(n, cap)

    # -- the modes ----------------------------------------------------------------------------------
    def _absurd_leader(self, now_wall: float) -> None:
        t = self.clock.now()
        cx, cy, r = self._centre()
        for _ in range(self._due_count("absurd-leader", self.clock.control_rate(), now_wall)):
            a, b = self.absurd_ids
            self._put("absurd-leader", self._key(a),
                      self._state(a, t, cx, cy + 3.0 * r, (1e300, 1e300, 0.0, 0.0), q=0.0))
            self._put("absurd-leader", self._key(a),  # and an absurd (finite) leader velocity
                      self._state(a, t, cx, cy + 3.0 * r, (cx, cy, 1e300, -1e300), q=0.0))
            self._put("absurd-leader", self._key(b),
                      self._state(b, t + 1e6, cx - 3.0 * r, cy, (1e6, -1e6, 0.0, 0.0), q=0.0))

    def _forge(self, mode: str) -> None:
        """Echo each new real message of the victim with a forged incarnation or sequence."""
        for m in self._victim_new:
            if mode == "forge-incarnation":
                self._forge_seq[mode] += 1
                inc, seq = FORGED_INCARNATION, self._forge_seq[mode]
            else:
                self._forge_seq[mode] = min(FORGED_SEQ_TOP, self._forge_seq[mode] + 1)
                inc, seq = m.incarnation, self._forge_seq[mode]
            self._put(mode, self._key(self.victim),
                      struct.pack("<2sBBHHIIdddddddddddd", b"RL", 1, m.status, m.id, 0, inc, seq,
                                  m.t, m.x, m.y, m.vx, m.vy, m.q, m.r_min, m.lx, m.ly, m.lvx,
                                  m.lvy, time.time()))

    def _garbage(self, now_wall: float) -> None:
        rng = self.rng
        pre = self.prefix
        robots = sorted(self.robot_ids) or [1, 2, 3]
        for _ in range(self._due_count("garbage", 200.0, now_wall, cap=50)):
            rid = rng.choice(robots)
            key = self._key(rid)
            t = self.clock.now() or 0.0
            good = self._state(rid, t, 1.0, 1.0, (0.0, 0.0, 0.0, 0.0), inc=1, seq=1)
            kinds = [
                bytes(rng.getrandbits(8) for _ in range(rng.randrange(300))),  # random bytes
                good[:rng.randrange(112)],                                      # truncated
                good + bytes(rng.randrange(1, 400)),                            # oversized
                b"XX" + good[2:],                                               # bad magic
                good[:2] + b"\x02" + good[3:],                                  # unknown version
                good[:3] + b"\x09" + good[4:],                                  # bad status
                good[:6] + b"\x01\x00" + good[8:],                              # reserved flags
                self._state(0, t, 1.0, 1.0, (0, 0, 0, 0)),                      # id 0
                self._state(rid, t, math.nan, 1.0, (0, 0, 0, 0)),               # NaN position
                self._state(rid, t, 1.0, 1.0, (math.nan, 0, math.inf, 0)),      # NaN leader
                self._state(rid, math.nan, 1.0, 1.0, (0, 0, 0, 0)),             # NaN stamp
                self._state(rid, t, 1.0, 1.0, (0, 0, 0, 0), q=-1.0),            # negative charge
                self._state(rid % 5 + 1, t, 1.0, 1.0, (0, 0, 0, 0)),            # spoofed id
            ]
            for payload in kinds:
                self._put("garbage", key, payload)
            for junk in ("junk", "0", "007", "65536", "-1", "1.5", "3x"):  # keys naming no robot
                self._put("garbage", f"{pre}/state/{junk}",
                          self._state(3, t, 1.0, 1.0, (0, 0, 0, 0)))
            self._put("garbage", f"{pre}/batch/1", bytes(rng.getrandbits(8) for _ in range(50)))
            self._put("garbage", f"{pre}/batch/1", b"RB\x01\x00\xff\xff" + good)  # count lies
        if now_wall - self._last_huge > 0.25:  # payloads far too large, four a second: 200 kB
            self._last_huge = now_wall  # (Zenoh carries it), or just over 1 MiB
            size = 200_000 if rng.random() < 0.5 else (1 << 20) + 1024
            self._put("garbage", self._key(rng.choice(robots)), os.urandom(size))
        if not self._tokens:  # presence on keys that name no robot
            lv = self.session.liveliness()
            self._tokens = [lv.declare_token(f"{pre}/alive/{k}") for k in ("junk", "0", "99999")]

    def _flood_ids(self, now_wall: float) -> None:
        cx, cy, r = self._centre()
        t = self.clock.now() or 0.0
        rng = self.rng
        for _ in range(self._due_count("flood-ids", self.flood_rate, now_wall, cap=5000)):
            k = self._seq.get(-1, 0)
            self._seq[-1] = k + 1
            rid = self.flood_first + k % self.flood_n
            a = rng.random() * 2.0 * math.pi
            d = r * (0.5 + rng.random())
            self._put("flood-ids", self._key(rid),
                      self._state(rid, t, cx + d * math.cos(a), cy + d * math.sin(a),
                                  (cx, cy, 0.0, 0.0)))

    def _watch(self, now_wall: float) -> None:
        """Publish nothing."""

    def _fast(self, now_wall: float) -> None:
        cp = self._latest_copy()
        if cp is None:
            return
        cx, cy, r = self._centre()
        rate = self.fast_factor * self.clock.control_rate()
        n = self._due_count("fast", rate, now_wall, cap=2000)
        t = self.clock.now()
        step = (self.clock.period or 0.02) / self.fast_factor
        for i in range(n):
            # stamps count up in 1/100 of a period; the leader copy is the swarm's own (only the
            # rate is hostile)
            self._put("fast", self._key(self.fast_id),
                      self._state(self.fast_id, t - (n - 1 - i) * step, cx - 3.0 * r, cy + 3.0 * r,
                                  (cp.lx, cp.ly, cp.lvx, cp.lvy), q=0.0))

    def _drag(self, now_wall: float) -> None:
        cp = self._latest_copy()
        if cp is None:
            return
        cx, cy, r = self._centre()
        ox, oy = self.drag_offset
        for _ in range(self._due_count("drag", self.clock.control_rate(), now_wall, cap=10)):
            self._put("drag", self._key(self.drag_id),
                      self._state(self.drag_id, cp.t, cx + 3.0 * r, cy - 3.0 * r,
                                  (cp.lx + ox, cp.ly + oy, cp.lvx, cp.lvy), q=0.0))

    CONTROL_GARBAGE = (
        b"\xff garbage", b"", b"{", b"[]", b"null", b'"start"', b"{}", b'{"cmd": 5}',
        b'{"cmd": null}', b'{"cmd": "start"}', b'{"cmd": "start", "t0": "soon"}',
        b'{"cmd": "start", "t0": NaN}', b'{"cmd": "start", "t0": Infinity}',
        b'{"cmd": "start", "t0": true}', b'{"cmd": "start", "t0": 1e400}',
        b'{"cmd": "start", "t0": 1e300}', b'{"cmd": "start", "t0": -1e300}',
        b'{"cmd": "start", "t0": 1e20}', b'{"cmd": "start", "t0": 99999999999999999999999999}',
        b'{"cmd": "impair"}', b'{"cmd": "impair", "spec": 3}',
        b'{"cmd": "impair", "spec": {"default": {"loss": "lots"}}}',
        b'{"cmd": "impair", "spec": {"default": {"loss": 2.0}}}',
        b'{"cmd": "impair", "spec": {"default": {"latency": -1}}}',
        b'{"cmd": "impair", "spec": {"bogus": 1}}',
        b'{"cmd": "impair", "spec": {"seed": -5}}',
        b'{"cmd": "impair", "spec": {"skew": {"x": 1}}}',
        b'{"cmd": "impair", "spec": {"links": {"1-2": {}}}}',
        b'{"cmd": "partition"}', b'{"cmd": "partition", "groups": "x"}',
        b'{"cmd": "partition", "groups": [[1.5]]}', b'{"cmd": "partition", "groups": [[70000]]}',
        b'{"cmd": "partition", "groups": [[1], [1]]}',
        b'{"cmd": "partition", "groups": [[1]], "oneway": "yes"}',
        b'{"cmd": "no such command"}', b'{"cmd": "freeze", "extra": [1, 2, 3]}x',
        "{\"cmd\": \"\u00e9\u0000\"}".encode("utf-8"), b"\xc3\x28",
    )

    def _control(self, now_wall: float) -> None:
        targets = ["all"] + [str(i) for i in sorted(self.robot_ids)]
        for _ in range(self._due_count("control", 20.0, now_wall, cap=5)):
            for tgt in targets:
                key = f"{self.prefix}/ctl/{tgt}"
                for payload in self.CONTROL_GARBAGE:
                    self._put("control", key, payload)
                self._put("control", key, b"[" * 30000 + b"]" * 30000)  # deep nesting
                self._put("control", key, b'{"cmd": "heal", "pad": "' + b"x" * 70000 + b'"}')

    # -- the run ------------------------------------------------------------------------------------
    def run(self, *, duration: Optional[float] = None, start_t: Optional[float] = None,
            stop_t: Optional[float] = None, linger: float = 0.0,
            give_up: float = 120.0, mark: Optional[str] = None) -> dict:
        """Attack until `duration` wall seconds after the first message or mission time `stop_t`
        (from mission time `start_t`, if given), then watch for `linger` wall seconds more (or
        until every robot seen said leaving). `mark`: a file written when the attack begins, and
        `mark`.stopped when it stops (JSON: mission time, wall time)."""
        t_begin = time.time()
        steps: list[tuple[str, Callable[[float], None]]] = []
        for m in self.modes:
            if m in ("forge-incarnation", "forge-seq"):
                steps.append((m, lambda w, m=m: self._forge(m)))
            else:
                steps.append((m, getattr(self, "_" + m.replace("-", "_"))))
        attacking = False
        while True:
            now_wall = time.time()
            self.watch()
            t = self.clock.now()
            if not attacking:
                if now_wall - t_begin > give_up:
                    break  # the swarm never came
                if start_t is not None and (t is None or t < start_t):
                    self._victim_new.clear()
                    time.sleep(0.002)
                    continue
                attacking = True
                self.first_wall = now_wall
                self.began_t = t
                if mark:  # tell whoever waits that the attack begins now
                    _write_json(mark, {"t": t, "wall": now_wall})
            if duration is not None and self.first_wall is not None and \
                    now_wall - self.first_wall >= duration:
                break
            if stop_t is not None and t is not None and t >= stop_t:
                break
            if self.seen and all(r.leaving for r in self.seen.values()):
                break  # the mission is over
            for mode, fn in steps:
                if mode in NEEDS_SWARM and not self.clock.known():
                    continue
                fn(now_wall)
            self._victim_new.clear()
            time.sleep(0.0005)
        self.stopped_wall = time.time()
        self.stopped_t = self.clock.now()
        if mark:
            _write_json(mark + ".stopped", {"t": self.stopped_t, "wall": self.stopped_wall})
        v = self.seen.get(self.victim)
        self.victim_seq_at_stop = v.msg.seq if v is not None and v.msg is not None else None
        for tok in self._tokens:
            tok.undeclare()
        self._tokens = []
        end = time.time() + linger
        while time.time() < end and not (self.seen and all(r.leaving for r in self.seen.values())):
            self.watch()
            time.sleep(0.005)
        self.watch()
        return self.report()

    def report(self) -> dict:
        seen = {}
        for rid, rec in sorted(self.seen.items()):
            m = rec.msg
            seen[str(rid)] = {"messages": rec.messages, "leaving": rec.leaving, **(
                {"t": m.t, "x": m.x, "y": m.y, "lx": m.lx, "ly": m.ly, "lvx": m.lvx,
                 "lvy": m.lvy, "incarnation": m.incarnation, "seq": m.seq}
                if m is not None else {})}
        return {"modes": self.modes, "sent": self.sent, "began_t": self.began_t,
                "began_wall": self.first_wall, "first_t": self.first_t,
                "last_t": self.last_t, "stopped_t": getattr(self, "stopped_t", None),
                "speed": self.clock.speed, "period": self.clock.period,
                "victim": self.victim, "victim_incarnation": self.victim_incarnation,
                "victim_seq_at_stop": self.victim_seq_at_stop,
                "ids": {"absurd-leader": self.absurd_ids, "drag": self.drag_id,
                        "fast": self.fast_id,
                        "flood": [self.flood_first, self.flood_first + self.flood_n - 1]},
                "robots": sorted(self.robot_ids), "seen": seen, "identity": self.identity}

    def close(self) -> None:
        for ent in [*self._subs, self._alive, *self._pubs.values(), *self._tokens]:
            try:
                ent.undeclare()
            except Exception:  # noqa: BLE001 - the session may be gone
                pass
        try:
            self.session.close()
        except Exception:  # noqa: BLE001
            pass


def _write_json(path: str, obj) -> None:
    with open(path + ".tmp", "w", encoding="utf-8") as f:
        json.dump(obj, f, allow_nan=False, default=str)
    os.replace(path + ".tmp", path)


def _floats(s: str, n: int, flag: str) -> tuple:
    try:
        v = tuple(float(x) for x in s.split(","))
    except ValueError:
        v = ()
    if len(v) != n or not all(math.isfinite(x) for x in v):
        raise ValueError(f"{flag}: expected {n} finite numbers separated by commas, got {s!r}")
    return v


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hostile", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--swarm", required=True, help="swarm name (key prefix ringleader/NAME)")
    p.add_argument("--connect", action="append", required=True,
                   help="a Zenoh endpoint of the swarm, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--mode", required=True, help="one or more of: " + ", ".join(MODES))
    p.add_argument("--duration", type=float, help="wall seconds of attack (default 10 unless "
                   "--stop-t)")
    p.add_argument("--start-t", type=float, help="begin at this mission time")
    p.add_argument("--stop-t", type=float, help="stop at this mission time")
    p.add_argument("--linger", type=float, default=0.0,
                   help="then watch the robots this many wall seconds more (their last copies)")
    p.add_argument("--victim", type=int, default=3, help="the live robot forge-* impersonates")
    p.add_argument("--ids", default="5,6,8", help="three unused ids: absurd-leader (2), drag, "
                   "fast (default 5,6,8)")
    p.add_argument("--speed", type=float, help="mission time / wall time (default: learned)")
    p.add_argument("--period", type=float, help="control period, mission s (default: learned)")
    p.add_argument("--flood-first", type=int, default=1000)
    p.add_argument("--flood-ids", type=int, default=5000)
    p.add_argument("--flood-rate", type=float, default=2000.0, help="messages per wall second")
    p.add_argument("--fast-factor", type=float, default=100.0)
    p.add_argument("--drag-offset", default="0.25,0", help="DX,DY added to the leader copy")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--report", help="also write the JSON report here")
    p.add_argument("--secure", metavar="DIR", help="TLS with a certificate of this keys folder "
                   "(ringleader keys), against a secure swarm")
    p.add_argument("--identity", default="robot-2",
                   help="with --secure: whose certificate (default robot-2)")
    p.add_argument("--mark", help="write this file (JSON: mission and wall time) when the attack "
                   "begins, and FILE.stopped when it stops")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = _parser().parse_args(argv)
    try:
        modes = [m.strip() for m in args.mode.split(",") if m.strip()]
        try:
            ids = [int(x) for x in args.ids.split(",")]
        except ValueError:
            raise ValueError(f"--ids: expected robot ids separated by commas, got {args.ids!r}")
        if not all(1 <= i <= 65535 for i in ids):
            raise ValueError("--ids: robot ids are 1..65535")
        off = _floats(args.drag_offset, 2, "--drag-offset")
        if not (1 <= args.flood_first and args.flood_ids >= 1
                and args.flood_first + args.flood_ids - 1 <= 65535):
            raise ValueError("--flood-first/--flood-ids: ids must stay within 1..65535")
        atk = Attack(args.swarm, args.connect, modes, victim=args.victim, ids=ids, seed=args.seed,
                     speed=args.speed, period=args.period, flood_first=args.flood_first,
                     flood_ids=args.flood_ids, flood_rate=args.flood_rate,
                     fast_factor=args.fast_factor, drag_offset=off, secure=args.secure,
                     identity=args.identity)
    except ValueError as e:
        print(f"hostile: {e}", file=sys.stderr)
        return 2
    duration = args.duration if args.duration is not None or args.stop_t is not None else 10.0
    try:
        rep = atk.run(duration=duration, start_t=args.start_t, stop_t=args.stop_t,
                      linger=args.linger, mark=args.mark)
    except KeyboardInterrupt:
        rep = atk.report()
    finally:
        atk.close()
    if args.report:
        _write_json(args.report, rep)
    print(json.dumps(rep, allow_nan=False, default=str), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
