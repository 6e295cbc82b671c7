"""Wire formats of the decentralized runtime (docs/protocol.md). Pure Python, no Zenoh.

State message v1: little-endian, exactly 112 bytes, ``struct`` format ``<2sBBHHIIdddddddddddd``::

    off size field        type  meaning
      0   2  magic        2s    b"RL"
      2   1  version      u8    1
      3   1  status       u8    0 active, 1 frozen, 2 leaving
      4   2  id           u16   sender's robot id, >= 1 (must equal the id in the key)
      6   2  flags        u16   reserved, 0 (nonzero: MALFORMED)
      8   4  incarnation  u32   sender's process incarnation (larger = newer)
     12   4  seq          u32   per-incarnation sequence number (strictly increasing)
     16   8  t            f64   sender's mission time (includes the sender's clock skew)
     24   8  x, 32 y, 40 vx, 48 vy   f64  sender's state
     56   8  q            f64   charge, >= 0
     64   8  r_min        f64   sender's least obstacle radius r_k, +inf if none, >= 0
     72   8  lx, 80 ly, 88 lvx, 96 lvy  f64  sender's copy of the virtual leader
    104   8  wall         f64   sender's time.time() at send (latency statistics only)

State message v2 (a unicycle: x, y, vx, vy are its look-ahead point's), 128 bytes, ``struct``
format ``<2sBBHHIIdddddddddddddd``: v1's fields with version 2, then

    112   8  theta        f64   heading (rad), finite
    120   8  lookahead    f64   distance of (x, y) ahead of the axle, > 0

A receiver accepts both; a point mass says v1 (unchanged bytes), a unicycle v2.

``decode`` returns a :class:`State` (a namedtuple: cheap to build, attribute access) or a
:class:`Reject` member; it never raises. Test with ``type(m) is State`` (fastest) or
``isinstance(m, Reject)``.

Control messages (orchestrator -> agents, low rate): a UTF-8 JSON object with a string ``"cmd"``,
at most 64 KiB. ``check_control`` is their one complete check (it uses ``impair``'s parsers for
the impair spec's durations and probabilities, imported when an impair message is checked).
"""

from __future__ import annotations

import enum
import json
import math
import re
import struct
import time
from collections import namedtuple
from typing import Optional, Union

__all__ = [
    "MAGIC",
    "VERSION",
    "STATE_SIZE",
    "heading_of",
    "STATE_SIZE_V2",
    "STATE_SIZES",
    "STATE_V2_STRUCT",
    "VERSION_2",
    "STATE_STRUCT",
    "STATUS_ACTIVE",
    "STATUS_FROZEN",
    "STATUS_LEAVING",
    "CONTROL_MAX_BYTES",
    "CONTROL_COMMANDS",
    "State",
    "Reject",
    "encode",
    "decode",
    "encode_control",
    "decode_control",
    "check_control",
    "CONTROL_MAX_SKEW_S",
    "CONTROL_MAX_GROUPS",
    "CONTROL_MAX_ENTRIES",
    "swarm_prefix",
    "key_for",
    "id_from_key",
    "default_incarnation",
]

MAGIC = b"RL"
VERSION = 1
VERSION_2 = 2
STATUS_ACTIVE = 0
STATUS_FROZEN = 1
STATUS_LEAVING = 2
STATUS_JOINING = 3  # present (repels) but not yet agreed on the leader: its copy is not used
MAX_ID = 0xFFFF
MAX_U32 = 0xFFFFFFFF

STATE_STRUCT = struct.Struct("<2sBBHHIIdddddddddddd")
STATE_SIZE = STATE_STRUCT.size
assert STATE_SIZE == 112
STATE_V2_STRUCT = struct.Struct("<2sBBHHIIdddddddddddddd")
STATE_SIZE_V2 = STATE_V2_STRUCT.size
assert STATE_SIZE_V2 == 128
STATE_SIZES = (STATE_SIZE, STATE_SIZE_V2)  # what a relay forwards

CONTROL_MAX_BYTES = 64 * 1024
CONTROL_COMMANDS = frozenset({"start", "freeze", "unfreeze", "impair", "partition", "heal", "leave"})

# The decoded state: every wire field in wire order (magic is always b"RL", version 1 and flags 0
# here), so building it is one tuple copy of the unpacked record, no per-field work.
State = namedtuple(
    "State",
    "magic version status id flags incarnation seq t x y vx vy q r_min lx ly lvx lvy wall",
)
State.__doc__ = ("A decoded, validated state message: v1's fields, for v2 too (version 2; its "
                 "heading: heading_of()). See the module docstring.")


