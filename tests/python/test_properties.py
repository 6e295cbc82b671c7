"""Property tests (Hypothesis): whatever bytes, JSON or TOML they are given, the codec, the control
messages and the scenario parser never end in a traceback; every scenario error names a key, and
every scenario that loads can be run (its ids fit the wire, its times fit the clocks, its impair
events make control messages the agents accept).

Every property is derandomized (the same examples on every run, so CI is reproducible) and
bounded by max_examples; the whole file takes about 20 s of CPU.
"""

from __future__ import annotations

import copy
import json
import math
import re
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ringleader import _core
from ringleader.scenario.errors import ScenarioError
from ringleader.scenario import Scenario, load_scenario, parse_scenario
from ringleader.transport import codec
from ringleader.transport.impair import ImpairmentConfig, ReceivePath


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


NOW = 1.7e9  # the receiver's wall clock in the control properties (s since the epoch)
ONE_DAY = 86400.0  # s: the documented bound of clock offsets, timeouts and delays
MAX_ROBOT_ID = 0xFFFF  # the state message's id is a u16


# ===============================================================================================
# (a) the state message codec and relay batches

FLOAT_OFFSETS = [16 + 8 * k for k in range(12)]  # t x y vx vy q r_min lx ly lvx lvy wall
odd_floats = st.one_of(
    st.floats(),  # NaN, +-inf, subnormals, -0.0 included
    st.sampled_from([math.nan, math.inf, -math.inf, -0.0, 5e-324, -5e-324, 1e308, -1e308,
                     -1.0]),
)


def _valid_payload(draw) -> bytes:
    return codec.encode(
        draw(st.integers(1, 0xFFFF)), draw(st.integers(0, 0xFFFFFFFF)),
        draw(st.integers(0, 0xFFFFFFFF)),
        *[draw(st.floats(allow_nan=False, allow_infinity=False)) for _ in range(7)],
        *[draw(st.floats(allow_nan=False, allow_infinity=False)) for _ in range(4)],
        status=draw(st.integers(0, 3)), wall=draw(st.floats(allow_nan=False,
                                                            allow_infinity=False)))


@st.composite
def near_valid(draw) -> bytes:
    """A valid state message (charge and radius made non-negative) with one to three fields or
    bytes mutated, or its length changed."""
    b = bytearray(_valid_payload(draw))
    for off in (56, 64):  # q, r_min >= 0 in a valid message
        v = struct.unpack_from("<d", b, off)[0]
        struct.pack_into("<d", b, off, abs(v))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["float", "u8", "u16", "u32", "byte", "length"]))
        if len(b) < 112:  # (made shorter by an earlier mutation)
            break
        if kind == "float":
            struct.pack_into("<d", b, draw(st.sampled_from(FLOAT_OFFSETS)), draw(odd_floats))
        elif kind == "u8":
            b[draw(st.sampled_from([0, 1, 2, 3]))] = draw(st.integers(0, 255))
        elif kind == "u16":
            struct.pack_into("<H", b, draw(st.sampled_from([4, 6])), draw(st.integers(0, 0xFFFF)))
        elif kind == "u32":
            struct.pack_into("<I", b, draw(st.sampled_from([8, 12])),
                             draw(st.integers(0, 0xFFFFFFFF)))
        elif kind == "byte" and b:
            b[draw(st.integers(0, len(b) - 1))] = draw(st.integers(0, 255))
        else:
            n = draw(st.integers(0, 130))
            b = b[:n] if n <= len(b) else b + bytes(n - len(b))
    return bytes(b)


payloads = st.one_of(st.binary(max_size=300), st.binary(min_size=112, max_size=112),
                     near_valid())
# the id a key names (codec.id_from_key: None, or 1..65535; 0 and larger ones for the core's sake)
key_ids = st.one_of(st.none(), st.integers(0, 0xFFFF), st.integers(0, 70000))


def _fields(s) -> tuple:
    return (s.id, s.incarnation, s.seq, s.t, s.x, s.y, s.vx, s.vy, s.q, s.r_min, s.lx, s.ly,
            s.lvx, s.lvy)


