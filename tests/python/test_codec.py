"""State messages v1 and v2, relay batches and control messages (ringleader.transport.codec)."""

import json
import math
import random
import struct
import time

import pytest

from ringleader.transport import codec
from ringleader.transport.codec import Reject, State, decode, encode

FIELDS = dict(id=7, incarnation=123456, seq=99, t=12.5, x=1.25, y=-2.5, vx=0.125, vy=-0.0625,
              q=10.0, r_min=0.75, lx=3.0, ly=4.0, lvx=-0.5, lvy=0.25, status=1,
              wall=1.7e9 + 0.123456)


def valid(**over):
    f = dict(FIELDS, **over)
    return encode(**f)


def patch(b: bytes, offset: int, fmt: str, value) -> bytes:
    out = bytearray(b)
    struct.pack_into("<" + fmt, out, offset, value)
    return bytes(out)


def test_layout_is_112_bytes_little_endian_at_documented_offsets():
    b = valid()
    assert len(b) == codec.STATE_SIZE == 112
    assert b[0:2] == b"RL" and b[2] == 1 and b[3] == 1
    assert struct.unpack_from("<H", b, 4)[0] == 7
    assert struct.unpack_from("<H", b, 6)[0] == 0
    assert struct.unpack_from("<I", b, 8)[0] == 123456
    assert struct.unpack_from("<I", b, 12)[0] == 99
    names = ["t", "x", "y", "vx", "vy", "q", "r_min", "lx", "ly", "lvx", "lvy", "wall"]
    for k, name in enumerate(names):
        assert struct.unpack_from("<d", b, 16 + 8 * k)[0] == FIELDS[name], name


def test_round_trip_every_field_exactly():
    m = decode(valid(), 7)
    assert type(m) is State
    for name, value in FIELDS.items():
        assert getattr(m, name) == value, name
    assert m.flags == 0 and m.magic == b"RL" and m.version == 1
    assert m == State(b"RL", 1, 1, 7, 0, 123456, 99, *(FIELDS[k] for k in (
        "t", "x", "y", "vx", "vy", "q", "r_min", "lx", "ly", "lvx", "lvy", "wall")))


def test_round_trip_extremes():
    b = encode(65535, 0xFFFFFFFF, 0xFFFFFFFF, -1e308, 1e308, 5e-324, -0.0, 0.0, 0.0, math.inf,
               1e308, 1e308, 1e308, 1e308, status=2, wall=0.0)
    m = decode(b, 65535)
    assert type(m) is State
    assert (m.id, m.incarnation, m.seq, m.status) == (65535, 0xFFFFFFFF, 0xFFFFFFFF, 2)
    assert m.t == -1e308 and m.x == 1e308 and m.r_min == math.inf and m.q == 0.0
    assert math.copysign(1.0, m.vx) == -1.0


def test_defaults_status_active_wall_zero():
    m = decode(encode(1, 1, 1, 0, 0, 0, 0, 0, 0, math.inf, 0, 0, 0, 0))
    assert m.status == codec.STATUS_ACTIVE and m.wall == 0.0


def test_key_id_none_skips_spoof_check():
    assert type(decode(valid(), None)) is State


def test_truncated_and_oversized():
    b = valid()
    assert decode(b"", 7) is Reject.TRUNCATED
    assert decode(b[:111], 7) is Reject.TRUNCATED
    assert decode(b + b"\0", 7) is Reject.OVERSIZED
    assert decode(b * 2, 7) is Reject.OVERSIZED


@pytest.mark.parametrize("offset,fmt,value", [
    (0, "2s", b"LR"),        # magic
    (2, "B", 0),             # version 0
    (2, "B", 3),             # unknown newer version
    (3, "B", 4),             # status (0..3 are defined)
    (3, "B", 255),
    (4, "H", 0),             # id 0
    (6, "H", 1),             # reserved flags
    (6, "H", 0x8000),
])
def test_malformed_header(offset, fmt, value):
    assert decode(patch(valid(), offset, fmt, value), None) is Reject.MALFORMED


def test_negative_charge_and_radius_are_malformed():
    assert decode(valid(q=-1e-300), 7) is Reject.MALFORMED
    assert decode(valid(r_min=-0.5), 7) is Reject.MALFORMED
    assert type(decode(valid(q=-0.0), 7)) is State  # -0.0 >= 0


