"""Zenoh sessions for robots, the orchestrator's observer and a router.

Transport only: this module moves bytes and presence events; it never computes control and never
decodes state (the agent does, through ``codec`` and ``knowledge``). Defaults follow
docs/protocol.md and the field notes on Zenoh:

- peer mode on loopback, no router needed; multicast scouting OFF (it would leave loopback);
  gossip ON (so the mesh survives the death of whoever a peer first connected to);
- explicit ``tcp/127.0.0.1:PORT`` endpoints;
- a short lease (1000 ms by default) so a hung peer is dropped in about a second;
- state published with congestion control DROP, so a robot never blocks on the network;
- state subscribers with ring-buffer handlers drained once per control tick: no Python
  callback per message, no unbounded queue (a slow robot loses the oldest messages, never blocks
  a peer); the rare channels (presence, control, the orchestrator's token) use a small callback
  into a bounded deque instead, so a tick does not pay a Zenoh call for each of them;
- relayed robots subscribe to one relay's batches (their "primary", by id) and move to the next
  relay when it falls silent, so each robot receives about one batch per tick; a batch is taken
  by a callback into a bounded deque, which can wake a robot waiting for it (``wait_states``);
- a payload's size is checked before it is copied out of Zenoh (``len`` of a ZBytes reads its
  length, ``to_bytes`` copies; measured: 6 us against 74 ms for 64 MB): one larger than the
  largest valid message of its channel (state 128 bytes: a v2 message, relay batch
  6 + 1024 * (4 + 128): a batch v2, control 64 KiB) is counted in ``SwarmLink.oversize``
  and handed on as a small stand-in that the decoders refuse and count as they did
  (oversized state, malformed batch, bad control), so the robots' statistics do not change;
  and Zenoh itself drops any message over RX_MAX_MESSAGE_BYTES (1 MiB) before it reaches
  Python.
"""

from __future__ import annotations

import collections
import json
import math
import os
import re
import socket
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Optional

from .codec import (BATCH_HEADER, BATCH_MAX, CONTROL_MAX_BYTES, STATE_SIZE, STATE_SIZE_V2,
                    id_from_key)
from .security import Security, secure_endpoint

__all__ = ["LinkConfig", "SessionError", "SwarmLink", "free_port", "make_config", "open_router",
           "open_session", "limit_runtime_threads", "on_zenoh_thread", "read_zenoh_config",
           "is_loopback"]


_TAKEN: set = set()


def _ephemeral_low() -> int:
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range") as f:
            return int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        return 32768


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that is free now on host, below the kernel's ephemeral range (so no outgoing
    connection of another process can take it before our listener binds it) and not handed out
    before by this process."""
    import random

    low = _ephemeral_low()
    lo, hi = max(1024, low - 12000), low
    rng = random.Random()
    for _ in range(200):
        port = rng.randrange(lo, hi)
        if port in _TAKEN:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind((host, port))
            except OSError:
                continue
        _TAKEN.add(port)
        return port
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:  # fall back: any free port
        s.bind((host, 0))
        return int(s.getsockname()[1])


def limit_runtime_threads(env: Optional[dict] = None) -> dict:
    """Environment that keeps Zenoh's async runtime small in each robot process (2 cores, up to
    ~100 processes): one worker per runtime pool instead of one per core and pool."""
    env = dict(os.environ if env is None else env)
    env.setdefault("ZENOH_RUNTIME", ONE_RUNTIME_THREAD)
    return env


# The largest valid payload of each channel (docs/protocol.md); anything larger is not copied.
# A state: v2 (a unicycle's, 128 bytes; v1 is 112). A batch: v2 at its largest, BATCH_MAX records
# of (sender u16, size u16, a 128-byte state) after the 6-byte header (a batch v1 of as many
# records, 2 + 112 bytes each, is smaller).
STATE_MAX_BYTES = STATE_SIZE_V2
BATCH_MAX_BYTES = BATCH_HEADER.size + BATCH_MAX * (4 + STATE_SIZE_V2)
# Handed on instead of an oversized payload: refused by the decoders for the same reason.
OVERSIZED_STATE = bytes(STATE_SIZE + 1)  # codec / core: "oversized" (113 bytes, version byte 0)
OVERSIZED_BATCH = b""  # decode_batch: malformed
OVERSIZED_CONTROL = b""  # decode_control: not a command
# Zenoh drops a message larger than this before it reaches us (its default is 1 GiB: a peer
# could make every process hold that much): 8 times the largest valid message.
RX_MAX_MESSAGE_BYTES = 1 << 20

# Every Zenoh runtime pool handed over to one single-worker pool: one Zenoh thread per robot
# process. On this kind of machine a thread's wake-up costs tens of microseconds of CPU, so
# fewer threads woken per received batch or sent state is the point (docs/performance.md).
ONE_RUNTIME_THREAD = ("(app: (worker_threads: 1), acc: (handover: app), tx: (handover: app), "
                      "rx: (handover: app), net: (handover: app))")


@dataclass
class LinkConfig:
    """How one process joins the swarm's Zenoh network."""

    listen: list[str] = field(default_factory=list)   # e.g. ["tcp/127.0.0.1:7001"]
    connect: list[str] = field(default_factory=list)  # endpoints of peers or a router
    mode: str = "peer"                                # "peer", "client" or "router"
    lease_ms: int = 1000
    multicast: bool = False
    gossip: bool = True
    extra: dict = field(default_factory=dict)         # any other Zenoh key -> JSON value
    security: Optional[Security] = None               # --secure: mutual TLS and the ACL
    user_config: Optional[str] = None                 # --zenoh-config FILE (JSON5), merged last