@_settings(400)
@given(payloads, key_ids)
def test_decode_never_raises_and_an_accepted_state_re_encodes_to_the_same_bytes(payload, key_id):
    m = codec.decode(payload, key_id)
    if isinstance(m, codec.Reject):
        return
    assert type(m) is codec.State
    assert codec.encode(*_fields(m), status=m.status, wall=m.wall) == payload
    assert key_id is None or m.id == key_id


finite = st.floats(allow_nan=False, allow_infinity=False)


@_settings(150)
@given(st.integers(1, 0xFFFF), st.integers(0, 0xFFFFFFFF), st.integers(0, 0xFFFFFFFF),
       st.lists(finite, min_size=10, max_size=10), finite.map(abs),
       st.floats(min_value=0.0, allow_nan=False), st.integers(0, 3))
def test_encode_decode_round_trip_for_any_finite_values(id, inc, seq, f, q, r_min, status):
    # q >= 0 finite; r_min >= 0, +inf allowed (no obstacle)
    t, x, y, vx, vy, lx, ly, lvx, lvy, wall = f
    m = codec.decode(codec.encode(id, inc, seq, t, x, y, vx, vy, q, r_min, lx, ly, lvx, lvy,
                                  status=status, wall=wall), id)
    assert type(m) is codec.State
    assert _fields(m) == (id, inc, seq, t, x, y, vx, vy, q, r_min, lx, ly, lvx, lvy)
    assert (m.status, m.wall) == (status, wall)


@_settings(400)
@given(payloads, key_ids)
def test_the_core_decoder_gives_the_codec_verdict(payload, key_id):
    # A fresh table (nothing accepted yet) whose own id 0 no message can carry: its verdict is
    # the decoder's (kSelf, kReplayed, kDead and kCapacity cannot happen).
    table = _core.PeerTable(0, 1.0)
    core = _core.VERDICTS[table.offer(payload, -1 if key_id is None else key_id, 0.0)]
    m = codec.decode(payload, key_id)
    assert core == ("accepted" if type(m) is codec.State else m.value)


@st.composite
def batches(draw) -> bytes:
    kind = draw(st.sampled_from(["random", "records", "mutated"]))
    if kind == "random":
        return draw(st.binary(max_size=600))
    recs = draw(st.lists(st.tuples(st.integers(0, 0xFFFF), payloads), max_size=5))
    b = bytearray(codec.BATCH_HEADER.pack(b"RB", 1, 0, len(recs)))
    for sid, p in recs:
        b += struct.pack("<H", sid) + p.ljust(112, b"\0")[:112]
    if kind == "mutated" and b:
        for _ in range(draw(st.integers(1, 3))):
            b[draw(st.integers(0, len(b) - 1))] = draw(st.integers(0, 255))
        if draw(st.booleans()):
            b = b[:draw(st.integers(0, len(b)))]
    return bytes(b)


@_settings(300)
@given(batches())
def test_relay_batches_of_any_bytes_never_raise_and_agree_with_the_core(b):
    recs = codec.decode_batch(b)
    assert recs is None or all(isinstance(s, int) and 0 <= s <= 0xFFFF and len(p) == 112
                               for s, p in recs)
    n, bad = _core.PeerTable(0, 1.0).ingest([b], 0.0)
    assert (n, bad) == (1, 1 if recs is None else 0)
    if recs is not None:
        assert codec.decode_batch(codec.encode_batch(recs)) == recs


# ===============================================================================================
# (b) control messages

json_scalars = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=12),
    st.sampled_from([10 ** 400, -(10 ** 400), 2 ** 64, 1e308, -1e308, 5e-324, 86400, 86401,
                     -86401, 1e300, 0, -1, 1.5, "5%", "150%", "-5%", "20ms", "1e400s", "-5ms",
                     "1 s", "nan", "inf", "86401s", "1" * 400]))
json_values = st.recursive(json_scalars, lambda c: st.lists(c, max_size=4)
                           | st.dictionaries(st.text(max_size=8), c, max_size=4), max_leaves=12)
probability = st.one_of(st.floats(-0.5, 1.5), st.sampled_from([0, 1, 0.5, "5%", "100%", "x",
                                                               2, -1, 10 ** 400, True, None]))
duration = st.one_of(st.floats(-1.0, 1e6), st.sampled_from(
    [0, 0.02, "20ms", "250us", "1s", "86400s", "86401s", "1e400s", 10 ** 400, -1, "-5ms", True,
     None, "fast", 86400, 86400.001, 1e308]))