class Reject(enum.Enum):
    """Why a message was not used. decode() returns the first five codec reasons; PeerTable
    (knowledge.py) adds REPLAYED and SELF. The value is the counter name in statistics."""

    TRUNCATED = "truncated"  # shorter than its version's size (112; v2: 128)
    OVERSIZED = "oversized"  # longer than its version's size
    MALFORMED = "malformed"  # bad magic/version/status/flags, id 0, negative q or r_min, not bytes
    #                          (v2: lookahead <= 0)
    NONFINITE = "nonfinite"  # NaN/Inf in a float field (r_min: +inf allowed)
    SPOOFED = "spoofed"      # id in the payload differs from the id named by the key
    REPLAYED = "replayed"    # old incarnation, or same incarnation and seq <= last accepted
    SELF = "self"            # a message carrying the receiver's own id


_unpack = STATE_STRUCT.unpack
_pack = STATE_STRUCT.pack
_unpack2 = STATE_V2_STRUCT.unpack
_pack2 = STATE_V2_STRUCT.pack
_tuple_new = tuple.__new__
_isfinite = math.isfinite
_INF = math.inf
_TRUNCATED = Reject.TRUNCATED
_OVERSIZED = Reject.OVERSIZED
_MALFORMED = Reject.MALFORMED
_NONFINITE = Reject.NONFINITE
_SPOOFED = Reject.SPOOFED


def encode(id, incarnation, seq, t, x, y, vx, vy, q, r_min, lx, ly, lvx, lvy,
           status=STATUS_ACTIVE, wall=0.0, theta=None, lookahead=None) -> bytes:
    """Pack one state message: v1 (112 bytes), or v2 (128) when ``theta`` and ``lookahead``
    are given (a unicycle). Raises struct.error for out-of-range integers; the sender is trusted
    not to send non-finite floats (a receiver rejects them anyway)."""
    if theta is None:
        return _pack(MAGIC, VERSION, status, id, 0, incarnation, seq, t, x, y, vx, vy, q, r_min,
                     lx, ly, lvx, lvy, wall)
    return _pack2(MAGIC, VERSION_2, status, id, 0, incarnation, seq, t, x, y, vx, vy, q, r_min,
                  lx, ly, lvx, lvy, wall, theta, lookahead)


def _nonfinite(v) -> bool:
    # Slow path, only when the fast sum test below failed (a bad value, or finite values whose
    # sum overflowed). Fields: v[7:13] = t x y vx vy q, v[13] = r_min, v[14:19] = lx..wall.
    for i in (7, 8, 9, 10, 11, 12, 14, 15, 16, 17, 18):
        if not _isfinite(v[i]):
            return True
    r = v[13]
    return r != r or r == -_INF


def decode(payload, key_id: Optional[int] = None) -> Union[State, Reject]:
    """Validate and decode a state message. ``key_id``: the robot id named by the key expression
    the message arrived on (None skips the spoof check). Never raises.

    Checks in order: size (TRUNCATED / OVERSIZED: 128 bytes if the version byte is 2, else
    112), header (MALFORMED: magic, version 1 or 2, status, flags, id 0), SPOOFED, NONFINITE,
    value ranges (MALFORMED: q < 0, r_min < 0; v2: lookahead <= 0)."""
    try:
        n = len(payload)
        if n != 112:  # (the size its version byte calls for: 128 for v2, else 112)
            if n >= 3 and payload[2] == 2:
                if n == 128:
                    return _decode_v2(payload, key_id)
                return _TRUNCATED if n < 128 else _OVERSIZED
            return _TRUNCATED if n < 112 else _OVERSIZED
        v = _unpack(payload)
    except (TypeError, struct.error, ValueError, IndexError):
        return _MALFORMED
    mg, ver, status, i, flags, inc, seq, t, x, y, vx, vy, q, r, lx, ly, lvx, lvy, w = v
    if mg != b"RL" or ver != 1 or status > 3 or flags or not i:
        if ver == 2:
            return _TRUNCATED  # (version 2 on 112 bytes: a v2 message cut short)
        return _MALFORMED
    if key_id is not None and i != key_id:
        return _SPOOFED
    # Fast finiteness test: a sum of finite values minus itself is 0.0; any NaN/Inf makes it
    # NaN. An overflowing sum of finite values gives NaN too: the slow path decides then.
    s = t + x + y + vx + vy + q + lx + ly + lvx + lvy + w
    if s - s != 0.0 or r != r or r == -_INF:
        if _nonfinite(v):
            return _NONFINITE
    if q < 0.0 or r < 0.0:
        return _MALFORMED
    return _tuple_new(State, v)