def make_config(lc: LinkConfig):
    """The Zenoh configuration of one process, merged in this order (a later one wins, key by
    key; docs/security.md): (1) ringleader's defaults (below: mode, scouting, endpoints, lease,
    retry, message size, shared memory), (2) the role's own settings (``lc.extra``: a router's
    queues), (3) ``--secure``'s TLS and access control (``lc.security``), (4) the user's
    ``--zenoh-config`` file (``lc.user_config``), whose every leaf is inserted as written (an
    object is merged into ours, an array replaces ours). ValueError naming the file and the key
    for a setting Zenoh refuses, or a non-TLS endpoint with ``--secure``."""
    import zenoh

    if lc.security is not None:
        for flag, eps in (("listen", lc.listen), ("connect", lc.connect)):
            for ep in eps:
                secure_endpoint(ep, f"--{flag}")
    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(lc.mode))
    c.insert_json5("scouting/multicast/enabled", json.dumps(lc.multicast))
    c.insert_json5("scouting/gossip/enabled", json.dumps(lc.gossip))
    c.insert_json5("listen/endpoints", json.dumps(list(lc.listen)))
    c.insert_json5("connect/endpoints", json.dumps(list(lc.connect)))
    c.insert_json5("transport/link/tx/lease", json.dumps(int(lc.lease_ms)))
    c.insert_json5("transport/link/tx/keep_alive", "4")
    c.insert_json5("transport/link/rx/max_message_size", str(RX_MAX_MESSAGE_BYTES))
    # Re-dial quickly (a healed partition or a restarted peer is back in ~0.5 s, not ~4 s).
    c.insert_json5("connect/retry", "{period_init_ms: 100, period_max_ms: 500, "
                                    "period_increase_factor: 2}")
    # Shared memory off: between local processes Zenoh would carry messages over 3 KB (a relay
    # batch from 27 robots up) in shared segments, with a watchdog thread waking 20 times a second
    # in every process; measured at 64 robots, off costs 5 % less CPU and 0.6 fewer thread
    # switches per robot tick (docs/performance.md). `extra` may turn it back on.
    c.insert_json5("transport/shared_memory/enabled", "false")
    for k, v in lc.extra.items():
        c.insert_json5(k, json.dumps(v))
    if lc.security is not None:
        for k, v in lc.security.check().settings().items():
            c.insert_json5(k, json.dumps(v))
    if lc.user_config is not None:
        for k, v in read_zenoh_config(lc.user_config).items():
            try:
                c.insert_json5(k, json.dumps(v))
            except Exception as e:  # noqa: BLE001 - zenoh.ZError: the key or value refused
                raise ValueError(f"{lc.user_config}: {k}: {_zenoh_reason(e)}") from None
    return c