LINK_KEYS = ("loss", "latency", "jitter", "duplicate", "reorder", "burst")


@st.composite
def link_specs(draw):
    d = {}
    for k in draw(st.lists(st.sampled_from(LINK_KEYS + ("delay",)), max_size=4, unique=True)):
        if k in ("latency", "jitter"):
            d[k] = draw(duration)
        elif k == "burst":
            d[k] = draw(st.one_of(st.none(), json_values, st.fixed_dictionaries(
                {"p_enter": probability, "p_exit": probability},
                optional={"loss_bad": probability, "loss_good": probability,
                          "p_stay": probability})))
        elif k == "delay":
            d[k] = draw(json_values)
        else:
            d[k] = draw(probability)
    return d


ids_text = st.one_of(st.integers(0, 70000).map(str),
                     st.sampled_from(["01", "-1", "1_0", " 1", "+1", "x", "\u0663", "1" * 30]))


@st.composite
def impair_specs(draw):
    if draw(st.integers(0, 9)) == 0:
        return draw(json_values)
    spec = {}
    if draw(st.booleans()):
        spec["default"] = draw(link_specs())
    if draw(st.booleans()):
        spec["links"] = draw(st.dictionaries(
            st.one_of(st.tuples(ids_text, ids_text).map(lambda t: f"{t[0]}->{t[1]}"),
                      st.text(max_size=6)), link_specs(), max_size=3))
    if draw(st.booleans()):
        spec["skew"] = draw(st.dictionaries(ids_text, duration | st.sampled_from(
            ["-20ms", "- 5ms", "--1s", -86401.0, -0.5]), max_size=3))
    if draw(st.booleans()):
        spec["seed"] = draw(st.one_of(st.integers(-3, 2 ** 70), json_values))
    if draw(st.integers(0, 5)) == 0:
        spec[draw(st.text(max_size=5))] = draw(json_values)
    return spec


@st.composite
def control_messages(draw):
    cmd = draw(st.sampled_from(sorted(codec.CONTROL_COMMANDS) + ["dance", ""]))
    msg = {"cmd": cmd}
    if cmd == "start" or draw(st.integers(0, 5)) == 0:
        msg["t0"] = draw(st.one_of(json_values, st.floats(NOW - 2e5, NOW + 2e5),
                                   st.sampled_from([NOW, NOW + 86400.0, NOW - 86400.5, 10 ** 400,
                                                    math.nan, math.inf])))
    if cmd == "impair" or draw(st.integers(0, 5)) == 0:
        msg["spec"] = draw(impair_specs())
    if cmd == "partition" or draw(st.integers(0, 5)) == 0:
        msg["groups"] = draw(st.one_of(
            json_values,
            st.lists(st.lists(st.integers(-1, 70000), max_size=5), max_size=5),
            st.sampled_from([[list(range(1, 40001)), list(range(40001, 65537))],
                             [[i] for i in range(1, 1100)], [[1, 2], [2]], [[True]]])))
        if draw(st.booleans()):
            msg["oneway"] = draw(json_values)
    if draw(st.integers(0, 4)) == 0:
        msg[draw(st.text(max_size=6))] = draw(json_values)
    return msg


_RUNTIME = {}


def _runtime():
    """One robot's runtime (robot 1 of the network base scenario below), shared by the examples:
    what an agent does with a control message that passed check_control."""
    if "rt" not in _RUNTIME:
        from ringleader.sim.runtime import RobotRuntime

        scn = parse_scenario(copy.deepcopy(BASE), "base.toml")
        _RUNTIME["rt"] = RobotRuntime(scn, 1, position=(1.0, 1.0))
        _RUNTIME["t"] = 0.0
    return _RUNTIME["rt"]


