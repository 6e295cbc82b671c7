"""What a robot's link takes in: with ``senders`` (what ``ringleader agent`` passes, its mission's
ids) one small ring per sender instead of ``state/*``, so a flood of other ids never reaches it
and a peer at many times the rate costs a drain at most ``SENDER_RING`` samples (issue 9).

One Zenoh session without endpoints: it delivers its own publications to its own subscribers,
so the test publishes on the link's own session."""

from __future__ import annotations

import time

import zenoh  # noqa: F401 - a broken install fails here, never a skip

from ringleader.transport.zenoh_link import SENDER_RING, LinkConfig, SwarmLink

SWARM = "zl"


def drain_until(link: SwarmLink, done, timeout: float = 10.0) -> list[list]:
    """Drain every 20 ms (a control period) until ``done(all drained so far)``; the drains."""
    drains: list[list] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        drains.append(link.drain_states())
        if done([m for d in drains for m in d]):
            return drains
        time.sleep(0.02)
    raise AssertionError(f"condition not met in {timeout} s; got {drains}")


def test_a_robot_hears_its_mission_ids_and_no_other_key():
    with SwarmLink(SWARM, 1, LinkConfig(), senders=[1, 2, 3, 7]) as link:
        pubs = {k: link.session.declare_publisher(f"ringleader/{SWARM}/state/{k}")
                for k in ("2", "9", "5000", "007", "02", "x")}
        for k, pub in pubs.items():
            pub.put(k.encode())
        link.publish_state(b"own")
        got = drain_until(link, lambda ms: (2, b"2") in ms)
        flat = [m for d in got for m in d]
        time.sleep(0.2)  # anything else already sent would have come by now
        flat += link.drain_states()
        assert flat == [(2, b"2")]  # not its own, not 9 / 5000, not a non-canonical "007" or "02"


def test_a_peer_at_100x_fills_only_its_own_ring_and_the_newest_is_kept():
    with SwarmLink(SWARM, 1, LinkConfig(), senders=[2, 3]) as link:
        fast = link.session.declare_publisher(f"ringleader/{SWARM}/state/3")
        honest = link.session.declare_publisher(f"ringleader/{SWARM}/state/2")
        for i in range(500):
            fast.put(b"%d" % i)
        honest.put(b"h")
        drains = drain_until(link, lambda ms: (3, b"499") in ms and (2, b"h") in ms)
        for d in drains:
            assert sum(1 for sid, _ in d if sid == 3) <= SENDER_RING
        from_3 = [p for d in drains for sid, p in d if sid == 3]
        assert len(from_3) <= SENDER_RING + 1  # put before the first drain: one ring's worth
        assert from_3[-1] == b"499"  # the oldest are overwritten, not the newest
        assert [m for d in drains for m in d if m[0] == 2] == [(2, b"h")]


def test_an_observer_without_senders_hears_every_robot_key():
    with SwarmLink(SWARM, None, LinkConfig(), orchestrator=False) as link:
        pub = link.session.declare_publisher(f"ringleader/{SWARM}/state/5000")
        pub.put(b"a")
        deadline = time.monotonic() + 10.0
        got: list = []
        while not got and time.monotonic() < deadline:
            got = link.drain_states_raw()
            time.sleep(0.02)
        assert got == [(f"ringleader/{SWARM}/state/5000", b"a")]


def test_the_direct_fallback_of_a_relayed_robot_uses_the_same_per_id_rings():
    with SwarmLink(SWARM, 1, LinkConfig(), relayed=True, senders=[2]) as link:
        assert not link.direct
        link.set_direct(True)
        assert link.direct
        link.session.declare_publisher(f"ringleader/{SWARM}/state/4").put(b"no")
        link.session.declare_publisher(f"ringleader/{SWARM}/state/2").put(b"yes")
        got = drain_until(link, lambda ms: (2, b"yes") in ms)
        assert [m for d in got for m in d] == [(2, b"yes")]
        link.set_direct(False)
        assert not link.direct and link.drain_states() == []


def test_sender_ids_out_of_range_are_refused():
    try:
        SwarmLink(SWARM, 1, LinkConfig(), senders=[2, 70000])
    except ValueError as e:
        assert "70000" in str(e)
    else:
        raise AssertionError("senders=[2, 70000] accepted")


def _state(rid: int, seq: int, period: float = 0.02) -> bytes:
    from ringleader.transport import codec

    return codec.encode(rid, 1, seq, period * seq, float(rid), 0.0, 0.0, 0.0, 10.0, 1e9,
                        0.0, 0.0, 0.0, 0.0)


