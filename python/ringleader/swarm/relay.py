"""``ringleader relay``: forwards the robots' state messages in batches.

    ringleader relay --swarm NAME --id R [--listen EP] [--connect EP ...] [--mode peer|client]
                     [--flush 8ms] [--idle-exit 10] [--secure DIR] [--zenoh-config FILE]

A mesh of N robots moves N (N - 1) Zenoh messages per tick, and on a small machine the cost per
message (and per thread wake-up), not the bandwidth, is the limit (docs/performance.md). A relay
subscribes to every robot's state and publishes what it received as one batch on
``ringleader/NAME/batch/R`` (docs/protocol.md, "Relays"): the robots tick together, so their
states arrive as a burst once per tick, and the relay sends the burst's batch as soon as it holds
one state from every robot heard in the last second, or ``--flush`` (wall time) after the
burst's first state, whichever comes first. A relayed robot receives about one Zenoh message per
tick instead of one per peer. A relay decodes nothing: it keeps the key's
robot id beside each message of a state message's size (112 bytes, v1; 128, v2: a unicycle's),
drops messages of any other size (their size read before anything is copied), and every robot
still checks each record (replay, spoof, NaN) itself. Batches are v1 when every record is 112
bytes, else v2 (per-record sizes; codec.encode_batch). It computes no control.

A relay keeps no loop of its own: the records are taken in by a callback on the Zenoh thread that
received them, and the batch goes out from that thread the moment the burst is complete (no
polling: on this kind of machine a thread's wake-up costs more than the work, docs/performance.md);
a timer thread wakes only for a burst's deadline. The same batcher runs inside ``ringleader router
--relay R`` (the router is then relay R itself: two network hops and a process fewer per state).

Run two for redundancy: a robot takes each record once from whichever relay brings it and, when
it hears no relay for two seconds, subscribes to the robots directly until a relay is back.
Carried by K routers (``ringleader router --relay R --split K``), the relays are split: relay R
batches only the robots whose first router is router R, and a silent relay's robots, and every
robot takes every relay's batches (docs/swarm.md "Redundant routers"). A burst whose window is
over never takes another state: the state that arrives then sends it and opens the next one.
Exits on SIGINT/SIGTERM, or when the robots have been silent for ``--idle-exit`` seconds after
having spoken (120 s before that): no relay outlives its mission.
"""

from __future__ import annotations

import gc
import signal
import sys
import threading
import time
from typing import Callable, Optional, Sequence
from ..scenario.errors import OneLineParser

__all__ = ["PER_ROBOT", "TAKEOVER_S", "Batcher", "check_options", "main"]

PER_ROBOT = 3  # the states of one robot a burst holds, oldest first: a robot two periods late
#               sends three ticks back to back and its peers get all three (holding the newest
#               only lost 1-11 % of the states at 64 robots: docs/performance.md "64 robots
#               again"); from a peer at 100x the rate, its newest three
SWARM_GONE_S = 10.0  # a swarm silent this long (wall s) is forgotten (a router outlives missions)
TAKEOVER_S = 0.5  # of K split relays, one whose batches are not heard this long (wall s) has its
#                   robots batched by the others (0.25 s, as long as a robot waits before it moves
#                   to the next relay, agent.py, took over 7 % of the states on a loaded machine
#                   from relays that were only late)