def _check_passes_means_it_cannot_raise(msg: dict) -> None:
    why = codec.check_control(msg, now_wall=NOW)
    if why is not None:
        assert isinstance(why, str) and why and "\n" not in why and len(why) < 300, why
        return
    cmd = msg["cmd"]
    if cmd == "start":
        t0 = float(msg["t0"])
        assert math.isfinite(t0) and abs(t0 - NOW) <= ONE_DAY
    if cmd == "impair":
        cfg = ImpairmentConfig.from_dict(msg["spec"])  # must not raise
        ReceivePath(1, cfg)
        for spec in (cfg.default, *cfg.links.values()):
            assert spec.latency <= ONE_DAY and spec.jitter <= ONE_DAY
        assert all(abs(s) <= ONE_DAY for s in cfg.skew.values())
    if cmd == "partition":
        assert len(msg["groups"]) <= 1024 and sum(map(len, msg["groups"])) <= 65535
    if cmd == "leave":
        return
    rt = _runtime()  # what the agent does with it: apply it, then tick
    _RUNTIME["t"] += rt.period
    assert rt.control(msg, _RUNTIME["t"]) in (None, "leave")
    rt.tick(_RUNTIME["t"], advance=False)


@_settings(400)
@given(control_messages())
def test_a_control_message_check_control_passes_cannot_make_an_agent_raise(msg):
    _check_passes_means_it_cannot_raise(msg)
    # the same through the wire: what decode_control gives back is checked alike
    try:
        raw = json.dumps(msg).encode()
    except ValueError:  # a number too long to print
        return
    got = codec.decode_control(raw)
    if got is not None:
        _check_passes_means_it_cannot_raise(got)


@_settings(300)
@given(st.one_of(st.binary(max_size=400), json_values.map(lambda v: json.dumps(v).encode()),
                 control_messages().map(lambda m: json.dumps(m).encode()[:300])))
def test_control_bytes_and_json_never_raise(raw):
    got = codec.decode_control(raw)
    assert got is None or (type(got) is dict and isinstance(got["cmd"], str))
    if got is not None:
        why = codec.check_control(got, now_wall=NOW)
        assert why is None or (isinstance(why, str) and "\n" not in why)


@_settings(300)
@given(json_values)
def test_check_control_of_any_dict_never_raises(v):
    msg = v if isinstance(v, dict) else {"cmd": v}
    why = codec.check_control(msg, now_wall=NOW)
    assert why is None or (isinstance(why, str) and "\n" not in why)


# ===============================================================================================
# (c) the scenario parser

BASE = {
    "name": "props",
    "robot": {"mass": 1.0, "damping": 1.0, "kd": 9.0, "max_force": 20.0},
    "formation": {"radius": 3.0, "ks": 1.0, "kr": 0.15, "charge": 10.0},
    "leader": {"position": [0.0, 0.0], "velocity": [1.0, 0.0], "force": ["1", "0"]},
    "avoidance": {"ra": 1.0, "kp": 1.0, "tau": 4.0, "field": "rotational"},
    "obstacles": [{"center": [20.0, 20.0], "half_size": [1.0, 2.0]}],
    "robots": [
        {"id": 1, "position": [1.0, 1.0], "velocity": [0.0, 0.0], "charge": 10.0, "ks": 1.0},
        {"id": 2, "position": [2.0, 1.0]},
        {"id": 3, "position": [1.0, 3.0], "force": ["0", "1"]},
    ],
    "events": [
        {"t": 0.2, "action": "freeze", "robot": 1},
        {"t": 0.25, "action": "unfreeze", "robot": 1},
        {"t": 0.3, "action": "add", "robot": 7, "position": [4.0, 4.0]},
        {"t": 0.4, "action": "partition", "groups": [[1, 2], [3]], "oneway": False},
        {"t": 0.5, "action": "heal"},
        {"t": 0.6, "action": "impair", "jitter": 0.01, "to": [2, 3]},
        {"t": 0.65, "action": "impair", "latency": "20ms", "loss": 0.1, "from": [2], "to": [1],
         "burst": {"p_enter": 0.1, "p_exit": 0.5}},
        {"t": 0.68, "action": "impair", "duplicate": 0.02},  # every link, after some with from/to
        {"t": 0.7, "action": "stop", "robot": 2},
        {"t": 0.8, "action": "resume", "robot": 2},
        {"t": 0.9, "action": "restart", "robot": 3, "position": [1.0, 4.0]},
        {"t": 0.95, "action": "kill", "robot": 7},
    ],
    "run": {"t_end": 1.0, "dt": 0.001, "sample": 0.01},
    "network": {
        "control_period": 0.02, "silent_timeout": 1.0, "seed": 0, "leader_consensus": 0.1,
        "loss": 0.1, "latency": "10ms", "jitter": 0.005, "duplicate": 0.01, "reorder": 0.01,
        "burst": {"p_enter": 0.1, "p_exit": 0.5, "loss_bad": 1.0, "loss_good": 0.0},
        "skew": {"2": 0.02},
        "links": [{"from": [1], "to": [2], "loss": 0.5, "latency": 0.001}],
        "workspace": 100.0, "max_speed": 50.0, "stamp_tolerance": 0.5, "leader_tolerance": 10.0,
        "max_peers": 64,
    },
}