def _decode_v2(payload, key_id: Optional[int]) -> Union[State, Reject]:
    """decode() of a 128-byte payload whose version byte is 2 (the same checks, then theta
    and lookahead)."""
    try:
        v = _unpack2(payload)
    except (TypeError, struct.error, ValueError):
        return _MALFORMED
    mg, ver, status, i, flags, inc, seq, t, x, y, vx, vy, q, r, lx, ly, lvx, lvy, w, th, la = v
    if mg != b"RL" or ver != 2 or status > 3 or flags or not i:
        return _MALFORMED
    if key_id is not None and i != key_id:
        return _SPOOFED
    if _nonfinite(v) or not (_isfinite(th) and _isfinite(la)):
        return _NONFINITE
    if q < 0.0 or r < 0.0 or not la > 0.0:
        return _MALFORMED
    return _tuple_new(State, v[:19])


def heading_of(payload, key_id: Optional[int] = None) -> Optional[tuple[float, float]]:
    """(theta, lookahead) of a state message v2 that decode() accepts (a unicycle: its axle
    centre is (x, y) - lookahead (cos theta, sin theta)); None for v1 or anything refused.
    Never raises. (decode() gives v2's v1 fields as the same State, so every reader of v1 reads
    v2.)"""
    if type(decode(payload, key_id)) is not State:
        return None
    try:
        if len(payload) != STATE_SIZE_V2:
            return None
        return struct.unpack_from("<dd", payload, 112)
    except (TypeError, struct.error, ValueError):
        return None


def default_incarnation() -> int:
    """An incarnation for a process that was given none: tenths of a second since
    2025-01-01 UTC (increases across restarts more than 0.1 s apart; fits u32 until 2038).
    Prefer an orchestrator-assigned, strictly increasing restart counter."""
    return max(1, int((time.time() - 1735689600.0) * 10.0)) & MAX_U32


# -- key expressions ----------------------------------------------------------------------------

_BAD_CHUNK_CHARS = frozenset("/*$?#")


def swarm_prefix(swarm: str) -> str:
    """``ringleader/<swarm>``; swarm must be a non-empty key chunk without / * $ ? #."""
    if not isinstance(swarm, str) or not swarm or any(c in _BAD_CHUNK_CHARS for c in swarm) \
            or swarm != swarm.strip():
        raise ValueError(f"invalid swarm name {swarm!r}: a non-empty name without / * $ ? # "
                         "or surrounding spaces")
    return f"ringleader/{swarm}"


def key_for(prefix: str, id, kind: str = "state") -> str:
    """``<prefix>/<kind>/<id>``, prefix = ``ringleader/<swarm>``; kind one of state, alive, ctl.
    For ctl, id may be the string "all"."""
    if kind == "ctl" and id == "all":
        return f"{prefix}/ctl/all"
    if isinstance(id, bool) or not isinstance(id, int) or not 1 <= id <= MAX_ID:
        raise ValueError(f"robot id must be an int in 1..65535, got {id!r}")
    return f"{prefix}/{kind}/{id}"


def id_from_key(key, prefix: Optional[str] = None) -> Optional[int]:
    """The robot id named by the last chunk of a key (canonical decimal 1..65535, no sign, no
    leading zero), or None. With ``prefix`` (e.g. ``ringleader/s/state``) the key must be exactly
    ``<prefix>/<id>``. Never raises."""
    if not isinstance(key, str):
        if key is None or isinstance(key, (bytes, bytearray, memoryview, int, float)):
            return None
        try:  # e.g. a zenoh.KeyExpr
            key = str(key)
        except Exception:
            return None
    head, sep, tail = key.rpartition("/")
    if prefix is not None and (not sep or head != prefix):
        return None
    if not (0 < len(tail) <= 5 and tail.isascii() and tail.isdigit()) or tail[0] == "0":
        return None
    v = int(tail)
    return v if v <= MAX_ID else None


# -- control messages ---------------------------------------------------------------------------

def _no_constants(name):
    raise ValueError(f"JSON constant {name} not allowed")


