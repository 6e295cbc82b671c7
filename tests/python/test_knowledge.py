"""What one robot knows of the others (ringleader.transport.knowledge.PeerTable)."""

import json
import math
import random

import numpy as np
import pytest

from ringleader.transport import codec
from ringleader.transport.codec import Reject, State, decode, encode
from ringleader.transport.impair import ImpairmentConfig, LinkSpec, ReceivePath
from ringleader.transport.knowledge import PeerTable


def st(id, inc=1, seq=1, x=0.0, y=0.0, q=10.0, r_min=math.inf, status=0, lx=0.0, ly=0.0,
       lvx=0.0, lvy=0.0, t=0.0):
    m = decode(encode(id, inc, seq, t, x, y, 0.0, 0.0, q, r_min, lx, ly, lvx, lvy, status), id)
    assert type(m) is State
    return m


def test_accepts_in_order_and_keeps_last_state_and_receipt_time():
    pt = PeerTable(1, silent_timeout=1.0)
    assert pt.accept(st(2, seq=1, x=1.0), 0.0)
    assert pt.accept(st(2, seq=2, x=2.0), 0.02)
    assert pt.get(2).x == 2.0 and pt.received_at(2) == 0.02
    assert pt.known() == [2] and 2 in pt and len(pt) == 1


def test_duplicate_and_older_seq_rejected_as_replayed():
    pt = PeerTable(1, 1.0)
    assert pt.accept(st(2, seq=5, x=5.0), 0.0)
    assert not pt.accept(st(2, seq=5, x=99.0), 0.01)   # duplicate
    assert pt.last_reject is Reject.REPLAYED
    assert not pt.accept(st(2, seq=3, x=3.0), 0.02)    # reordered older
    assert pt.get(2).x == 5.0 and pt.received_at(2) == 0.0
    assert pt.accept(st(2, seq=9, x=9.0), 0.03)        # gaps are fine
    s = pt.stats()
    assert s["rejected"] == {"replayed": 2} and s["peers"]["2"]["replayed"] == 2
    assert s["peers"]["2"]["accepted"] == 2


def test_impaired_stream_never_used_twice_or_backwards():
    # duplicates, reordering and loss from a real ReceivePath: accepted seqs strictly increase
    cfg = ImpairmentConfig(default=LinkSpec(loss=0.1, latency="10ms", jitter="30ms",
                                            duplicate=0.2, reorder=0.2), seed=12)
    rp = ReceivePath(1, cfg)
    pt = PeerTable(1, 1.0)
    accepted = []
    seen = 0
    for k in range(1, 3001):
        t = k * 0.02
        rp.offer(2, encode(2, 1, k, t, float(k), 0, 0, 0, 1, math.inf, 0, 0, 0, 0), t)
        for sender, payload in rp.ready(t):
            seen += 1
            m = decode(payload, sender)
            if pt.accept(m, t):
                accepted.append(m.seq)
    assert accepted == sorted(set(accepted))
    assert seen > len(accepted) > 1000
    assert pt.stats()["rejected"]["replayed"] == seen - len(accepted)


def test_new_incarnation_replaces_peer_and_old_incarnation_rejected():
    pt = PeerTable(1, 1.0)
    assert pt.accept(st(2, inc=10, seq=500, x=1.0, status=1), 0.0)
    assert pt.accept(st(2, inc=11, seq=1, x=-1.0), 0.1)          # restart: seq starts over
    assert pt.get(2).incarnation == 11 and pt.get(2).x == -1.0 and pt.get(2).status == 0
    assert pt.received_at(2) == 0.1
    assert not pt.accept(st(2, inc=10, seq=501, x=7.0), 0.2)     # the old process, late
    assert pt.last_reject is Reject.REPLAYED
    assert pt.get(2).x == -1.0
    assert pt.stats()["peers"]["2"]["restarts"] == 1


def test_own_id_rejected_as_self():
    pt = PeerTable(3, 1.0)
    assert not pt.accept(st(3), 0.0)
    assert pt.last_reject is Reject.SELF and len(pt) == 0
    assert pt.stats()["rejected"] == {"self": 1}


def test_forget_and_watermark_survives():
    pt = PeerTable(1, 1.0)
    pt.accept(st(2, seq=7), 0.0)
    assert pt.forget(2, "liveliness") and 2 not in pt
    assert not pt.forget(2, "liveliness")
    assert not pt.accept(st(2, seq=7), 0.1)   # a late copy cannot resurrect it
    assert 2 not in pt
    assert pt.accept(st(2, seq=8), 0.2)       # newer (e.g. partition healed): back
    assert 2 in pt
    assert pt.stats()["forgotten"] == {"liveliness": 1}


def test_expire_drops_silent_peers_by_receiver_clock():
    pt = PeerTable(1, silent_timeout=0.5)
    pt.accept(st(2, t=1000.0), 0.0)            # sender's clock is irrelevant
    pt.accept(st(3), 0.4)
    assert pt.expire(0.5) == []                # exactly at the timeout: kept
    assert pt.expire(0.51) == [2]
    assert pt.known() == [3]
    assert pt.expire(10.0) == [3] and len(pt) == 0
    assert pt.stats()["forgotten"] == {"expired": 2}