# every key name of the schema (docs/scenarios.md): a "missing required key" error names one of
# these under a table of the document
SCHEMA_KEYS = {
    "name", "robot", "formation", "leader", "avoidance", "obstacles", "robots", "events", "run",
    "network", "mass", "damping", "kd", "max_force", "radius", "ks", "kr", "charge", "position",
    "velocity", "fixed", "force", "ra", "kp", "tau", "field", "center", "half_size", "id", "t",
    "action", "groups", "oneway", "from", "to", "t_end", "dt", "sample", "control_period",
    "silent_timeout", "seed", "leader_consensus", "loss", "latency", "jitter", "duplicate",
    "reorder", "burst", "p_enter", "p_exit", "loss_bad", "loss_good", "skew", "links",
    "workspace", "max_speed", "stamp_tolerance", "leader_tolerance", "max_peers",
}


def _names_a_key(doc, key: str) -> bool:
    """True if ``key`` (dotted path, 0-based [i], keys that are not bare TOML keys quoted) leads
    through ``doc`` to a value, or to a schema key missing from a table of ``doc``."""

    def walk(node, rest: str) -> bool:
        if rest == "":
            return True
        if rest[0] == "[":
            m = re.match(r"\[(\d+)\]", rest)
            return bool(m and isinstance(node, list) and int(m.group(1)) < len(node)
                        and walk(node[int(m.group(1))], rest[m.end():]))
        if rest[0] == ".":
            rest = rest[1:]
        if not isinstance(node, dict):
            return False
        for k in node:
            for written in (k, json.dumps(k, ensure_ascii=False)):  # bare or quoted
                if rest.startswith(written) and (len(rest) == len(written)
                                                 or rest[len(written)] in ".["):
                    if walk(node[k], rest[len(written):]):
                        return True
        return rest in SCHEMA_KEYS

    return walk(doc, key)


def _toml_str(s: str) -> str:
    # JSON's escapes are TOML's; TOML also wants DEL escaped, and takes any other character raw
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_str(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == math.inf else "-inf" if v == -math.inf
                                     else repr(v))
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    """The document as TOML, every table inline (so any document is one valid TOML text)."""
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in doc.items())


EXTREME = [0, -1, 1, 2, 3, 7, 65535, 65536, 70000, 2 ** 31, 2 ** 63 - 1, -(2 ** 63), 0.0, -0.0,
           5e-324, 1e-308, 1e-200, 1e-13, 1e-12, 1e-9, 0.001, 0.0011, 0.02, 0.5, 1.0, 86400.0,
           86401.0, 1e7, 1e9, 1.5e9, 1e12, 1.5e12, 1e13, 1e200, 1e308, -1e308, math.inf,
           -math.inf, math.nan]
numbers = st.one_of(st.sampled_from(EXTREME), st.integers(-(2 ** 63), 2 ** 63 - 1), st.floats())
strings = st.one_of(st.sampled_from(["", "20ms", "1e400s", "-5ms", "1s", "86401s", "abc", "3",
                                     "rotational", "traditional", "freeze", "add", "impair",
                                     "partition", "heal", "kill", "0.5", "5%", "nan", "x*2",
                                     "a\nb", "\x1b[31m", "\u2028", "\U0001f600", "1" * 300]),
                    st.text(max_size=10))
scalars = st.one_of(numbers, strings, st.booleans())
key_names = st.one_of(st.sampled_from(sorted(SCHEMA_KEYS)), st.text(max_size=6),
                      st.integers(0, 70000).map(str), st.sampled_from(["a.b", "3", "03", "-1"]))
values = st.recursive(scalars, lambda c: st.lists(c, max_size=3)
                      | st.dictionaries(key_names, c, max_size=3), max_leaves=6)


def _paths(node, prefix=()):
    """Every path into the document (tables, arrays and leaves)."""
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _at(doc, path):
    for k in path:
        doc = doc[k]
    return doc