def encode_control(msg: dict) -> bytes:
    """JSON-encode a control message. Raises ValueError if it is not a dict with a string "cmd",
    holds NaN/Inf, or exceeds 64 KiB."""
    if not isinstance(msg, dict) or not isinstance(msg.get("cmd"), str):
        raise ValueError("a control message is a dict with a string 'cmd'")
    try:
        b = json.dumps(msg, separators=(",", ":"), allow_nan=False, sort_keys=True).encode()
    except (TypeError, ValueError) as e:
        raise ValueError(f"control message not JSON-encodable: {e}") from None
    if len(b) > CONTROL_MAX_BYTES:
        raise ValueError(f"control message is {len(b)} bytes, limit {CONTROL_MAX_BYTES}")
    return b


def decode_control(payload) -> Optional[dict]:
    """The control message as a dict, or None for anything that is not a UTF-8 JSON object of at
    most 64 KiB with a string "cmd" (NaN/Infinity constants are garbage). Never raises. Unknown
    commands are returned (see check_control) so a newer orchestrator can talk to older agents."""
    try:
        if len(payload) > CONTROL_MAX_BYTES:
            return None
        text = bytes(payload).decode("utf-8")
        msg = json.loads(text, parse_constant=_no_constants)
    except Exception:  # ValueError, UnicodeDecodeError, RecursionError, TypeError, MemoryError
        return None
    if type(msg) is not dict or not isinstance(msg.get("cmd"), str):
        return None
    return msg