class Batcher:
    """Relay R of every swarm whose states reach ``session``: subscribes to
    ``ringleader/*/state/*`` and publishes each swarm's bursts on ``ringleader/NAME/batch/R``
    (``swarm`` given: that swarm only). A burst goes out when it holds a state from every sender
    of that swarm heard in the last second (a sender never heard before does not count until its
    first batch, so a first burst waits its window instead of going out a record at a time), or
    ``flush`` wall seconds after its first state. Records are kept as received with the key's
    robot id: nothing is decoded, anything but a payload of a state message's size (112 or 128
    bytes, codec.STATE_SIZES) on a robot's key is dropped and counted, and every robot still
    checks each record itself (replay, spoof, NaN)."""

    def __init__(self, session, relay_id: int, *, flush: float = 0.008,
                 swarm: Optional[str] = None, clock: Callable[[], float] = time.time,
                 split: int = 0) -> None:
        import zenoh

        from ..transport.codec import BATCH_MAX, STATE_SIZES, encode_batch
        from ..transport.zenoh_link import _id_from_key, on_zenoh_thread

        self._zenoh = zenoh
        self._session = session
        self._id = int(relay_id)
        self._flush = float(flush)
        self._clock = clock
        self._encode, self._max, self._sizes, self._key_id = (encode_batch, BATCH_MAX,
                                                              frozenset(STATE_SIZES),
                                                              _id_from_key)
        # split = K > 0: relay k of K batches only the robots r with ((r - 1) mod K) + 1 == k
        # (those whose first router carries it: routers.RouterSet.order_for) and the robots of
        # a relay not heard for TAKEOVER_S; the robots take every relay's batches
        # (docs/swarm.md "Redundant routers": a burst then holds no state that crossed from
        # another router, and that router's burst comes over as one batch, not N / K states)
        self._split = max(0, int(split))
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._swarms: dict = {}   # prefix -> _Burst
        self._keys: dict = {}     # key expression -> (prefix, robot id or None)
        self.forwarded = self.dropped = self.batches = self.superseded = 0
        # how bursts ended and what crowded them (docs/swarm.md "Redundant routers"):
        # duplicates = a state already in the burst, byte for byte (the same message by two
        # paths); complete/deadline = bursts sent whole / at their deadline; late_max = the
        # most a deadline was missed by (wall s: the timer thread waiting for a CPU)
        self.duplicates = self.complete_sends = self.deadline_sends = 0
        self.others = 0  # split: states of another relay's robots, left to it
        self.taken_over = 0  # split: ... batched here, that relay being silent
        self.late_max = 0.0
        self.last_heard = 0.0
        self._closed = False
        part = swarm if swarm else "*"
        self._timer = threading.Thread(target=self._deadlines, name="relay-deadline", daemon=True)
        self._timer.start()
        self._sub = session.declare_subscriber(f"ringleader/{part}/state/*",
                                               on_zenoh_thread(self._on_state))
        self._peers_sub = None
        if self._split > 1:  # the other relays' batches: which of them are alive
            self._peers_sub = session.declare_subscriber(
                f"ringleader/{part}/batch/*", on_zenoh_thread(self._on_batch),
                allowed_origin=zenoh.Locality.REMOTE)

    def _on_batch(self, smp) -> None:
        head, _, tail = str(smp.key_expr).rpartition("/batch/")
        k = self._key_id(tail)
        if k is None or not 1 <= k <= self._split or k == self._id:
            return
        with self._lock:
            burst = self._swarms.get(head)
            if burst is not None:
                burst.relays_heard[k] = self._clock()

    def _mine(self, burst: "_Burst", sid: int, t: float) -> bool:  # with the lock held
        k = (sid - 1) % self._split + 1
        if k == self._id:
            return True
        heard = burst.relays_heard.get(k, burst.born)  # a relay never heard: from our start
        if t - heard > TAKEOVER_S:
            self.taken_over += 1
            return True
        return False

    # -- the Zenoh thread ----------------------------------------------------------------------
    def _on_state(self, smp) -> None:
        key = str(smp.key_expr)
        kid = self._keys.get(key)
        if kid is None:
            head, _, tail = key.rpartition("/state/")
            kid = (head, self._key_id(tail) if head else None)
            if len(self._keys) < 4096:  # a rogue peer could send on many keys: bound the cache
                self._keys[key] = kid
        prefix, sid = kid
        p = smp.payload
        if sid is None or len(p) not in self._sizes:  # checked before the copy (len: no copy)
            with self._lock:
                self.dropped += 1
            return
        b = p.to_bytes()
        with self._lock:
            if self._closed:  # (a state still arriving while the session closes)
                return
            t = self._clock()
            self.last_heard = t
            burst = self._swarms.get(prefix)
            if burst is None:
                if len(self._swarms) >= 64:
                    self.dropped += 1
                    return
                burst = self._swarms[prefix] = _Burst(self._session.declare_publisher(
                    f"{prefix}/batch/{self._id}",
                    congestion_control=self._zenoh.CongestionControl.DROP))
                burst.born = t
            if self._split > 1 and not self._mine(burst, sid, t):
                self.others += 1
                burst.known.pop(sid, None)  # taken over, and its relay is back: no more awaited
                return
            burst.heard = t
            if burst.recs and t - burst.first >= self._flush:
                # Its window is over and the timer thread has not sent it yet (the process
                # waited for a CPU or for the interpreter's lock): send it now, so that this
                # state opens the next burst instead of taking an older state's place in this
                # one (measured: with two routers at 64 robots on a loaded machine the timer ran
                # up to 0.4 s late and 79 % of the states were superseded so, docs/swarm.md)
                self.deadline_sends += 1
                self.late_max = max(self.late_max, t - burst.first - self._flush)
                self._send(burst, t)
            if not burst.recs:
                burst.first = t
                self._wake.notify()  # the timer thread: a deadline to watch
            recs = burst.recs
            mine = burst.senders.get(sid)  # the indices of its records in this burst, oldest first
            if mine is None:
                burst.senders[sid] = [len(recs)]
                recs.append((sid, b))
            elif any(recs[i][1] == b for i in mine):  # the same message by a second path
                self.duplicates += 1
            elif len(mine) < PER_ROBOT:  # a robot catching up: ticks back to back, all of them
                mine.append(len(recs))
                recs.append((sid, b))
            else:  # more than PER_ROBOT states of one robot in one burst: its oldest gives way
                for a, c in zip(mine, mine[1:]):  # (so a peer at 100x the rate adds PER_ROBOT
                    recs[a] = recs[c]             # records to a batch, not 100)
                recs[mine[-1]] = (sid, b)
                self.superseded += 1
            if burst.complete(t):
                self.complete_sends += 1
                self._send(burst, t)

    def _send(self, burst: "_Burst", t: float) -> None:  # with the lock held
        for sid in burst.senders:
            burst.known[sid] = t
        recs = burst.recs
        self.forwarded += len(recs)  # counted first: a local subscriber may see the batch
        for k in range(0, len(recs), self._max):  # before put() returns
            self.batches += 1
            burst.pub.put(self._encode(recs[k:k + self._max]))
        burst.recs, burst.senders = [], {}

    # -- the timer thread ----------------------------------------------------------------------
    def _deadlines(self) -> None:
        with self._lock:
            while not self._closed:
                t = self._clock()
                due = None
                for burst in self._swarms.values():
                    if burst.recs:
                        end = burst.first + self._flush
                        if t >= end:
                            self.deadline_sends += 1
                            self.late_max = max(self.late_max, t - end)
                            self._send(burst, t)
                        elif due is None or end < due:
                            due = end
                for prefix in [p for p, b in self._swarms.items()
                               if not b.recs and t - b.heard > SWARM_GONE_S]:
                    self._forget(prefix)  # a mission over: its publisher goes
                self._wake.wait(None if due is None else max(0.0, due - t))

    def _forget(self, prefix: str) -> None:  # with the lock held
        burst = self._swarms.pop(prefix)
        try:
            burst.pub.undeclare()
        except Exception:  # noqa: BLE001
            pass

    def summary(self) -> str:
        """The counters, one line (printed by relay and router at exit)."""
        return (f"forwarded {self.forwarded} in {self.batches} batches, dropped {self.dropped}, "
                f"superseded {self.superseded}, duplicates {self.duplicates}, bursts sent "
                f"complete {self.complete_sends} / at the deadline {self.deadline_sends} "
                f"(latest {1000.0 * self.late_max:.1f} ms past it)"
                + (f", left to the other relays {self.others}, taken over from a silent one "
                   f"{self.taken_over}" if self._split > 1 else ""))

    def close(self) -> None:
        with self._lock:
            self._closed = True
            self._wake.notify()
        for sub in (self._sub, self._peers_sub):
            try:
                if sub is not None:
                    sub.undeclare()
            except Exception:  # noqa: BLE001 - already gone with a closed session
                pass
        self._timer.join(timeout=2.0)
        with self._lock:
            for burst in self._swarms.values():
                try:
                    burst.pub.undeclare()
                except Exception:  # noqa: BLE001
                    pass
            self._swarms.clear()