def _zenoh_reason(e: Exception) -> str:
    """The first line of what Zenoh said, without its source location."""
    msg = str(e).splitlines()[0] if str(e) else type(e).__name__
    msg = re.sub(r"\s+at /\S+?\.rs:\d+\.?", "", msg)  # (its source locations, inner ones too)
    msg = re.sub(r"\s+at /\S+$", "", msg)
    return re.sub(r"Single\(([^()]*)\)", r"\1", msg)[:300]  # [Single(tcp/...)]: the endpoint


class SessionError(OSError):
    """Zenoh could not open a session: an endpoint it cannot bind (the port in use, an address
    not of this host) or, in client mode, no router listening at any ``connect`` endpoint. What
    the environment refused, not what the user wrote wrong: the commands say it in one line and
    exit 1 (bad input exits 2)."""


def open_session(conf):
    """``zenoh.open(conf)``; a refusal raised as :class:`SessionError`, Zenoh's first line
    without its source location, and a hint for a client that found no router."""
    import zenoh

    try:
        return zenoh.open(conf)
    except zenoh.ZError as e:
        reason = _zenoh_reason(e)
        hint = ""
        if reason.startswith("Unable to connect"):
            hint = " (is a router listening there, and reachable from this host?)"
        raise SessionError(f"cannot open the Zenoh session: {reason}{hint}") from None


def read_zenoh_config(path: str) -> dict:
    """A ``--zenoh-config`` file (JSON5, as Zenoh's own files) as {key path: value}: every leaf
    of its objects under its slash-joined path (``transport/link/tx/lease``); arrays and empty
    objects are leaves. ValueError naming the file for one that cannot be read or parsed."""
    import json5

    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ValueError(f"{path}: {e.strerror or e}") from None
    try:
        doc = json5.loads(text)
    except ValueError as e:
        raise ValueError(f"{path}: not JSON5 ({e})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a JSON5 object of Zenoh settings")
    out: dict = {}

    def walk(prefix: str, v) -> None:
        if isinstance(v, dict) and v:
            for k, sub in v.items():
                if not isinstance(k, str) or not k or "/" in k:
                    raise ValueError(f"{path}: {prefix}{k!r}: not a Zenoh setting name")
                walk(f"{prefix}{k}/", sub)
        else:
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"{path}: {prefix[:-1]}: not a finite number")
            out[prefix[:-1]] = v

    walk("", doc)
    return out


def on_zenoh_thread(fn):
    """A callback handler that runs ``fn`` on the Zenoh thread that received the sample.
    zenoh-python's default (``indirect=True``) hands every sample to a Python thread of its own
    first: one more thread wake-up per sample, the cost that matters on this kind of machine
    (docs/performance.md). ``fn`` must be short and must not block."""
    import zenoh

    return zenoh.handlers.Callback(fn, indirect=False)


def _drain(sub, limit: int = 100_000) -> list:
    out = []
    rx = sub.try_recv
    for _ in range(limit):
        s = rx()
        if s is None:
            break
        out.append(s)
    return out


def _id_from_key(key: str) -> Optional[int]:
    """The robot id a key names: codec.id_from_key (canonical decimal 1..65535, so ``state/007``
    names nobody, and cannot pass for robot 7 in a table keyed by key strings)."""
    return id_from_key(key)


#: Per-sender ring of a robot's direct subscription (``SwarmLink(senders=...)``): an honest peer
#: puts one state per control period and the robot drains every period, so 8 is room for a
#: robot seven periods late; a peer publishing faster on its own key overwrites only its own
#: ring (oldest first), and costs the drain at most this many samples a tick.
SENDER_RING = 8


