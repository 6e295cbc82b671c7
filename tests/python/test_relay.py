"""The relays' batcher (ringleader.swarm.relay.Batcher), in one process: one Zenoh session with no
endpoints publishes robots' states and takes the batches back (Zenoh delivers a session's own
publications to its own subscribers)."""

import contextlib
import time

import pytest
import zenoh  # a dependency: a broken install fails here instead of skipping

from ringleader.swarm.relay import Batcher
from ringleader.transport import codec
from ringleader.transport.zenoh_link import LinkConfig, make_config
from swarm_util import Batches


@pytest.fixture
def session():
    s = zenoh.open(make_config(LinkConfig()))  # no endpoints, multicast scouting off
    try:
        yield s
    finally:
        s.close()


@contextlib.contextmanager
def relay(session, swarm=None, flush=0.02, listen=(), clock=time.time):
    """A Batcher (relay 1, of `swarm` or of every swarm) and the batches of the swarms listened
    to, closed on the way out."""
    outs = {name: Batches(session, name) for name in (listen or (swarm,))}
    b = Batcher(session, 1, flush=flush, swarm=swarm, clock=clock)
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


class StoppableClock:
    """The batcher's clock: the wall clock until the test stops it at a value of its choice."""

    def __init__(self) -> None:
        self.stopped_at = None

    def __call__(self) -> float:
        return time.time() if self.stopped_at is None else self.stopped_at


def test_a_burst_goes_out_as_one_batch_once_every_known_sender_is_in(session):
    clock = StoppableClock()
    with relay(session, "a", flush=1.0, clock=clock) as (b, out):
        put_tick(session, "a", (1, 2, 3), 1)  # senders not known yet: it waits for its window
        first = out.wait(1)[0]
        assert sorted(sid for sid, _ in first) == [1, 2, 3]
        assert all(p == state(sid, 1) for sid, p in first)  # as sent, byte for byte
        # Stop the clock (at the last arrival: the senders stay known): the next burst's window
        # can then never run out, so it goes out only because its third state completes it.
        clock.stopped_at = b.last_heard
        put_tick(session, "a", (1, 2, 3), 2)
        second = out.wait(2)[1]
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


def state_v2(rid: int, seq: int) -> bytes:
    """A unicycle's state (v2: 128 bytes, its heading and lookahead)."""
    return codec.encode(rid, 1, seq, 0.02 * seq, float(rid), 0.0, 0.5, 0.0, 10.0, 1e9,
                        0.0, 0.0, 0.0, 0.0, theta=0.25 * rid, lookahead=0.2)


def test_unicycles_v2_states_go_out_in_a_batch_v2_byte_for_byte(session):
    with relay(session, "u", flush=0.03) as (b, out):
        put = session.put
        put("ringleader/u/state/1", state_v2(1, 1))
        put("ringleader/u/state/2", state_v2(2, 1))
        first = out.wait(1)[0]
        assert dict(first) == {1: state_v2(1, 1), 2: state_v2(2, 1)}  # as sent, heading kept
        # a mixed burst (a v1 and a v2 record) is one batch v2 with each record's size
        put("ringleader/u/state/1", state(1, 2))
        put("ringleader/u/state/2", state_v2(2, 2))
        second = out.wait(2)[1]
        assert dict(second) == {1: state(1, 2), 2: state_v2(2, 2)}
        assert [codec.heading_of(p, sid) is not None for sid, p in sorted(second)] == \
            [False, True]
        assert b.dropped == 0 and b.forwarded == 4


def test_a_v1_only_burst_is_still_a_batch_v1(session):
    # the paper's missions (point masses) send the bytes they always did
    raw = []
    sub = session.declare_subscriber("ringleader/p/batch/1",
                                     lambda smp: raw.append(smp.payload.to_bytes()))
    try:
        with relay(session, "p", flush=0.03) as (_b, out):
            put_tick(session, "p", (1, 2), 1)
            out.wait(1)
            # (this subscriber's callback may run after out's: wait for it, with a deadline)
            _until("the batch's bytes", lambda: raw)
        assert raw[0][2] == 1 and len(raw[0]) == 6 + 2 * (2 + codec.STATE_SIZE)
    finally:
        sub.undeclare()


def test_one_batcher_serves_each_swarm_on_its_own_key(session):
    # a router started with --relay R batches every swarm that goes through it
    with relay(session, None, listen=("s1", "s2")) as (_b, outs):
        put_tick(session, "s1", (1, 2), 1)
        put_tick(session, "s2", (7,), 1)
        assert sorted(sid for sid, _ in outs["s1"].wait(1)[0]) == [1, 2]
        assert [sid for sid, _ in outs["s2"].wait(1)[0]] == [7]


class _Payload:
    """A sample's payload the size of `n` whose bytes must never be taken."""

    def __init__(self, n: int) -> None:
        self.n = n

    def __len__(self) -> int:
        return self.n

    def to_bytes(self):
        raise AssertionError("an oversized payload was copied")


class _Sample:
    def __init__(self, key: str, n: int) -> None:
        self.key_expr, self.payload = key, _Payload(n)