@pytest.mark.parametrize("name", ["t", "x", "y", "vx", "vy", "q", "lx", "ly", "lvx", "lvy", "wall"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nonfinite_fields(name, bad):
    assert decode(valid(**{name: bad}), 7) is Reject.NONFINITE


def test_r_min_plus_inf_allowed_nan_and_minus_inf_not():
    assert decode(valid(r_min=math.inf), 7).r_min == math.inf
    assert decode(valid(r_min=math.nan), 7) is Reject.NONFINITE
    assert decode(valid(r_min=-math.inf), 7) is Reject.NONFINITE


def test_huge_finite_values_whose_sum_overflows_are_accepted():
    m = decode(valid(t=1e308, x=1e308, y=1e308, lx=-1e308, ly=-1e308, lvx=-1e308), 7)
    assert type(m) is State and m.x == 1e308


def test_signalling_nan_payload_bits_rejected():
    b = patch(valid(), 24, "Q", 0x7FF0000000000001)  # x = sNaN
    assert decode(b, 7) is Reject.NONFINITE


def test_spoofed_when_payload_id_differs_from_key():
    assert decode(valid(), 8) is Reject.SPOOFED
    assert decode(valid(), 0) is Reject.SPOOFED  # a key that named no robot: pass 0


def test_check_order_size_header_spoof_values():
    b = valid(x=math.nan)
    assert decode(b, 8) is Reject.SPOOFED
    assert decode(patch(b, 6, "H", 1), 8) is Reject.MALFORMED
    assert decode(b[:100], 8) is Reject.TRUNCATED


def test_bytes_like_inputs_and_non_bytes_never_raise():
    b = valid()
    assert type(decode(bytearray(b), 7)) is State
    assert type(decode(memoryview(b), 7)) is State
    for junk in (None, 5, 3.5, "x" * 112, ["a"] * 112, object(), memoryview(b).cast("d")):
        assert isinstance(decode(junk, 7), Reject)


def test_fuzz_random_bytes_never_raise():
    rng = random.Random(20140101)
    seen = set()
    for _ in range(20000):
        n = rng.choice([0, 1, 2, 50, 111, 112, 112, 112, 113, 200, rng.randrange(300)])
        b = bytes(rng.getrandbits(8) for _ in range(n))
        r = decode(b, rng.choice([None, 1, 7]))
        assert type(r) is State or isinstance(r, Reject)
        seen.add(r if isinstance(r, Reject) else "state")
    assert {Reject.TRUNCATED, Reject.OVERSIZED, Reject.MALFORMED} <= seen


def test_fuzz_mutations_of_valid_messages_never_raise_and_results_are_consistent():
    rng = random.Random(7)
    base = valid(status=0)
    counts = {}
    for _ in range(30000):
        b = bytearray(base)
        for _ in range(rng.randrange(1, 4)):
            kind = rng.randrange(4) if b else 3
            if kind == 0:  # flip a bit
                i = rng.randrange(len(b))
                b[i] ^= 1 << rng.randrange(8)
            elif kind == 1:  # random byte
                b[rng.randrange(len(b))] = rng.getrandbits(8)
            elif kind == 2 and len(b) == 112:  # a float field set to a special value
                off = 16 + 8 * rng.randrange(12)
                struct.pack_into("<d", b, off, rng.choice(
                    [math.nan, math.inf, -math.inf, -1.0, 1e308, -1e308, 0.0, -0.0]))
            elif kind >= 2:  # truncate / extend
                if b and rng.random() < 0.5:
                    del b[rng.randrange(len(b)):]
                else:
                    b += bytes(rng.randrange(1, 8))
        r = decode(bytes(b), 7)
        assert type(r) is State or isinstance(r, Reject)
        if type(r) is State:  # whatever is accepted is valid
            assert r.id == 7 and r.flags == 0 and r.status in (0, 1, 2, 3) and r.q >= 0.0
            assert all(math.isfinite(getattr(r, f)) for f in
                       ("t", "x", "y", "vx", "vy", "q", "lx", "ly", "lvx", "lvy", "wall"))
            assert r.r_min >= 0.0
            assert decode(encode(r.id, r.incarnation, r.seq, r.t, r.x, r.y, r.vx, r.vy, r.q,
                                 r.r_min, r.lx, r.ly, r.lvx, r.lvy, r.status, r.wall), 7) == r
        key = r if isinstance(r, Reject) else "state"
        counts[key] = counts.get(key, 0) + 1
    for reason in (Reject.TRUNCATED, Reject.OVERSIZED, Reject.MALFORMED, Reject.NONFINITE,
                   Reject.SPOOFED, "state"):
        assert counts.get(reason, 0) > 100, (reason, counts)


def test_encode_rejects_out_of_range_integers():
    with pytest.raises(struct.error):
        encode(70000, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    with pytest.raises(struct.error):
        encode(1, -1, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)


# -- keys --------------------------------------------------------------------------------------

def test_keys():
    p = codec.swarm_prefix("alpha")
    assert p == "ringleader/alpha"
    assert codec.key_for(p, 12) == "ringleader/alpha/state/12"
    assert codec.key_for(p, 12, "alive") == "ringleader/alpha/alive/12"
    assert codec.key_for(p, 3, "ctl") == "ringleader/alpha/ctl/3"
    assert codec.key_for(p, "all", "ctl") == "ringleader/alpha/ctl/all"
    for bad in (0, 65536, -1, True, "3", 2.0):
        with pytest.raises(ValueError):
            codec.key_for(p, bad)
    for bad in ("", "a/b", "a*", "$x", "a?", "#", " a"):
        with pytest.raises(ValueError):
            codec.swarm_prefix(bad)


def test_id_from_key():
    f = codec.id_from_key
    assert f("ringleader/alpha/state/12") == 12
    assert f("ringleader/alpha/state/65535") == 65535
    assert f("ringleader/alpha/state/12", prefix="ringleader/alpha/state") == 12
    assert f("ringleader/beta/state/12", prefix="ringleader/alpha/state") is None
    assert f("12") == 12
    assert f("12", prefix="ringleader/alpha/state") is None
    for garbage in ("", "/", "ringleader/alpha/state/", "ringleader/alpha/state/0",
                    "ringleader/alpha/state/012", "ringleader/alpha/state/65536",
                    "ringleader/alpha/state/-3", "ringleader/alpha/state/+3",
                    "ringleader/alpha/state/3a", "ringleader/alpha/state/ 3",
                    "ringleader/alpha/state/\u0663", "ringleader/alpha/state/123456",
                    "ringleader/alpha/ctl/all", None, 12, b"x/12"):
        assert f(garbage) is None, garbage


def test_id_from_key_round_trips_key_for():
    p = codec.swarm_prefix("s")
    for i in (1, 9, 10, 99, 100, 4096, 65535):
        assert codec.id_from_key(codec.key_for(p, i)) == i


# -- control -----------------------------------------------------------------------------------

def test_control_round_trip():
    msgs = [
        {"cmd": "freeze"}, {"cmd": "unfreeze"}, {"cmd": "heal"}, {"cmd": "leave"},
        {"cmd": "partition", "groups": [[1, 2], [3]], "oneway": True},
        {"cmd": "impair", "spec": {"default": {"loss": 0.1, "latency": "20ms"}, "seed": 3}},
    ]
    for m in msgs:
        b = codec.encode_control(m)
        assert isinstance(b, bytes)
        assert codec.decode_control(b) == m
        assert codec.check_control(m) is None


def test_control_garbage_is_none():
    big = json.dumps({"cmd": "heal", "pad": "x" * (64 * 1024)}).encode()
    for junk in (b"", b"\xff\xfe", b"null", b"[1,2]", b'"cmd"', b"{}", b'{"cmd": 3}',
                 b'{"cmd": null}', b"{", b'{"cmd":"heal","x":NaN}', b'{"cmd":"heal","x":Infinity}',
                 b"[" * 100000 + b"]" * 100000, big, None, 17, "{\"cmd\":\"heal\"}" * 0):
        assert codec.decode_control(junk) is None, junk[:40] if isinstance(junk, bytes) else junk


def test_control_size_limit_boundary():
    m = {"cmd": "heal", "pad": ""}
    overhead = len(codec.encode_control(m))
    m["pad"] = "x" * (codec.CONTROL_MAX_BYTES - overhead)
    b = codec.encode_control(m)
    assert len(b) == codec.CONTROL_MAX_BYTES and codec.decode_control(b) == m
    m["pad"] += "x"
    with pytest.raises(ValueError):
        codec.encode_control(m)


def test_control_fuzz_never_raises():
    rng = random.Random(3)
    base = codec.encode_control({"cmd": "partition", "groups": [[1, 2], [3]], "oneway": False})
    for _ in range(5000):
        b = bytearray(base)
        for _ in range(rng.randrange(1, 4)):
            b[rng.randrange(len(b))] = rng.getrandbits(8)
        r = codec.decode_control(bytes(b))
        assert r is None or (isinstance(r, dict) and isinstance(r["cmd"], str))
        if r is not None:
            assert codec.check_control(r) is None or isinstance(codec.check_control(r), str)


def test_encode_control_refuses_bad_messages():
    for bad in ({}, {"cmd": 1}, [], {"cmd": "impair", "spec": {"x": math.nan}},
                {"cmd": "heal", "o": object()}):
        with pytest.raises(ValueError):
            codec.encode_control(bad)


def test_check_control_reasons():
    assert "unknown" in codec.check_control({"cmd": "dance"})
    assert codec.check_control({"cmd": "impair"}) is not None
    assert codec.check_control({"cmd": "partition", "groups": [[1], [1]]}) is not None
    assert codec.check_control({"cmd": "partition", "groups": [[0]]}) is not None
    assert codec.check_control({"cmd": "partition", "groups": [[1]], "oneway": "yes"}) is not None
    assert codec.check_control({"cmd": "partition", "groups": [[True]]}) is not None
    assert codec.check_control({"cmd": "partition", "groups": []}) is None  # same as heal


def test_pure_python_modules_do_not_import_zenoh():
    import os
    import subprocess
    import sys

    import ringleader

    code = ("import sys, ringleader.transport as t, ringleader.transport.codec, "
            "ringleader.transport.impair, ringleader.transport.knowledge; "
            "assert 'zenoh' not in sys.modules and 'ringleader._core' not in sys.modules")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [os.path.dirname(os.path.dirname(ringleader.__file__)), env.get("PYTHONPATH", "")])
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=60)


# -- check_control: the one complete check of a control message ----------------------------------

NOW = 1.7e9


def test_start_t0_must_be_finite_and_within_a_day_of_the_receivers_clock():
    ok = {"cmd": "start", "t0": NOW + 2.0}
    assert codec.check_control(ok, now_wall=NOW) is None
    assert codec.check_control({"cmd": "start", "t0": NOW - 86400}, now_wall=NOW) is None
    for t0 in (NOW + 86400.5, NOW - 1e6, 0, 1e308, 10 ** 400, math.nan, math.inf, True, "1.7e9",
               None):
        why = codec.check_control({"cmd": "start", "t0": t0}, now_wall=NOW)
        assert why is not None and "t0" in why and "\n" not in why, t0
    # without now_wall: the receiver's clock is read
    assert codec.check_control({"cmd": "start", "t0": time.time() + 1.0}) is None
    assert codec.check_control({"cmd": "start", "t0": NOW - 365 * 86400.0}) is not None


def _impair(spec):
    return codec.check_control({"cmd": "impair", "spec": spec}, now_wall=NOW)


@pytest.mark.parametrize("spec,field", [
    ({"default": {"loss": 2}}, "spec.default.loss"),
    ({"default": {"loss": 10 ** 400}}, "spec.default.loss"),    # from_dict: OverflowError
    ({"default": {"duplicate": "150%"}}, "spec.default.duplicate"),
    ({"default": {"reorder": True}}, "spec.default.reorder"),
    ({"default": {"latency": -0.001}}, "spec.default.latency"),
    ({"default": {"latency": 10 ** 400}}, "spec.default.latency"),  # from_dict: OverflowError
    ({"default": {"latency": "1e400s"}}, "spec.default.latency"),
    ({"default": {"latency": 86400.5}}, "spec.default.latency"),  # from_dict takes it
    ({"default": {"jitter": "2e5s"}}, "spec.default.jitter"),     # from_dict takes it
    ({"default": {"jitter": [1]}}, "spec.default.jitter"),
    ({"default": {"delay": 0.1}}, "spec.default"),
    ({"default": []}, "spec.default"),
    ({"default": None}, "spec.default"),
    ({"default": {"burst": {"p_enter": 0.1}}}, "spec.default.burst.p_exit"),
    ({"default": {"burst": {"p_enter": 0.1, "p_exit": 7}}}, "spec.default.burst.p_exit"),
    ({"default": {"burst": {"p_enter": 0.1, "p_exit": 0.5, "p_stay": 1}}},
     "spec.default.burst"),
    ({"default": {"burst": False}}, "spec.default.burst"),
    ({"links": {"1->70000": {"loss": 0.1}}}, "spec.links"),
    ({"links": {"01->2": {}}}, "spec.links"),                   # not how a link is written
    ({"links": {"1-2": {}}}, "spec.links"),
    ({"links": {"1->2": {"loss": -1}}}, "spec.links.1->2.loss"),
    ({"links": {"1->2": "lossy"}}, "spec.links.1->2"),
    ({"links": [1, 2]}, "spec.links"),
    ({"skew": {"3": 1e308}}, "spec.skew.3"),                    # from_dict takes it
    ({"skew": {"3": 10 ** 400}}, "spec.skew.3"),                # from_dict: OverflowError
    ({"skew": {"3": "-86401s"}}, "spec.skew.3"),
    ({"skew": {"3": "--1s"}}, "spec.skew.3"),
    ({"skew": {"3": None}}, "spec.skew.3"),
    ({"skew": {"70000": 0.1}}, "spec.skew"),
    ({"skew": {"\u0663": 0.1}}, "spec.skew"),                   # a digit, not an ASCII one
    ({"skew": 0.1}, "spec.skew"),
    ({"seed": -1}, "spec.seed"),
    ({"seed": 2 ** 64}, "spec.seed"),                           # SeedSequence takes it, slowly
    ({"seed": 1.0}, "spec.seed"),
    ({"seed": True}, "spec.seed"),
    ({"bogus": 1}, "spec"),
])
def test_impair_spec_every_value_checked_with_its_field_named(spec, field):
    why = _impair(spec)
    assert why is not None and why.startswith(f"impair: {field}"), why
    assert "\n" not in why and len(why) < 200


def test_impair_spec_values_check_control_passes_are_taken_by_from_dict():
    from ringleader.transport.impair import ImpairmentConfig

    spec = {"default": {"loss": "5%", "latency": "20ms", "jitter": 0.005, "duplicate": 0,
                        "reorder": 1, "burst": {"p_enter": 0, "p_exit": 1.0, "loss_good": 0.1}},
            "links": {"1->2": {"loss": 0.5, "burst": None}, "65535->3": {"latency": "86400s"}},
            "skew": {"3": "-15ms", "4": 86400, "5": "- 1s"}, "seed": 2 ** 64 - 1}
    assert _impair(spec) is None
    cfg = ImpairmentConfig.from_dict(spec)
    assert cfg.links[(65535, 3)].latency == 86400.0 and cfg.skew[5] == -1.0
    assert _impair({}) is None and ImpairmentConfig.from_dict({}) == ImpairmentConfig()


def test_partition_bounds():
    assert codec.check_control({"cmd": "partition", "groups": [[i] for i in range(1, 1025)]},
                               now_wall=NOW) is None
    assert "1024 groups" in codec.check_control(
        {"cmd": "partition", "groups": [[i] for i in range(1, 1026)]}, now_wall=NOW)
    all_ids = list(range(1, 65536))
    assert codec.check_control({"cmd": "partition", "groups": [all_ids[:100], all_ids[100:]]},
                               now_wall=NOW) is None
    assert "65535 robot ids" in codec.check_control(
        {"cmd": "partition", "groups": [all_ids, [1]]}, now_wall=NOW)
    for groups in ([[0]], [[65536]], [[1], [2, "3"]], [[1, 1.0]], [{"a": 1}], {"a": [1]}, "1"):
        why = codec.check_control({"cmd": "partition", "groups": groups}, now_wall=NOW)
        assert why is not None and why.startswith("partition") and "\n" not in why, groups


def test_commands_without_fields_pass_with_extra_keys_and_odd_commands_do_not_raise():
    for cmd in ("freeze", "unfreeze", "heal", "leave"):
        assert codec.check_control({"cmd": cmd, "from_a_newer_orchestrator": [1]}) is None
    for msg in ({"cmd": [1]}, {"cmd": {"a": 1}}, {"cmd": None}, {}, {"cmd": "x" * 10000}):
        why = codec.check_control(msg)
        assert why.startswith("unknown command") and len(why) < 100
    assert codec.check_control([1, 2]) is not None


# --- state message v2 (a unicycle's heading and look-ahead distance) ---------------------------


def valid2(**over):
    f = dict(dict(FIELDS, theta=-2.5, lookahead=0.2), **over)
    return encode(**f)


def test_v2_layout_is_v1_then_theta_and_lookahead():
    b = valid2()
    assert len(b) == codec.STATE_SIZE_V2 == 128
    assert b[2] == 2
    assert b[3:112] == valid()[3:112]  # every v1 field where v1 has it
    assert struct.unpack_from("<dd", b, 112) == (-2.5, 0.2)
    m = decode(b, 7)
    # v2 decodes to the same State as v1 (its v1 fields: every reader of v1 reads v2), with
    # version 2; the heading is heading_of()'s
    assert type(m) is State and m.version == 2 and m[3:] == decode(valid(), 7)[3:]
    assert codec.heading_of(b, 7) == (-2.5, 0.2)
    assert codec.heading_of(valid(), 7) is None  # v1 has none
    assert codec.heading_of(b, 8) is None  # refused (spoofed): nothing of it is used


def test_v2_checks():
    b = valid2()
    assert decode(b[:127], 7) is Reject.TRUNCATED
    assert decode(b[:112], 7) is Reject.TRUNCATED  # a v2 header on v1's size
    assert decode(b + b"\0", 7) is Reject.OVERSIZED
    assert decode(patch(b, 2, "B", 1), 7) is Reject.OVERSIZED  # 128 bytes saying v1
    assert decode(b, 8) is Reject.SPOOFED
    for off in (112, 120):
        for bad in (math.nan, math.inf, -math.inf):
            assert decode(patch(b, off, "d", bad), 7) is Reject.NONFINITE
    assert decode(valid2(lookahead=0.0), 7) is Reject.MALFORMED
    assert decode(valid2(lookahead=-0.1), 7) is Reject.MALFORMED
    assert decode(valid2(q=-1.0), 7) is Reject.MALFORMED
    assert decode(patch(b, 24, "d", math.nan), 7) is Reject.NONFINITE  # a v1 field


def test_core_and_codec_agree_on_v2():
    from ringleader import _core
    t = _core.PeerTable(1, 1.0)
    for payload in (valid2(), valid2(lookahead=0.0), valid2()[:127], patch(valid2(), 112, "d",
                                                                            math.nan)):
        got = _core.VERDICTS[t.offer(payload, 7, 20.0)]
        m = decode(payload, 7)
        assert got == ("accepted" if type(m) is State else m.value)


def test_batches_v1_for_v1_records_v2_with_per_record_sizes_otherwise():
    one, two = valid(), valid2(id=8)
    b1 = codec.encode_batch([(7, one), (7, one)])
    assert b1[2] == 1 and len(b1) == 6 + 2 * 114  # the v1 format, unchanged
    assert codec.decode_batch(b1) == [(7, one), (7, one)]
    b2 = codec.encode_batch([(7, one), (8, two)])
    assert b2[2] == 2 and len(b2) == 6 + (4 + 112) + (4 + 128)
    assert codec.decode_batch(b2) == [(7, one), (8, two)]
    assert codec.decode_batch(b2[:-1]) is None
    assert codec.decode_batch(b2 + b"\0") is None
    bad = bytearray(b2)
    struct.pack_into("<H", bad, 6 + 2, 120)  # a record size that is no message's
    assert codec.decode_batch(bytes(bad)) is None
    from ringleader import _core
    t = _core.PeerTable(1, 1.0)
    assert t.ingest([b2], 20.0) == (1, 0)
    assert t.state(7) is not None and t.state(8) is not None
    assert t.ingest([b2[:-1]], 20.0) == (1, 1)