class _Burst:
    __slots__ = ("pub", "recs", "senders", "known", "first", "pruned", "heard", "born",
                 "relays_heard")

    def __init__(self, pub) -> None:
        self.pub = pub
        self.recs: list = []     # the burst so far: (robot id, payload)
        self.senders: dict = {}  # robot id -> the indices of its records in recs, oldest first
        self.known: dict = {}    # sender -> wall time of the last batch it was in
        self.first = 0.0         # wall time of the burst's first state
        self.pruned = 0.0
        self.heard = 0.0         # wall time of the swarm's last state
        self.born = 0.0          # wall time of the swarm's first state
        self.relays_heard: dict = {}  # split: other relay -> wall time of its last batch

    def complete(self, t: float) -> bool:
        """Every sender of the last second is in."""
        if t - self.pruned > 1.0:
            self.known = {k: v for k, v in self.known.items() if t - v <= 1.0}
            self.pruned = t
        known = self.known
        return bool(known) and len(self.senders) >= len(known)


def check_options(flush: str, relay_id: Optional[int], id_flag: str) -> float:
    """A batcher's command-line options (``ringleader relay``, ``ringleader router --relay``):
    the flush window in seconds; ValueError naming the flag that is wrong."""
    from ..transport.impair import parse_duration

    try:
        window = parse_duration(flush)
    except ValueError as e:
        raise ValueError(f"--flush: {e}") from None
    if relay_id is not None and not 1 <= relay_id <= 65535:
        raise ValueError(f"{id_flag}: must be 1..65535")
    return window