def test_a_payload_of_the_wrong_size_is_dropped_before_it_is_copied(session):
    with relay(session, "big") as (b, out):
        b._on_state(_Sample("ringleader/big/state/2", 1 << 30))  # what a peer says it sent
        b._on_state(_Sample("ringleader/big/state/2", 111))
        for n in (113, 127, 129):  # neither a v1 (112) nor a v2 (128) state
            b._on_state(_Sample("ringleader/big/state/2", n))
        assert b.dropped == 5
        session.put("ringleader/big/state/2", state(2, 1))  # and the relay still works
        assert [sid for sid, _ in out.wait(1)[0]] == [2]


@pytest.fixture
def link_and_peer():
    """A robot's SwarmLink (robot 1, relayed) listening on a free port, and a plain session
    connected to it: a peer that may send anything."""
    from ringleader.transport.zenoh_link import SwarmLink, free_port

    ep = f"tcp/127.0.0.1:{free_port()}"
    link = SwarmLink("sz", 1, LinkConfig(listen=[ep]), relayed=True)
    link.set_direct(True)
    peer = zenoh.open(make_config(LinkConfig(connect=[ep])))
    try:
        yield link, peer
    finally:
        peer.close()
        link.close()


def _until(what, cond, timeout=10.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = cond()
        if v:
            return v
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def test_oversized_payloads_reach_a_robot_as_refusals_not_copies(link_and_peer):
    # Issue 9: payloads were copied out of Zenoh before their size was checked. Now a payload
    # larger than the largest valid message of its channel is counted and handed on as a small
    # stand-in, which the decoders refuse for the same reason as before.
    from ringleader.transport.zenoh_link import BATCH_MAX_BYTES

    link, peer = link_and_peer
    pre = "ringleader/sz"

    def put(key, payload):  # (a put's default, DROP, may lose one behind the 70 kB on a busy
        peer.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)  # machine)

    _until("the peer's link", lambda: put(f"{pre}/state/2", state(2, 1)) or link.drain_states())
    put(f"{pre}/state/2", state(2, 2) + b"x" * 900)
    put(f"{pre}/batch/1", b"RB" + b"\0" * BATCH_MAX_BYTES)
    put(f"{pre}/ctl/all", b'{"cmd": "heal", "pad": "' + b"x" * 70000 + b'"}')
    put(f"{pre}/state/2", state(2, 3))
    got = []
    _until("the states", lambda: got.extend(codec.decode(p, sid) for sid, p in
                                            link.drain_states()) or
           any(type(m) is codec.State and m.seq == 3 for m in got))
    got = [m for m in got if not (type(m) is codec.State and m.seq == 1)]  # the handshake's
    assert got[0] is codec.Reject.OVERSIZED and got[1].seq == 3
    assert [codec.decode_batch(b) for b in _until("the batch", link.drain_batches)] == [None]
    assert [codec.decode_control(c) for c in _until("the command", link.drain_control)] == [None]
    assert link.oversize == {"state": 1, "batch": 1, "control": 1}


def test_zenoh_drops_a_message_over_a_mebibyte_before_python_sees_it(link_and_peer):
    from ringleader.transport.zenoh_link import RX_MAX_MESSAGE_BYTES

    link, peer = link_and_peer
    pre = "ringleader/sz"
    _until("the peer's link", lambda: peer.put(f"{pre}/state/2", state(2, 1))
           or link.drain_states())
    peer.put(f"{pre}/ctl/all", b"x" * (2 * RX_MAX_MESSAGE_BYTES))
    peer.put(f"{pre}/ctl/all", codec.encode_control({"cmd": "heal"}))
    got = _until("the small command", link.drain_control)
    assert got == [codec.encode_control({"cmd": "heal"})] and link.oversize["control"] == 0


def test_routers_and_relays_stop_on_sigterm_however_the_signal_falls():
    """`ringleader router` and `ringleader relay` end (exit 0, the relay's summary printed)
    within 10 s of a SIGTERM sent at any moment of their wait loop. Their handler once called
    Event.set() on the Event the main thread was waiting on: a signal arriving while that thread
    held the Event's lock deadlocked the process (a router SIGTERM never stopped)."""
    import signal
    import subprocess
    import sys

    from ringleader.transport.zenoh_link import free_port

    procs = []
    try:
        for k in range(4):
            procs.append(("router", subprocess.Popen(
                [sys.executable, "-m", "ringleader.cli", "router", "--listen",
                 f"tcp/127.0.0.1:{free_port()}"], stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, text=True)))
            procs.append(("relay", subprocess.Popen(
                [sys.executable, "-m", "ringleader.cli", "relay", "--swarm", f"sig{k}",
                 "--id", "1", "--listen", f"tcp/127.0.0.1:{free_port()}"],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
        for what, p in procs:
            if what == "router":  # ready: its "listening on" line
                line = p.stdout.readline()
                assert "listening on" in line, (line, p.poll())
        time.sleep(1.0)  # the relays' sessions open meanwhile
        for j, (_what, p) in enumerate(procs):
            time.sleep(0.013 * j)  # signals at scattered moments of the 0.1 s poll
            p.send_signal(signal.SIGTERM)
        for what, p in procs:
            out, err = p.communicate(timeout=10)
            assert p.returncode == 0, (what, p.returncode, err[-2000:])
            if what == "relay":
                assert "ringleader relay 1:" in out, out
    finally:
        for _what, p in procs:
            if p.poll() is None:
                p.kill()
                p.communicate()