class SwarmLink:
    """One process's view of the swarm network: publish own state, drain others' state, presence
    and control.
    ``robot_id`` None = an observer (the orchestrator): no publisher, no token.

    ``relayed``: take the robots' states from relay batches; with ``relays`` = K > 0 from one
    relay at a time (robot r starts with relay ((r - 1) mod K) + 1, ``next_relay`` moves on),
    with K = 0 from every relay. The direct subscription (one Zenoh message per peer) is declared
    only while no relay is heard (``set_direct``, the fallback).

    ``senders``: the robot ids whose states this process takes directly (a robot: its mission's
    ids). The direct subscription is then one subscriber per id, on ``state/<id>`` with a ring of
    ``SENDER_RING`` samples each, instead of one on ``state/*``: Zenoh routes no key of another
    id to this session at all (a flood of distinct ids is not even sent to it), and a peer
    publishing faster than the control rate on its own key overwrites only its own small ring
    (docs/protocol.md "What a peer can make a robot do"). None: every id (the observer's)."""

    def __init__(self, swarm: str, robot_id: Optional[int], lc: LinkConfig, *,
                 ring: int = 4096, observe_control: bool = False, relayed: bool = False,
                 relays: int = 0, orchestrator: bool = True,
                 senders: Optional[Iterable[int]] = None) -> None:
        import zenoh

        self._senders: Optional[tuple[int, ...]] = None
        if senders is not None:
            ids = sorted({int(i) for i in senders})
            bad = [i for i in ids if not 1 <= i <= 65535]
            if bad:
                raise ValueError(f"senders: robot ids are 1..65535, not {bad[0]}")
            self._senders = tuple(i for i in ids if i != robot_id)
        self._zenoh = zenoh
        self.prefix = f"ringleader/{swarm}"
        self.robot_id = robot_id
        self.session = open_session(make_config(lc))
        self._ring = ring
        # payloads larger than the largest valid message of their channel, never copied
        self.oversize = {"state": 0, "batch": 0, "control": 0}
        self._batch_sub = None
        self._batches: collections.deque = collections.deque(maxlen=256)  # oldest dropped
        self._arrived = threading.Event()
        self._waiting = False
        self.relays = max(0, int(relays))
        self.relay = ((robot_id or 1) - 1) % self.relays + 1 if self.relays else 0
        # (sender id or None for state/*, subscriber); None while undeclared
        self._state_subs: Optional[list[tuple[Optional[int], object]]] = None
        if not relayed:
            self._declare_states()
        if relayed:
            self._declare_batches()
        # (public so that a robot's tick can look before it calls drain_presence or
        # drain_control: each is empty on almost every tick)
        self.presence_queue: collections.deque = collections.deque(maxlen=4096)
        self.control_queue: collections.deque = collections.deque(maxlen=256)
        self._presence, self._control = self.presence_queue, self.control_queue
        self._orch: collections.deque = collections.deque(maxlen=64)
        put = zenoh.SampleKind.PUT
        pres, ctl, orch = self._presence, self._control, self._orch
        self._alive_sub = self.session.liveliness().declare_subscriber(
            f"{self.prefix}/alive/*",
            on_zenoh_thread(lambda smp: pres.append((str(smp.key_expr), smp.kind == put))),
            history=True)
        self._ctl_sub = None
        self._orch_sub = None
        self._pub = None
        self._ctl_pubs: dict[str, object] = {}
        self._key_ids: dict[str, Optional[int]] = {}  # key expression -> robot id (or None)
        self._token = None
        over = self.oversize

        def on_control(smp) -> None:
            p = smp.payload
            if len(p) > CONTROL_MAX_BYTES:  # (len reads the length: no copy)
                over["control"] += 1
                ctl.append((str(smp.key_expr), OVERSIZED_CONTROL))
            else:
                ctl.append((str(smp.key_expr), p.to_bytes()))

        on_ctl = on_zenoh_thread(on_control)
        if robot_id is not None:
            self._ctl_sub = self.session.declare_subscriber(f"{self.prefix}/ctl/*", on_ctl)
            self._pub = self.session.declare_publisher(
                f"{self.prefix}/state/{robot_id}",
                congestion_control=zenoh.CongestionControl.DROP,
                priority=zenoh.Priority.REAL_TIME,
                express=False,  # let Zenoh batch per link (see docs/performance.md, scale)
            )
            # publish_state is the publisher's own put from now on: no Python frame of ours
            # around the one call every robot makes every tick
            self.publish_state = self._pub.put
            self._token = self.session.liveliness().declare_token(f"{self.prefix}/alive/{robot_id}")
            self._orch_sub = self.session.liveliness().declare_subscriber(
                f"{self.prefix}/orchestrator",
                on_zenoh_thread(lambda smp: orch.append(smp.kind == put)), history=True)
        else:
            if orchestrator:  # robots waiting for the start watch this token
                self._token = self.session.liveliness().declare_token(
                    f"{self.prefix}/orchestrator")
            if observe_control:
                self._ctl_sub = self.session.declare_subscriber(f"{self.prefix}/ctl/*", on_ctl)

    def _declare_batches(self) -> None:
        key = f"{self.prefix}/batch/{self.relay}" if self.relays else f"{self.prefix}/batch/*"
        if self._batch_sub is not None:
            self._batch_sub.undeclare()
        q, ev, over = self._batches, self._arrived, self.oversize

        def on_batch(smp) -> None:  # about one a tick: a bounded deque, and a wake-up only for
            p = smp.payload         # a robot waiting in wait_states
            if len(p) > BATCH_MAX_BYTES:
                over["batch"] += 1
                q.append(OVERSIZED_BATCH)
            else:
                q.append(p.to_bytes())
            if self._waiting:
                ev.set()

        self._batch_sub = self.session.declare_subscriber(key, on_zenoh_thread(on_batch))

    def next_relay(self) -> int:
        """Take the batches of the next relay instead (this one fell silent); its number."""
        if self.relays > 1:
            self.relay = self.relay % self.relays + 1
            self._declare_batches()
        return self.relay

    # -- state -------------------------------------------------------------------------------
    def publish_state(self, payload: bytes) -> None:
        """Put our state message (a robot's; __init__ binds this name to the publisher's put)."""
        self._pub.put(payload)

    def _declare_states(self) -> None:
        ring = self._zenoh.handlers.RingChannel
        declare = self.session.declare_subscriber
        if self._senders is None:
            self._state_subs = [(None, declare(f"{self.prefix}/state/*", ring(self._ring)))]
        else:
            self._state_subs = [(i, declare(f"{self.prefix}/state/{i}", ring(SENDER_RING)))
                                for i in self._senders]

    def _undeclare_states(self) -> None:
        subs, self._state_subs = self._state_subs, None
        for _, sub in subs or ():
            try:
                sub.undeclare()
            except Exception:  # noqa: BLE001 - already gone with a closed session
                pass

    def set_direct(self, on: bool) -> None:
        """Declare (on) or undeclare (off) the direct subscription to the robots' states: the
        fallback of a relayed robot when no relay is heard."""
        if on and self._state_subs is None:
            self._declare_states()
        elif not on and self._state_subs is not None:
            self._undeclare_states()

    @property
    def direct(self) -> bool:
        return self._state_subs is not None

    def drain_batches(self) -> list[bytes]:
        """The payloads of every relay batch since the last call, as received (the robot's
        PeerTable decodes and checks them, docs/protocol.md "Relays")."""
        q = self._batches
        out = []
        while q:
            out.append(q.popleft())
        return out

    def wait_states(self, timeout: float) -> None:
        """Return when a relay batch is there to drain, or after ``timeout`` wall seconds,
        whichever comes first (a robot catching up waits for its peers: agent.py). Taking
        states from the direct subscription (a ring buffer, which wakes nobody), it looks
        again after at most a millisecond instead."""
        if timeout <= 0.0:
            return
        if self._batch_sub is None or self._state_subs is not None:
            time.sleep(min(timeout, 0.001))
            return
        self._arrived.clear()
        self._waiting = True
        try:
            if not self._batches:
                self._arrived.wait(timeout)
        finally:
            self._waiting = False

    def drain_states(self) -> list[tuple[Optional[int], bytes]]:
        """(sender id from the key, payload) of every state sample since the last call.
        Own messages are not returned. The id is None for a key that names no robot."""
        subs = self._state_subs
        if subs is None:
            return []
        out: list[tuple[Optional[int], bytes]] = []
        for sid, sub in subs:
            if sid is not None:  # one sender's ring: its key names it
                for s in _drain(sub, SENDER_RING):
                    out.append((sid, self._state_bytes(s)))
                continue
            own = self.robot_id
            ids = self._key_ids
            for s in _drain(sub):
                key = str(s.key_expr)
                kid = ids.get(key, -1)
                if kid == -1:  # a key not seen before (a rogue peer could send many: bound it)
                    kid = _id_from_key(key)
                    if len(ids) < 4096:
                        ids[key] = kid
                if kid is not None and kid == own:
                    continue
                out.append((kid, self._state_bytes(s)))
        return out

    def _state_bytes(self, s) -> bytes:
        p = s.payload
        if len(p) > STATE_MAX_BYTES:  # (len reads the length: no copy)
            self.oversize["state"] += 1
            return OVERSIZED_STATE
        return p.to_bytes()

    def drain_states_raw(self) -> list[tuple[str, bytes]]:
        """(key, payload) of every state sample since the last call (the observer's)."""
        return [(str(s.key_expr), self._state_bytes(s))
                for _, sub in self._state_subs or () for s in _drain(sub)]

    # -- presence ----------------------------------------------------------------------------
    def drain_presence(self) -> list[tuple[int, bool]]:
        """(robot id, alive) for every liveliness change since the last call."""
        out = []
        q = self._presence
        while q:
            key, alive = q.popleft()
            rid = _id_from_key(key)
            if rid is None or rid == self.robot_id:
                continue
            out.append((rid, alive))
        return out

    # -- control -----------------------------------------------------------------------------
    def drain_control(self) -> list[bytes]:
        """Control payloads addressed to this robot or to all."""
        q = self._control
        if not q:
            return []
        mine = {f"{self.prefix}/ctl/all", f"{self.prefix}/ctl/{self.robot_id}"}
        out = []
        while q:
            key, payload = q.popleft()
            if key in mine:
                out.append(payload)
        return out

    def send_control(self, target: str, payload: bytes) -> None:
        """target: a robot id as a string, or "all". Sent reliably (BLOCK is not needed: DROP is
        fine for the orchestrator too, since it repeats commands it must see acknowledged)."""
        key = f"{self.prefix}/ctl/{target}"
        pub = self._ctl_pubs.get(key)
        if pub is None:
            pub = self.session.declare_publisher(key)
            self._ctl_pubs[key] = pub
        pub.put(payload)

    def orchestrator_changes(self) -> list[bool]:
        """The orchestrator's liveliness changes since the last call (True: up, False: gone).
        A killed orchestrator's token goes at once (its sockets close); a hung one's after the
        lease."""
        q = self._orch
        out = []
        while q:
            out.append(q.popleft())
        return out

    def close(self) -> None:
        """Undeclare everything and close (zenoh-python issue 624: never leave it to exit)."""
        self._undeclare_states()
        for ent in (self._token, self._pub, self._alive_sub, self._ctl_sub,
                    self._orch_sub, self._batch_sub, *self._ctl_pubs.values()):
            if ent is not None:
                try:
                    ent.undeclare()
                except Exception:  # noqa: BLE001 - already gone with a closed session
                    pass
        self._ctl_pubs.clear()
        try:
            self.session.close()
        except Exception:  # noqa: BLE001
            pass

    def __enter__(self) -> "SwarmLink":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