def _is_id(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_ID


# Bounds of check_control (docs/protocol.md, "Control messages").
CONTROL_MAX_SKEW_S = 86400.0  # start's t0 from the receiver's clock; delays and clock offsets
CONTROL_MAX_GROUPS = 1024  # partition groups
CONTROL_MAX_ENTRIES = MAX_ID  # entries of an impair spec's links and skew
_SPEC_KEYS = frozenset({"default", "links", "skew", "seed"})
_LINK_KEYS = frozenset({"loss", "latency", "jitter", "duplicate", "reorder", "burst"})
_BURST_KEYS = frozenset({"p_enter", "p_exit", "loss_bad", "loss_good"})
_ID_TEXT = re.compile(r"[1-9][0-9]{0,4}")
_LINK_TEXT = re.compile(r"([1-9][0-9]{0,4})->([1-9][0-9]{0,4})")


def _short(v) -> str:
    """A value of a message in a one-line reason: repr, cut (never a 4300-digit int)."""
    if isinstance(v, int) and not isinstance(v, bool) and not -10 ** 30 < v < 10 ** 30:
        return "a huge integer"
    r = repr(v)
    return r if len(r) <= 40 else r[:40] + "..."


def _real(v) -> Optional[float]:
    """v as a float if it is a JSON number (not a boolean) a float can hold, else None."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    try:
        return float(v)
    except OverflowError:
        return None


def _probability(v, field: str) -> Optional[str]:
    from .impair import parse_probability  # (the spec's own parser: the same formats)

    x = v
    if isinstance(v, int) and not isinstance(v, bool):
        x = _real(v)  # (parse_probability would raise OverflowError on a huge one)
        if x is None:
            return f"{field}: must be a probability in [0, 1], got a huge integer"
    try:
        parse_probability(x)
    except ValueError:
        return f"{field}: must be a probability in [0, 1] (a number or \"5%\"), got {_short(v)}"
    return None


def _seconds(v, field: str, signed: bool = False) -> Optional[str]:
    """A duration (or, signed, a clock offset) of at most one day: a number of seconds or a
    string such as "20ms" (impair.parse_duration; signed: a leading "-" allowed)."""
    from .impair import parse_duration

    what = "a clock offset" if signed else "a duration"
    if isinstance(v, str):
        text = v.strip()
        neg = signed and text.startswith("-")
        try:
            x = parse_duration(text[1:] if neg else v)
        except ValueError:
            return f"{field}: not {what}: {_short(v)}"
    else:
        x = _real(v)
        if x is None or not math.isfinite(x):
            return f"{field}: must be {what} (seconds or a string like \"20ms\"), got {_short(v)}"
        if not signed and x < 0.0:
            return f"{field}: must be >= 0, got {_short(v)}"
    if not abs(x) <= CONTROL_MAX_SKEW_S:
        return f"{field}: must be at most one day ({CONTROL_MAX_SKEW_S:g} s), got {_short(v)}"
    return None


def _unknown(d: dict, allowed: frozenset, field: str) -> Optional[str]:
    for k in d:
        if k not in allowed:
            return f"{field}.{_short(k)}: unknown key (allowed: {', '.join(sorted(allowed))})"
    return None


def _check_link(d, field: str) -> Optional[str]:
    if not isinstance(d, dict):
        return f"{field}: must be an object, got {type(d).__name__}"
    why = _unknown(d, _LINK_KEYS, field)
    if why:
        return why
    for k in ("loss", "duplicate", "reorder"):
        if k in d and (why := _probability(d[k], f"{field}.{k}")):
            return why
    for k in ("latency", "jitter"):
        if k in d and (why := _seconds(d[k], f"{field}.{k}")):
            return why
    b = d.get("burst")
    if b is not None:
        if not isinstance(b, dict):
            return f"{field}.burst: must be an object or null, got {type(b).__name__}"
        why = _unknown(b, _BURST_KEYS, f"{field}.burst")
        if why:
            return why
        for k in ("p_enter", "p_exit"):
            if k not in b:
                return f"{field}.burst.{k}: missing"
        for k in _BURST_KEYS:
            if k in b and (why := _probability(b[k], f"{field}.burst.{k}")):
                return why
    return None


def _check_spec(spec) -> Optional[str]:
    """Every value of an impairment spec (the ``impair`` command), so that
    impair.ImpairmentConfig.from_dict takes it without raising and its delays and offsets are
    at most one day."""
    if not isinstance(spec, dict):
        return "impair needs an object 'spec'"
    why = _unknown(spec, _SPEC_KEYS, "spec")
    if why:
        return why
    if "default" in spec and (why := _check_link(spec["default"], "spec.default")):
        return why
    links = spec.get("links", {})
    if not isinstance(links, dict) or len(links) > CONTROL_MAX_ENTRIES:
        return f"spec.links: must be an object of at most {CONTROL_MAX_ENTRIES} links"
    for k, v in links.items():
        m = _LINK_TEXT.fullmatch(k) if isinstance(k, str) else None
        if m is None or int(m.group(1)) > MAX_ID or int(m.group(2)) > MAX_ID:
            return f"spec.links: {_short(k)} is not a link \"sender->receiver\" of robot ids"
        if why := _check_link(v, f"spec.links.{k}"):
            return why
    skew = spec.get("skew", {})
    if not isinstance(skew, dict) or len(skew) > CONTROL_MAX_ENTRIES:
        return f"spec.skew: must be an object of at most {CONTROL_MAX_ENTRIES} clock offsets"
    for k, v in skew.items():
        if not isinstance(k, str) or _ID_TEXT.fullmatch(k) is None or int(k) > MAX_ID:
            return f"spec.skew: {_short(k)} is not a robot id"
        if why := _seconds(v, f"spec.skew.{k}", signed=True):
            return why
    seed = spec.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 64:
        return f"spec.seed: must be an integer in [0, 2^64), got {_short(seed)}"
    return None


def check_control(msg: dict, now_wall: Optional[float] = None) -> Optional[str]:
    """None if msg is a known command that an agent can apply, else a one-line reason naming
    the field. Never raises. A message it passes cannot make the agent raise:

    - ``start``: ``t0`` a finite number within one day of ``now_wall`` (the receiver's
      ``time.time()``; None: read it now);
    - ``impair``: every value of ``spec`` (known keys only; probabilities in [0, 1]; durations
      finite, >= 0 and at most one day; clock offsets at most one day either way; link and
      robot keys of ids 1..65535, at most 65535 of each; seed in [0, 2^64)): what
      ``impair.ImpairmentConfig.from_dict`` takes;
    - ``partition``: ``groups`` at most 1024 lists of distinct robot ids, 65535 ids in all;
      ``oneway`` a boolean;
    - ``freeze``, ``unfreeze``, ``heal``, ``leave``: no fields.

    Keys a command does not use are ignored (a newer orchestrator may send more)."""
    if not isinstance(msg, dict):
        return "a control message is a JSON object"
    cmd = msg.get("cmd")
    if not isinstance(cmd, str) or cmd not in CONTROL_COMMANDS:
        return f"unknown command {_short(cmd)}"
    if cmd == "start":
        t0 = _real(msg.get("t0"))
        if t0 is None or not math.isfinite(t0):
            return "start needs a finite number 't0' (wall-clock seconds of mission time 0)"
        now = time.time() if now_wall is None else now_wall
        if not abs(t0 - now) <= CONTROL_MAX_SKEW_S:
            return (f"start: t0 = {t0!r} is more than one day from this robot's clock "
                    f"({now!r})")
    elif cmd == "impair":
        why = _check_spec(msg.get("spec"))
        if why:
            return why if why.startswith("impair") else f"impair: {why}"
    elif cmd == "partition":
        groups = msg.get("groups")
        if not isinstance(groups, list) or not all(isinstance(g, list) for g in groups):
            return "partition needs 'groups': a list of lists of robot ids"
        if len(groups) > CONTROL_MAX_GROUPS:
            return f"partition: at most {CONTROL_MAX_GROUPS} groups, got {len(groups)}"
        n = sum(len(g) for g in groups)
        if n > MAX_ID:
            return f"partition: at most {MAX_ID} robot ids in all, got {n}"
        seen: set = set()
        for gi, g in enumerate(groups):
            for i in g:
                if not _is_id(i):
                    return f"partition: groups[{gi}] holds {_short(i)}, not a robot id 1..65535"
                if i in seen:
                    return f"partition: robot {i} is in two groups"
                seen.add(i)
        if not isinstance(msg.get("oneway", False), bool):
            return "partition 'oneway' must be a boolean"
    return None


# -- relay batches ------------------------------------------------------------------------------
# A relay (``ringleader relay``) forwards the robots' state messages in batches so that each robot
# receives one Zenoh message per relay flush instead of one per peer (docs/protocol.md, "Relays").
# Format v1: b"RB", version u8 = 1, reserved u8 = 0, count u16, then count records of
# (sender id u16 named by the key the relay received it on, 112-byte state message as sent).
# Format v2 (when some record is not 112 bytes: a state message v2): version u8 = 2, records of
# (sender id u16, size u16 = 112 or 128, the message). A batch of 112-byte records is v1, so
# the paper's missions send the bytes they always did.
# The relay validates nothing but the sizes; every robot decodes and checks each record itself.

BATCH_HEADER = struct.Struct("<2sBBH")
BATCH_MAX = 1024
_REC = 2 + STATE_SIZE


def encode_batch(records) -> bytes:
    """records: iterable of (sender id, payload of 112 or 128 bytes); at most BATCH_MAX.
    Batch v1 when every payload is 112 bytes, else v2 (each record with its size)."""
    recs = list(records)[:BATCH_MAX]
    v2 = any(len(p) != STATE_SIZE for _, p in recs)
    parts = [BATCH_HEADER.pack(b"RB", 2 if v2 else 1, 0, len(recs))]
    for sid, payload in recs:
        parts.append(struct.pack("<HH", sid, len(payload)) if v2 else struct.pack("<H", sid))
        parts.append(payload)
    return b"".join(parts)


def decode_batch(payload) -> Optional[list]:
    """[(sender id, payload bytes), ...] or None if the batch itself is malformed (bad header,
    size not matching its count). Never raises."""
    try:
        n = len(payload)
        if n < BATCH_HEADER.size:
            return None
        mg, ver, res, count = BATCH_HEADER.unpack_from(payload, 0)
        if mg != b"RB" or ver not in (1, 2) or res != 0 or count > BATCH_MAX:
            return None
        if ver == 2:
            return _decode_batch_v2(bytes(payload), count)
        if n != BATCH_HEADER.size + count * _REC:
            return None
        b = bytes(payload)
        out = []
        off = BATCH_HEADER.size
        for _ in range(count):
            out.append((b[off] | (b[off + 1] << 8), b[off + 2:off + _REC]))
            off += _REC
        return out
    except (TypeError, struct.error, ValueError):
        return None


def _decode_batch_v2(b: bytes, count: int) -> Optional[list]:
    """The records of a batch v2 (sender u16, size u16 in STATE_SIZES, message), or None if a
    size is wrong or the records do not end exactly at the end."""
    out = []
    off = BATCH_HEADER.size
    n = len(b)
    for _ in range(count):
        if n - off < 4:
            return None
        sid, size = b[off] | (b[off + 1] << 8), b[off + 2] | (b[off + 3] << 8)
        if size not in STATE_SIZES or n - off - 4 < size:
            return None
        out.append((sid, b[off + 4:off + 4 + size]))
        off += 4 + size
    return out if off == n else None