def _one_burst(puts: list) -> tuple[list, object]:
    """Put ``puts`` ((robot id, payload) in order) on the robots' state keys into relay 1 with a
    long window (0.5 s: one burst); the first batch it sends (decoded) and the relay."""
    from ringleader.swarm.relay import Batcher
    from ringleader.transport import codec

    with SwarmLink(SWARM, None, LinkConfig(), orchestrator=False) as obs:
        s = obs.session
        got: list = []
        sub = s.declare_subscriber(f"ringleader/{SWARM}/batch/1",
                                   lambda smp: got.append(codec.decode_batch(
                                       smp.payload.to_bytes())))
        b = Batcher(s, 1, flush=0.5, swarm=SWARM)
        try:
            for rid, payload in puts:
                s.put(f"ringleader/{SWARM}/state/{rid}", payload)
            deadline = time.monotonic() + 10.0
            while not got and time.monotonic() < deadline:
                time.sleep(0.02)
            assert got, "no batch"
            return got[0], b
        finally:
            b.close()
            sub.undeclare()


def test_a_robot_catching_up_has_every_tick_it_sent_back_to_back_relayed():
    """A robot two periods late sends three ticks at once: one relay burst carries all three, in
    order (with one record per robot, 1-11 % of the states at 64 robots never reached a peer)."""
    batch, b = _one_burst([(2, _state(2, 7))] + [(6, _state(6, i)) for i in (5, 6, 7)])
    assert batch == [(2, _state(2, 7))] + [(6, _state(6, i)) for i in (5, 6, 7)]
    assert b.superseded == 0 and b.forwarded == 4


def test_a_relay_burst_holds_the_newest_states_of_a_peer_at_100x_per_robot_times_only():
    from ringleader.swarm.relay import PER_ROBOT

    batch, b = _one_burst([(6, _state(6, i, 0.0002)) for i in range(1, 101)]
                          + [(2, _state(2, 1, 0.0002))])
    assert PER_ROBOT == 3
    assert sorted(sid for sid, _ in batch) == [2, 6, 6, 6]
    # the newest three, oldest first, byte for byte
    assert [m for sid, m in batch if sid == 6] == [_state(6, i, 0.0002) for i in (98, 99, 100)]
    assert b.superseded == 97 and b.forwarded == 4


def _v2(rid: int, seq: int) -> bytes:
    from ringleader.transport import codec

    return codec.encode(rid, 1, seq, 0.02 * seq, float(rid), 0.0, 0.3, 0.1, 10.0, 1e9,
                        0.0, 0.0, 0.0, 0.0, theta=0.5, lookahead=0.2)


def test_a_v2_state_and_the_largest_v2_batch_pass_the_caps_and_one_byte_more_is_refused():
    # A unicycle says 128-byte states (v2); a relay batches up to BATCH_MAX of them with their
    # sizes (batch v2). Both reach the robot as sent; a payload one byte longer is counted and
    # handed on as the stand-in the decoders refuse.
    from ringleader.transport import codec
    from ringleader.transport.zenoh_link import (BATCH_MAX_BYTES, OVERSIZED_STATE,
                                                 STATE_MAX_BYTES)

    state = _v2(2, 1)
    assert len(state) == codec.STATE_SIZE_V2 == STATE_MAX_BYTES
    big = codec.encode_batch([(2, _v2(2, k + 1)) for k in range(codec.BATCH_MAX)])
    assert big[2] == 2 and len(big) == BATCH_MAX_BYTES  # the largest valid batch, exactly
    too_long = state + b"\0"  # 129 bytes
    assert codec.decode(too_long, 2) is codec.Reject.OVERSIZED
    with SwarmLink(SWARM, 1, LinkConfig(), relayed=True, senders=[2]) as link:
        link.set_direct(True)
        pub = link.session.declare_publisher(f"ringleader/{SWARM}/state/2")
        pub.put(state)
        pub.put(too_long)
        got = [m for d in drain_until(link, lambda ms: len(ms) >= 2) for m in d]
        assert got == [(2, state), (2, OVERSIZED_STATE)]
        assert codec.decode(got[1][1], 2) is codec.Reject.OVERSIZED  # as the 129 bytes were
        bpub = link.session.declare_publisher(f"ringleader/{SWARM}/batch/1")
        bpub.put(big)
        bpub.put(big + b"\0")
        deadline = time.monotonic() + 10.0
        batches: list = []
        while len(batches) < 2 and time.monotonic() < deadline:
            batches += link.drain_batches()
            time.sleep(0.02)
        assert len(batches) == 2 and batches[0] == big
        assert codec.decode_batch(batches[1]) is None  # refused whole, not copied
        recs = codec.decode_batch(batches[0])
        assert len(recs) == codec.BATCH_MAX and recs[-1] == (2, _v2(2, codec.BATCH_MAX))
        assert link.oversize == {"state": 1, "batch": 1, "control": 0}
