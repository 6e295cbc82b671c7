"""The relays' batcher (ringleader.relay.Batcher), in one process: one Zenoh session with no
endpoints publishes robots' states and takes the batches back (Zenoh delivers a session's own
publications to its own subscribers)."""

import collections
import contextlib
import threading
import time

import pytest

zenoh = pytest.importorskip("zenoh")

from ringleader.relay import Batcher  # noqa: E402
from ringleader.transport import codec  # noqa: E402
from ringleader.transport.zenoh_link import LinkConfig, make_config  # noqa: E402


@pytest.fixture
def session():
    s = zenoh.open(make_config(LinkConfig()))  # no endpoints, multicast scouting off
    try:
        yield s
    finally:
        s.close()


class Batches:
    """Every batch published on ringleader/SWARM/batch/R, decoded, as it arrives."""

    def __init__(self, session, swarm: str, relay: int = 1) -> None:
        self.got: collections.deque = collections.deque()
        self.cond = threading.Condition()
        self.sub = session.declare_subscriber(f"ringleader/{swarm}/batch/{relay}", self._on)

    def _on(self, smp) -> None:
        with self.cond:
            self.got.append(codec.decode_batch(smp.payload.to_bytes()))
            self.cond.notify_all()

    def wait(self, n: int, timeout: float = 5.0) -> list:
        with self.cond:
            assert self.cond.wait_for(lambda: len(self.got) >= n, timeout), list(self.got)
            return list(self.got)


@contextlib.contextmanager
def relay(session, swarm=None, flush=0.02, listen=()):
    """A Batcher (relay 1, of `swarm` or of every swarm) and the batches of the swarms listened
    to, closed on the way out."""
    outs = {name: Batches(session, name) for name in (listen or (swarm,))}
    b = Batcher(session, 1, flush=flush, swarm=swarm)
    try:
        yield b, (outs if listen else outs[swarm])
    finally:
        b.close()


def state(rid: int, seq: int) -> bytes:
    return codec.encode(rid, 1, seq, 0.02 * seq, float(rid), 0.0, 0.0, 0.0, 10.0, 1e9,
                        0.0, 0.0, 0.0, 0.0)


def put_tick(session, swarm: str, ids, seq: int) -> None:
    for rid in ids:
        session.put(f"ringleader/{swarm}/state/{rid}", state(rid, seq))


def test_a_burst_goes_out_as_one_batch_once_every_known_sender_is_in(session):
    with relay(session, "a", flush=1.0) as (b, out):  # a long window, to tell the two apart
        put_tick(session, "a", (1, 2, 3), 1)  # senders not known yet: the window's deadline
        first = out.wait(1)[0]
        assert sorted(sid for sid, _ in first) == [1, 2, 3]
        assert all(p == state(sid, 1) for sid, p in first)  # as sent, byte for byte
        t = time.monotonic()
        put_tick(session, "a", (1, 2, 3), 2)  # now known: out as soon as the third is in
        second = out.wait(2, timeout=0.5)[1]  # well before the 1 s window would send it
        assert time.monotonic() - t < 0.5
        assert sorted(sid for sid, _ in second) == [1, 2, 3]
        assert b.forwarded == 6 and b.batches == 2 and b.dropped == 0


def test_a_missing_sender_delays_its_burst_by_the_window_only(session):
    with relay(session, "m", flush=0.03) as (_b, out):
        put_tick(session, "m", (1, 2, 3), 1)
        out.wait(1)
        put_tick(session, "m", (1, 2), 2)  # robot 3 is gone: the burst waits 30 ms, then goes
        assert sorted(sid for sid, _ in out.wait(2)[1]) == [1, 2]


def test_garbage_and_keys_naming_no_robot_are_dropped_and_counted(session):
    with relay(session, "g") as (b, out):
        session.put("ringleader/g/state/2", b"\x00" * 7)          # not 112 bytes
        session.put("ringleader/g/state/robot", state(2, 1))      # no robot id in the key
        session.put("ringleader/g/state/2", state(2, 1))
        assert [sid for sid, _ in out.wait(1)[0]] == [2]
        assert b.dropped == 2 and b.forwarded == 1


def test_one_batcher_serves_each_swarm_on_its_own_key(session):
    # a router started with --relay R batches every swarm that goes through it
    with relay(session, None, listen=("s1", "s2")) as (_b, outs):
        put_tick(session, "s1", (1, 2), 1)
        put_tick(session, "s2", (7,), 1)
        assert sorted(sid for sid, _ in outs["s1"].wait(1)[0]) == [1, 2]
        assert [sid for sid, _ in outs["s2"].wait(1)[0]] == [7]