@st.composite
def mutated_documents(draw):
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(doc) if p]
        op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add", "repeat"]))
        if op == "add":
            tables = [p for p in _paths(doc) if isinstance(_at(doc, p), dict)]
            _at(doc, draw(st.sampled_from(tables)))[draw(key_names)] = draw(values)
        elif not paths:
            break
        elif op == "repeat":
            arrays = [p for p in paths if isinstance(_at(doc, p), list) and _at(doc, p)]
            if arrays:
                a = _at(doc, draw(st.sampled_from(arrays)))
                a.extend(copy.deepcopy(a[-1]) for _ in range(draw(st.sampled_from([1, 17, 40]))))
        else:
            p = draw(st.sampled_from(paths))
            parent = _at(doc, p[:-1])
            if op == "delete":
                del parent[p[-1]]
            else:
                parent[p[-1]] = draw(values)
    return doc


# -- what a scenario that loads promises (docs/scenarios.md, "Bounds") --------------------------

def _all_floats(obj):
    if isinstance(obj, float):
        yield obj
    elif isinstance(obj, (tuple, list)):
        for x in obj:
            yield from _all_floats(x)
    elif hasattr(obj, "__dataclass_fields__") and not hasattr(obj, "code"):  # (not an Expr)
        for name in obj.__dataclass_fields__:
            yield from _all_floats(getattr(obj, name))


def _ids(scn: Scenario) -> set:
    ids = {r.id for r in scn.robots} | {e.robot for e in scn.events if e.robot}
    for e in scn.events:
        for g in e.groups or ():
            ids |= set(g)
        ids |= set(e.senders or ()) | set(e.receivers or ())
    if scn.network is not None:
        ids |= {i for i, _ in scn.network.skew}
        for o in scn.network.links:
            ids |= set(o.senders) | set(o.receivers)
    return ids


def _can_run(scn: Scenario) -> None:
    """The scenario's values fit what runs it: every float finite, ids fit the wire's u16, times
    fit the clocks, the core builds it and takes a finite first step, a robot runtime starts, and
    every control message ringleader swarm would send for its events passes check_control."""
    from ringleader.sim.runtime import NetworkModel, RobotRuntime
    from ringleader.sim import build_world

    assert all(math.isfinite(f) for f in _all_floats(scn)), scn
    for i in _ids(scn):
        assert 1 <= i <= MAX_ROBOT_ID, i
        codec.encode(i, 1, 1, *[0.0] * 11)
    run = scn.run
    assert run.t_end / run.sample <= 1e7 and run.t_end / run.dt <= 1e12 and run.t_end <= 1e9
    world = build_world(scn, run.dt)
    world.step(1)
    assert all(math.isfinite(x) for x in world.positions().ravel()), "non-finite first step"
    net = scn.network
    if net is None:
        return
    assert net.silent_timeout <= ONE_DAY and all(abs(s) <= ONE_DAY for _, s in net.skew)
    assert run.t_end / net.control_period <= 1e7 and net.control_period / run.dt <= 1e9
    assert net.stamp_tolerance <= ONE_DAY
    assert net.max_peers is None or 1 <= net.max_peers <= 1024
    for x in (net.workspace, net.max_speed, net.leader_tolerance):
        assert x is None or (x > 0 and math.isfinite(x))
    ids = sorted({r.id for r in scn.robots} | {e.robot for e in scn.events
                                               if e.action == "add"})
    rt = RobotRuntime(scn, scn.robots[0].id, position=scn.robots[0].position)
    rt.tick(0.0, advance=False)
    assert codec.check_control({"cmd": "start", "t0": NOW}, now_wall=NOW) is None
    model = NetworkModel.from_scenario(scn)
    for e in scn.events:
        if e.action == "impair":
            model.apply_impair(e)
            for rid in ids:
                msg = {"cmd": "impair", "spec": model.config_for(rid, ids).to_dict()}
                assert codec.check_control(json.loads(codec.encode_control(msg)),
                                           now_wall=NOW) is None, msg
        elif e.action == "partition":
            msg = {"cmd": "partition", "groups": [list(g) for g in e.groups],
                   "oneway": e.oneway}
            assert codec.check_control(msg, now_wall=NOW) is None, msg


def _outcome(doc, load):
    try:
        return load(doc)
    except ScenarioError as e:
        assert "\n" not in str(e) and str(e).startswith(e.file), str(e)
        return e