def test_leaving_forgets_at_once():
    pt = PeerTable(1, 1.0)
    pt.accept(st(2, seq=1), 0.0)
    assert pt.accept(st(2, seq=2, status=codec.STATUS_LEAVING), 0.1)
    assert 2 not in pt and pt.neighbours_array(0.1).shape == (0, 5)
    assert not pt.accept(st(2, seq=1), 0.2)    # delayed earlier message: still gone
    assert 2 not in pt
    assert pt.accept(st(2, seq=3, status=codec.STATUS_LEAVING), 0.3)  # repeated: harmless
    assert 2 not in pt
    assert pt.accept(st(2, inc=2, seq=1), 0.4)  # rejoin as a new process
    assert 2 in pt
    assert pt.stats()["forgotten"] == {"leaving": 1}


def test_neighbours_array_shape_dtype_values_sorted_sample_and_hold():
    pt = PeerTable(1, silent_timeout=1.0)
    a = pt.neighbours_array(0.0)
    assert a.shape == (0, 5) and a.dtype == np.float64
    pt.accept(st(5, x=5.0, y=-5.0, q=2.0, r_min=0.3), 0.0)
    pt.accept(st(2, x=2.0, y=-2.0, q=0.0), 0.0)
    pt.accept(st(9, x=9.0, y=-9.0, q=1.0, status=codec.STATUS_FROZEN), 0.0)
    a = pt.neighbours_array(0.5)
    assert a.shape == (3, 5) and a.dtype == np.float64 and a.flags.c_contiguous
    np.testing.assert_array_equal(a, [
        [2.0, -2.0, 0.0, math.inf, 1.0],
        [5.0, -5.0, 2.0, 0.3, 1.0],
        [9.0, -9.0, 1.0, math.inf, 0.0],        # frozen: active 0
    ])
    # velocity is not used to extrapolate: the same rows later
    np.testing.assert_array_equal(pt.neighbours_array(0.9), a)
    # silent peers are left out even before expire()
    pt.accept(st(2, seq=2, x=2.5, y=-2.0, q=0.0), 0.8)
    np.testing.assert_array_equal(pt.neighbours_array(1.5), [[2.5, -2.0, 0.0, math.inf, 1.0]])
    assert pt.known() == [2, 5, 9]


def test_frozen_peer_has_active_zero_and_unfreezes():
    pt = PeerTable(1, 1.0)
    pt.accept(st(2, seq=1, status=codec.STATUS_FROZEN), 0.0)
    assert pt.neighbours_array(0.0)[0, 4] == 0.0
    assert pt.leader_copies(0.0) == []
    pt.accept(st(2, seq=2, status=codec.STATUS_ACTIVE), 0.1)
    assert pt.neighbours_array(0.1)[0, 4] == 1.0


def test_leader_copies_of_active_peers_with_age():
    pt = PeerTable(1, 1.0)
    pt.accept(st(3, lx=1.0, ly=2.0, lvx=3.0, lvy=4.0), 0.25)
    pt.accept(st(2, lx=-1.0, ly=-2.0, lvx=-3.0, lvy=-4.0), 0.5)
    pt.accept(st(4, lx=9.0, status=codec.STATUS_FROZEN), 0.5)
    assert pt.leader_copies(1.0) == [(-1.0, -2.0, -3.0, -4.0, 0.5), (1.0, 2.0, 3.0, 4.0, 0.75)]
    # without now: the latest time the table saw (0.5)
    assert pt.leader_copies() == [(-1.0, -2.0, -3.0, -4.0, 0.0), (1.0, 2.0, 3.0, 4.0, 0.25)]
    assert [c[0] for c in pt.leader_copies(1.3)] == [-1.0]  # 3 is silent by then


def test_ages_and_stats_json():
    pt = PeerTable(1, 1.0)
    pt.accept(st(2), 0.0)
    pt.accept(st(3), 0.5)
    pt.count_reject(Reject.MALFORMED)
    pt.count_reject(Reject.SPOOFED)
    pt.count_reject(Reject.SPOOFED)
    pt.count_reject("undecodable_key")
    assert pt.ages(1.0) == {2: 1.0, 3: 0.5}
    s = pt.stats(1.0)
    json.dumps(s)
    assert s["rejected"] == {"malformed": 1, "spoofed": 2, "undecodable_key": 1}
    assert s["accepted"] == 2 and s["known"] == 2
    assert s["peers"]["2"]["age"] == 1.0 and s["peers"]["3"]["live"] is True


def test_randomized_replay_property():
    # any interleaving of duplicates, reorderings and restarts: per peer, accepted
    # (incarnation, seq) strictly increase, and the table holds the newest accepted one
    rng = random.Random(99)
    pt = PeerTable(1, 1e9)
    sent = []
    for inc in (1, 2, 3):
        for seq in range(1, 60):
            for pid in (2, 3):
                sent.append(st(pid, inc=inc, seq=seq, x=inc * 1000 + seq))
    msgs = []
    for m in sent:
        msgs.append(m)
        if rng.random() < 0.3:
            msgs.append(m)
    for i in range(len(msgs)):  # local reordering
        j = min(len(msgs) - 1, i + rng.randrange(5))
        msgs[i], msgs[j] = msgs[j], msgs[i]
    last = {}
    for k, m in enumerate(msgs):
        if pt.accept(m, float(k)):
            assert (m.incarnation, m.seq) > last.get(m.id, (0, 0))
            last[m.id] = (m.incarnation, m.seq)
        got = pt.get(m.id)
        if got is not None:
            assert (got.incarnation, got.seq) == last[m.id]
    assert last == {2: (3, 59), 3: (3, 59)}  # the newest of each peer was accepted (not vacuous)


def test_silent_timeout_must_be_positive():
    with pytest.raises(ValueError):
        PeerTable(1, 0.0)