def main(argv: Optional[Sequence[str]] = None) -> int:
    from ..transport.zenoh_link import LinkConfig, SessionError, make_config, open_session
    from .lifeline import hold_on

    hold_on()  # (started by an orchestrator: die with it)
    p = OneLineParser(prog="ringleader relay",  # (the docstring's first line, without rst quotes)
                      description=__doc__.split("\n")[0].replace("``", ""))
    p.add_argument("--swarm", required=True)
    p.add_argument("--id", type=int, required=True, help="relay number (its batch key)")
    p.add_argument("--listen", action="append", default=[])
    p.add_argument("--connect", action="append", default=[])
    p.add_argument("--mode", default="peer", choices=["peer", "client"])
    p.add_argument("--flush", default="8ms",
                   help="longest wait (wall time) after a burst's first state before its batch "
                   "goes out (default 8ms)")
    p.add_argument("--idle-exit", type=float, default=10.0)
    from .keys import add_security_flags, security_of

    add_security_flags(p)  # --secure DIR (its certificate: DIR/relay-R.pem), --zenoh-config
    args = p.parse_args(argv)
    try:
        flush = check_options(args.flush, args.id, "--id")
        from ..transport.security import relay_name

        security = security_of(args, relay_name(args.id))
        lc = LinkConfig(listen=args.listen if args.mode != "client" else [], connect=args.connect,
                        mode=args.mode, security=security, user_config=args.zenoh_config)
        conf = make_config(lc)
    except ValueError as e:
        print(f"ringleader relay: {e}", file=sys.stderr)
        return 2
    # A signal only sets a flag, polled below (a handler calling Event.set() could deadlock on
    # the lock the main thread holds inside Event.wait(): router.py has the same rule).
    stop: list = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    try:
        session = open_session(conf)
    except SessionError as e:  # no router at --connect (client mode), a port in use
        print(f"ringleader relay: {e}", file=sys.stderr)
        return 1
    batcher = Batcher(session, args.id, flush=flush, swarm=args.swarm)
    gc.collect()
    gc.freeze()  # the long-lived set-up out of the collector's way (as agent.py does)
    started = time.time()
    try:
        while not stop:  # only the idle exit to watch: a wake-up every tenth of a second
            time.sleep(0.1)
            heard = batcher.last_heard
            idle = time.time() - (heard or started)
            if idle > (args.idle_exit if heard else max(120.0, args.idle_exit)):
                break
    finally:
        batcher.close()
        try:
            session.close()
        except Exception:  # noqa: BLE001
            pass
    print(f"ringleader relay {args.id}: {batcher.summary()}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