def test_the_base_documents_load_and_can_run():
    scn = parse_scenario(copy.deepcopy(BASE), "base.toml")
    _can_run(scn)
    central = copy.deepcopy(BASE)
    del central["network"]
    _can_run(parse_scenario(central, "central.toml"))


@_settings(250)
@given(mutated_documents())
def test_a_mutated_document_is_a_scenario_that_can_run_or_an_error_naming_a_key(doc):
    got = _outcome(doc, lambda d: parse_scenario(d, "f.toml"))
    if isinstance(got, ScenarioError):
        assert got.file == "f.toml" and got.key, got
        assert _names_a_key(doc, got.key), (got.key, str(got))
    else:
        _can_run(got)


@_settings(150)
@given(mutated_documents())
def test_the_same_document_as_a_toml_file_gives_the_same_outcome(tmp_path_factory, doc):
    path = tmp_path_factory.mktemp("toml") / "s.toml"
    path.write_text(to_toml(doc), encoding="utf-8")
    from_file = _outcome(path, load_scenario)
    direct = _outcome(doc, lambda d: parse_scenario(d, str(path)))
    assert type(from_file) is type(direct)
    if isinstance(direct, ScenarioError):
        assert (from_file.key, from_file.message) == (direct.key, direct.message)


@_settings(300)
@given(mutated_documents(), st.lists(st.tuples(st.integers(0, 10 ** 6), st.sampled_from(
    ["", "[", "]", "{", "=", '"', "\n", ".", "a.", "1" * 5000, "[[a]]", "\x00", "é", "'''"])),
    min_size=1, max_size=4))
def test_edited_toml_text_gives_an_error_or_a_scenario(tmp_path_factory, doc, edits):
    text = to_toml(doc)
    for pos, piece in edits:
        pos %= len(text) + 1
        text = text[:pos] + piece + text[pos + (1 if piece == "" else 0):]
    path = tmp_path_factory.mktemp("edit") / "s.toml"
    path.write_text(text, encoding="utf-8")
    got = _outcome(path, load_scenario)
    if isinstance(got, ScenarioError) and got.key:
        import tomllib

        assert _names_a_key(tomllib.loads(text), got.key), (got.key, str(got))
    elif not isinstance(got, ScenarioError):
        _can_run(got)


def _numeric_paths(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numeric_paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _numeric_paths(v, prefix + (i,))
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield prefix


def _with(doc, path, value):
    doc = copy.deepcopy(doc)
    _at(doc, path[:-1])[path[-1]] = value
    return doc


# numeric keys the base does not set, set one at a time
OPTIONAL_NUMBERS = [("robots", 1, "id"), ("robots", 2, "charge"), ("robots", 2, "ks"),
                    ("events", 4, "t")]
NUMERIC_PATHS = sorted(set(_numeric_paths(BASE)) | set(OPTIONAL_NUMBERS), key=str)
huge_ints = st.sampled_from([2 ** 64, 10 ** 30, -(10 ** 30), 10 ** 400, 10 ** 5000])


@pytest.mark.parametrize("path", NUMERIC_PATHS, ids=lambda p: ".".join(map(str, p)))
@_settings(40)
@given(value=st.one_of(numbers, huge_ints))
def test_any_number_in_any_numeric_key_is_a_scenario_that_can_run_or_names_that_key(path, value):
    doc = _with(BASE, path, value)
    got = _outcome(doc, lambda d: parse_scenario(d, "f.toml"))
    if isinstance(got, ScenarioError):
        assert got.key and _names_a_key(doc, got.key), (got.key, str(got))
    else:
        _can_run(got)


@_settings(200)
@given(st.one_of(numbers, huge_ints), st.one_of(st.none(), numbers, huge_ints))
def test_command_line_overrides_are_errors_naming_the_option_or_a_runnable_scenario(t_end, dt):
    scn = parse_scenario(copy.deepcopy(BASE), "base.toml")
    try:
        got = scn.with_run(t_end=t_end, dt=dt)
    except ScenarioError as e:
        assert e.key in ("--t-end", "--dt", "run.sample", "run.t_end", "run.dt",
                         "network.control_period"), str(e)
        assert "\n" not in str(e)
    else:
        _can_run(got)
