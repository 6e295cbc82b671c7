"""The relays' batcher with two routers (ringleader.swarm.relay.Batcher, docs/swarm.md
"Redundant routers"): a burst whose window is over takes no more states, and split relays
(``ringleader router --relay K --split N``) batch only their own robots and those of a silent
relay. In one process, on the batcher's own clock (set by the test), so no timing is asserted:
only what goes into which batch."""

import threading

import pytest
import zenoh
from ringleader.swarm.relay import TAKEOVER_S, Batcher
from ringleader.transport import codec
from ringleader.transport.zenoh_link import LinkConfig, free_port, make_config
from swarm_util import Batches


class Clock:
    """The batcher's clock, moved by the test only."""

    def __init__(self, t: float) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def state(rid: int, seq: int) -> bytes:
    return codec.encode(rid, 1, seq, 0.02 * seq, float(rid), 0.0, 0.0, 0.0, 10.0, 1e9,
                        0.0, 0.0, 0.0, 0.0)


def arrived(b: Batcher, t: float, timeout: float = 10.0) -> None:
    """Wait until the batcher has taken a state at clock time t (it stamps last_heard)."""
    done = threading.Event()
    for _ in range(int(timeout / 0.01)):
        if b.last_heard == t:
            return
        done.wait(0.01)
    raise AssertionError(f"no state reached the batcher at t = {t}")


@pytest.fixture
def sessions():
    """The relay's session (listening) and a remote one connected to it (another router)."""
    port = free_port()
    ep = f"tcp/127.0.0.1:{port}"
    a = zenoh.open(make_config(LinkConfig(listen=[ep])))
    b = zenoh.open(make_config(LinkConfig(connect=[ep])))
    try:
        yield a, b
    finally:
        b.close()
        a.close()


def test_a_state_after_the_window_opens_the_next_burst_instead_of_replacing_one(sessions):
    """The timer thread may send a burst late (it waits for a CPU): the state that arrives
    after the window must not take the place of its robot's older one in that burst."""
    s, _ = sessions
    clock = Clock(100.0)
    out = Batches(s, "w", 1)
    b = Batcher(s, 1, flush=0.5, swarm="w", clock=clock)
    try:
        s.put("ringleader/w/state/1", state(1, 1))
        s.put("ringleader/w/state/2", state(2, 1))
        arrived(b, 100.0)
        clock.t = 101.0  # the window (0.5) is over; the burst is still held (the timer is late)
        s.put("ringleader/w/state/1", state(1, 2))
        first = out.wait(1)[0]
        assert dict(first) == {1: state(1, 1), 2: state(2, 1)}  # both, as sent
        clock.t = 102.0  # and the second burst's window ends: it goes too
        second = out.wait(2)[1]
        assert dict(second) == {1: state(1, 2)}
        assert b.superseded == 0 and b.forwarded == 3
    finally:
        b.close()


def until(cond, what: str, timeout: float = 10.0) -> None:
    ev = threading.Event()
    for _ in range(int(timeout / 0.01)):
        if cond():
            return
        ev.wait(0.01)
    raise AssertionError(f"not within {timeout} s: {what}")


def ids_sent(out: Batches, since: int) -> list:
    with out.cond:
        return sorted(sid for batch in list(out.got)[since:] for sid, _ in batch)


def test_split_relays_batch_their_own_robots_and_a_silent_relays(sessions):
    s, _ = sessions
    clock = Clock(100.0)
    out = Batches(s, "p", 1)
    b = Batcher(s, 1, flush=0.02, swarm="p", clock=clock, split=2)
    try:
        for rid in (1, 2, 3, 4):
            s.put(f"ringleader/p/state/{rid}", state(rid, 1))
        until(lambda: b.others == 2 and len(b._swarms["ringleader/p"].recs) == 2,
              "robots 1 and 3 held, 2 and 4 left to relay 2")
        clock.t = 100.1  # past the window: the timer sends it
        until(lambda: ids_sent(out, 0) == [1, 3], "relay 1's own robots sent")
        n = len(out.got)
        # relay 2 never heard, for longer than the takeover delay: its robots are batched here
        clock.t = 100.0 + 2 * TAKEOVER_S
        for rid in (1, 2, 3, 4):
            s.put(f"ringleader/p/state/{rid}", state(rid, 2))
        until(lambda: b.taken_over == 2, "robots 2 and 4 taken over")
        clock.t += 0.1
        until(lambda: ids_sent(out, n) == [1, 2, 3, 4], "all four sent")
        assert b.others == 2 and b.superseded == 0
    finally:
        b.close()


def test_split_relays_leave_the_robots_of_a_relay_that_is_heard(sessions):
    s, other = sessions
    clock = Clock(200.0)
    out = Batches(s, "q", 1)
    b = Batcher(s, 1, flush=0.02, swarm="q", clock=clock, split=2)
    try:
        s.put("ringleader/q/state/1", state(1, 1))  # the swarm is known to the batcher
        until(lambda: "ringleader/q" in b._swarms, "the first state")
        clock.t = 200.0 + 2 * TAKEOVER_S  # long after: relay 2 would be taken over, but
        # it speaks: put again until heard (the remote may not have the batcher's subscription
        # yet, a declaration still on its way over the new link: a put before it goes nowhere)
        def heard() -> bool:
            if b._swarms["ringleader/q"].relays_heard.get(2) == clock.t:
                return True
            other.put("ringleader/q/batch/2", codec.encode_batch([(2, state(2, 1))]))
            return False

        until(heard, "relay 2's batch heard (from the other session: a remote)")
        for rid in (1, 2, 3, 4):
            s.put(f"ringleader/q/state/{rid}", state(rid, 2))
        until(lambda: b.others == 2, "robots 2 and 4 left to relay 2")
        clock.t += 0.1
        until(lambda: ids_sent(out, 0) == [1, 1, 3], "relay 1's own robots sent")
        assert b.taken_over == 0
    finally:
        b.close()