ROUTER_EXTRA = {
    # A router fans every robot's message out to every other: give its per-link queues room for
    # a whole tick of them (the robots' own publishers keep the small default and DROP, so a
    # robot never blocks), and wait up to one control period before dropping.
    "transport/link/tx/queue/size": {"control": 2, "real_time": 16, "interactive_high": 2,
                                     "interactive_low": 2, "data_high": 4, "data": 16,
                                     "data_low": 4, "background": 2},
    "transport/link/tx/queue/congestion_control/drop/wait_before_drop": 20000,
    "transport/link/tx/threads": 2,
}


def open_router(listen: Iterable[str], lease_ms: int = 1000, *,
                connect: Iterable[str] = (), security: Optional[Security] = None,
                user_config: Optional[str] = None):
    """A Zenoh session in router mode (``ringleader router``): robots on other hosts connect to
    it; ``connect``: other routers (redundant routers meet each other). SessionError if Zenoh
    refuses (a port in use)."""
    return open_session(make_config(LinkConfig(listen=list(listen), connect=list(connect),
                                               mode="router", lease_ms=lease_ms,
                                               extra=dict(ROUTER_EXTRA), security=security,
                                               user_config=user_config)))


def is_loopback(endpoint: str) -> bool:
    """Whether a ``proto/HOST:PORT`` endpoint listens on a loopback address only (127.0.0.0/8,
    ::1, localhost); 0.0.0.0, [::] and any other address are reachable from elsewhere."""
    import ipaddress

    rest = endpoint.split("/", 1)[1] if "/" in endpoint else endpoint
    rest = rest.split("#", 1)[0].split("?", 1)[0]
    host = rest.rsplit(":", 1)[0] if ":" in rest else rest
    host = host.strip("[]")
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
