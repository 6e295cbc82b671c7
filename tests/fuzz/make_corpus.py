"""Write the fuzzers' seed corpus, tests/fuzz/corpus/<target>/ (docs/fuzzing.md).

    python3 tests/fuzz/make_corpus.py          # rewrites every target's directory

The state messages and batches are made by the Python codec (ringleader.transport.codec), so the
seeds are the bytes a Python robot sends; the near misses are one field or one byte off. The
peers and node targets read a script of operations; the layouts here are the ones documented at
the top of cpp/tests/fuzz/fuzz_peers.cpp and fuzz_node.cpp (and fuzz_check.hpp's read_msg). Deterministic: the same files
every run. Needs Python 3 only (the codec is pure Python; the compiled module is not imported).
"""

from __future__ import annotations

import argparse
import math
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))

from ringleader.transport import codec  # noqa: E402

__all__ = ["wire_seeds", "peers_seeds", "node_seeds", "main"]

INF = math.inf
NAN = math.nan


def state(id: int, inc: int = 1, seq: int = 1, t: float = 0.0, status: int = 0, **kw) -> bytes:
    """One state message as a Python robot sends it (defaults: a robot at rest, no obstacle)."""
    f = dict(x=1.0, y=-2.0, vx=0.5, vy=0.0, q=10.0, r_min=INF, lx=0.5, ly=0.0, lvx=0.1, lvy=0.0,
             wall=1.7e9)
    f.update(kw)
    return codec.encode(id, inc, seq, t, f["x"], f["y"], f["vx"], f["vy"], f["q"], f["r_min"],
                        f["lx"], f["ly"], f["lvx"], f["lvy"], status=status, wall=f["wall"])


def patched(b: bytes, offset: int, value: bytes) -> bytes:
    return b[:offset] + value + b[offset + len(value):]


def wire_seeds() -> dict[str, bytes]:
    """fuzz_wire: valid messages and batches, and near misses of each rule."""
    ok = state(3, 7, 41, 1.25)
    s = {
        "active.bin": ok,
        "frozen_obstacle.bin": state(2, 1, 9, 3.5, status=codec.STATUS_FROZEN, r_min=0.75),
        "leaving.bin": state(65535, 0xFFFFFFFF, 0xFFFFFFFF, 40.0, status=codec.STATUS_LEAVING),
        "joining.bin": state(9, 2, 1, 0.0, status=codec.STATUS_JOINING, q=0.0, r_min=0.0),
        "truncated.bin": ok[:111],
        "oversized.bin": ok + b"\x00",
        "bad_magic.bin": patched(ok, 0, b"RM"),
        "bad_version.bin": patched(ok, 2, b"\x02"),
        "bad_status.bin": state(3, status=4),
        "flags_set.bin": patched(ok, 6, b"\x01\x00"),
        "id_zero.bin": state(0),
        "nan_y.bin": state(3, y=NAN),
        "inf_leader.bin": state(3, lx=INF),
        "rmin_minus_inf.bin": state(3, r_min=-INF),
        "negative_q.bin": state(3, q=-1.0),
        "negative_rmin.bin": state(3, r_min=-0.5),
        "batch.bin": codec.encode_batch([(3, ok), (5, state(5, 2, 3, 1.2)), (4, ok),
                                         (2, state(2, y=NAN))]),
        "batch_empty.bin": codec.encode_batch([]),
    }
    s["empty.bin"] = b""
    s["batch_short.bin"] = s["batch.bin"][:-1]
    s["batch_bad_reserved.bin"] = patched(s["batch.bin"], 3, b"\x01")
    s["batch_count_over.bin"] = struct.pack("<2sBBH", b"RB", 1, 0, 1025)
    return s


# -- the peers target's script (fuzz_peers.cpp) ----------------------------------------------------

def i8(v: int) -> int:
    if not -128 <= v <= 127:
        raise ValueError(f"i8 out of range: {v}")
    return v & 0xFF


def msg(id: int, inc: int = 1, seq: int = 1, status: int = 0, dt: int = 0, x: int = 4, y: int = -8,
        q: int = 100, rmin: int = 255, raw: tuple[int, float] | None = None, vx: int = 2,
        lx: int = 2, lvx: int = 0) -> bytes:
    """read_msg()'s 16 (+8) bytes: stamp now + 0.1 s x dt, x, y, vx, lx, lvx in quarters, q in
    tenths, rmin in tenths (255: +inf), raw = (field index in wire order, value) for any float."""
    b = bytes([id, inc, seq, status, i8(dt), i8(x), i8(y), i8(vx), 0, i8(lx), 0, i8(lvx), 0, q,
               rmin])
    if raw is None:
        return b + bytes([15])
    return b + bytes([raw[0]]) + struct.pack("<d", raw[1])


def key_byte(key: int) -> int:
    """The key byte of offer raw / the second form of offer's key: k mod 10 - 1 = key."""
    return 130 + key + 1


def offer(m: bytes, key: int | None = None) -> bytes:
    """Op 0: the message on its own key (None) or on robot key's key (-1: no key check)."""
    return bytes([0]) + m + bytes([0 if key is None else key_byte(key)])


def offer_raw(payload: bytes, key: int = -1) -> bytes:
    return bytes([1, key_byte(key), len(payload)]) + payload


def batch(records: list[tuple[int, bytes]], corrupt: int = 0) -> bytes:
    out = bytes([2, len(records), corrupt])
    for sender, m in records:
        out += bytes([sender]) + m
    return out


def batch_raw(payload: bytes) -> bytes:
    return bytes([3]) + struct.pack("<H", len(payload)) + payload


BEGIN = bytes([4])


def dead(id: int) -> bytes:
    return bytes([5, id])


def alive(id: int) -> bytes:
    return bytes([6, id])


def forget(id: int) -> bytes:
    return bytes([7, id])


def expire(max_out: int = 4) -> bytes:
    """Op 8: at most max_out ids written (5: no output array)."""
    return bytes([8, max_out])


def advance(twentieths: int) -> bytes:
    """The receiver's clock moves on by 0.05 s x twentieths."""
    return bytes([9, twentieths])


def lagging(max_age: int = 2, window: int = 20) -> bytes:
    return bytes([10, max_age, window])


def reset(self_id: int, timeout: int = 9, max_id: int = 0, max_peers: int = 0) -> bytes:
    return bytes([11, self_id, timeout, max_id, max_peers])


def header(self_id: int = 1, timeout: int = 9, max_id: int = 0, max_peers: int = 0) -> bytes:
    """Receiver id, silent timeout (0.1 s x (timeout + 1): 9 is 1 s; 255: -1 s, invalid),
    largest mission id (0: 65535; 255: 0, invalid; else max_id mod 9 + 1) and slots used at most
    (0: the capacity, 4; 5: invalid)."""
    return bytes([self_id, timeout, max_id, max_peers])


def peers_seeds() -> dict[str, bytes]:
    """fuzz_peers: one script per rule of peers.hpp's header comment."""
    s = {}
    s["basic.bin"] = (header() + offer(msg(2)) + offer(msg(3)) + offer(msg(4)) + advance(4)
                      + offer(msg(2, seq=2)) + offer(msg(3, seq=1)) + lagging() + advance(16)
                      + expire() + offer(msg(1)))
    s["capacity.bin"] = (header() + b"".join(offer(msg(i)) for i in range(2, 9)) + advance(30)
                         + expire(2) + offer(msg(8, seq=2)) + offer(msg(7, seq=2))
                         + offer(msg(6, seq=2)) + offer(msg(5, seq=2)) + offer(msg(4, seq=2))
                         + advance(25) + expire(5) + reset(2, 255) + offer(msg(3))
                         + reset(1, 9, 0, 2) + offer(msg(2)) + offer(msg(3)) + offer(msg(4))
                         + forget(2) + offer(msg(4)) + reset(1, 9, 0, 5) + offer(msg(2)))
    s["restart_dead.bin"] = (header(5) + offer(msg(3, 1, 1)) + advance(2) + dead(3)
                             + offer(msg(3, 1, 2, dt=-1)) + offer(msg(3, 1, 3, dt=3))
                             + dead(3) + alive(3) + offer(msg(3, 2, 1)) + offer(msg(3, 1, 9))
                             + forget(3) + offer(msg(3, 2, 2)))
    s["leaving.bin"] = (header(2, 19) + offer(msg(4)) + offer(msg(6))
                        + offer(msg(4, seq=2, status=codec.STATUS_LEAVING, dt=10)) + dead(4)
                        + advance(10) + lagging(1, 50) + advance(11) + expire()
                        + offer(msg(6, seq=2, status=codec.STATUS_LEAVING, dt=-2))
                        + offer(msg(7, status=codec.STATUS_FROZEN))
                        + offer(msg(8, status=codec.STATUS_JOINING)))
    s["batch.bin"] = (header(1) + BEGIN
                      + batch([(2, msg(2)), (1, msg(1)), (3, msg(3)), (4, msg(3, seq=2))])
                      + batch([(2, msg(2)), (3, msg(3))]) + BEGIN + batch([(2, msg(2, seq=2))])
                      + batch([(5, msg(5))], corrupt=1) + batch([(5, msg(5))], corrupt=2)
                      + batch([]) + batch([(0, msg(0)), (9, msg(8))]))
    s["forged.bin"] = (header(1) + offer(msg(3, 1, 1)) + offer(msg(3, 255, 255), key=-1)
                       + offer(msg(3, 1, 2)) + advance(25) + expire() + offer(msg(3, 1, 3))
                       + offer(msg(4, 1, 1), key=3) + offer(msg(4, 1, 1), key=0))
    s["nonfinite.bin"] = (header(1) + offer(msg(2, raw=(2, NAN))) + offer(msg(2, raw=(6, INF)))
                          + offer(msg(3, raw=(6, -INF))) + offer(msg(3, raw=(10, 1e308)))
                          + offer(msg(3, seq=2, raw=(0, 1e300))) + offer(msg(4, raw=(5, -0.0)))
                          + lagging(0, 255) + expire())
    s["foreign.bin"] = (header(1, 9, 4) + offer(msg(6)) + offer(msg(5)) + BEGIN
                        + batch([(7, msg(7)), (5, msg(5, seq=2)), (8, msg(3))]) + advance(30)
                        + offer(msg(5, seq=3)) + reset(1, 9, 255) + offer(msg(8)))
    codec_batch = codec.encode_batch([(2, state(2, 1, 5, 0.0)), (3, state(3, 1, 5, 0.0)),
                                      (1, state(1, 1, 5, 0.0)), (4, state(5, 1, 5, 0.0))])
    s["codec_bytes.bin"] = (header(1) + offer_raw(state(2, 1, 1, 0.0), key=2)
                            + offer_raw(state(3, 1, 1, 0.0, y=NAN), key=3)
                            + offer_raw(state(3, 1, 1, 0.0)[:100], key=3)
                            + offer_raw(state(3, 1, 1, 0.0), key=4) + BEGIN
                            + batch_raw(codec_batch) + batch_raw(codec_batch[:-3])
                            + advance(2) + lagging() + expire() + reset(3, 0)
                            + batch_raw(codec_batch))
    return s


# -- the node target's script (fuzz_node.cpp) -----------------------------------------------------

HAS_LEADER, JOINING, FIXED, TIGHT, OUTSIDE2, FLOAT, MAX_ID8, OWN_FORCE = (1 << i for i in range(8))


def node_header(id: int = 1, flags: int = HAS_LEADER, max_force: int = 19, consensus: int = 128,
                kp: int = 0, fx: int = 0, fy: int = 0, period: int = 1, x: int = 8, y: int = 0,
                obstacles: tuple = ()) -> bytes:
    """fuzz_node's header: id mod 8 + 1 (so id - 1 here), flags, max_force 0.25 x (b + 1)
    (19: 5), consensus b / 255, leader kp 0.1 x b, leader force 0.05 x (fx, fy), period
    0.01 s x (b + 1), start 0.25 x (x, y), obstacles ((cx, cy, hx, hy), ...)."""
    b = bytes([id - 1, flags, max_force, consensus, kp, i8(fx), i8(fy), period, i8(x), i8(y),
               len(obstacles)])
    for cx, cy, hx, hy in obstacles:
        b += bytes([i8(cx), i8(cy), hx, hy])
    return b


def n_offer(m: bytes, key: int | None = None) -> bytes:
    return bytes([0]) + m + bytes([0 if key is None else key_byte(key)])


def n_offer_raw(payload: bytes, key: int = -1) -> bytes:
    return bytes([1, key_byte(key), len(payload)]) + payload


def n_batch(records: list[tuple[int, bytes]]) -> bytes:
    out = bytes([2, len(records)])
    for sender, m in records:
        out += bytes([sender]) + m
    return out


def n_batch_raw(payload: bytes) -> bytes:
    return bytes([3]) + struct.pack("<H", len(payload)) + payload


N_BEGIN = bytes([4])


def presence(id: int, alive: bool) -> bytes:
    return bytes([5, id, int(alive)])


def n_advance(hundredths: int) -> bytes:
    return bytes([6, hundredths])


def tick(periods: int = 1, advance: bool = True, wall: float = 1.7e9) -> bytes:
    """Op 7: the clock moves on by periods x period, then one tick (integrating if advance)."""
    return bytes([7, periods, int(advance)]) + struct.pack("<d", wall)


FROZEN, UNFROZEN, LEAVE, STAND_STILL = (bytes([8, c]) for c in range(4))
N_RESET = bytes([9])


def ring(ids: tuple[int, ...], ticks: int, seq0: int = 1, **kw) -> bytes:
    """Each peer says its state (stamped now), then the node ticks; `ticks` times."""
    out = b""
    for k in range(ticks):
        for j, i in enumerate(ids):
            out += n_offer(msg(i, seq=seq0 + k, x=[8, -8, 0, 0][j % 4], y=[0, 0, 8, -8][j % 4],
                               **kw))
        out += tick()
    return out


def node_seeds() -> dict[str, bytes]:
    """fuzz_node: a formation, each plausibility rule, joining, batches and presence, commands."""
    s = {}
    s["formation.bin"] = node_header() + ring((2, 3, 4), 25)
    # tight bounds: workspace 20, speed 5, charge 5, stamps 0.1 s ahead, leader copies within 1
    s["tight_bounds.bin"] = (node_header(flags=HAS_LEADER | TIGHT | MAX_ID8)
                             + ring((2, 3), 3, q=10)
                             + n_offer(msg(2, seq=9, q=10, raw=(1, 100.0)))  # outside
                             + n_offer(msg(3, seq=9, q=10, dt=5))            # 0.5 s ahead
                             + n_offer(msg(4, q=10, raw=(7, 50.0)))          # leader copy outside
                             + n_offer(msg(5, q=10, raw=(3, 30.0)))          # too fast
                             + n_offer(msg(6, q=200))                        # charge too large
                             + n_offer(msg(7, q=10, raw=(7, 3.0)))           # leader copy far off
                             + n_offer(msg(8, q=10, raw=(8, 0.75))) + tick() + tick())
    s["joining.bin"] = (node_header(flags=HAS_LEADER | JOINING, kp=5) + tick() + tick()
                        + ring((2, 3), 5) + N_RESET + tick(30) + tick())
    s["batch_presence.bin"] = (node_header(3) + N_BEGIN
                               + n_batch([(2, msg(2)), (3, msg(3)), (4, msg(4)), (1, msg(1))])
                               + n_batch([(2, msg(2)), (5, msg(5)), (6, msg(6))]) + tick()
                               + presence(2, False) + N_BEGIN + n_batch([(2, msg(2, seq=2))])
                               + tick() + presence(2, True) + n_batch([(2, msg(2, seq=3))])
                               + tick() + n_advance(80) + tick() + tick(0))
    s["float_obstacles.bin"] = (node_header(flags=HAS_LEADER | FLOAT, fx=4, kp=10, period=3,
                                            obstacles=((12, 0, 10, 10), (-6, 6, 4, 20)))
                                + ring((2, 3, 4), 20, rmin=5))
    s["commands.bin"] = (node_header(1, flags=HAS_LEADER | OUTSIDE2, consensus=255)
                         + ring((2, 3), 3) + FROZEN + tick() + UNFROZEN + tick(advance=False)
                         + STAND_STILL + tick(wall=NAN) + LEAVE + tick() + tick(0)
                         + N_RESET + ring((3, 4), 2))
    s["own_force.bin"] = (node_header(4, flags=HAS_LEADER | FIXED | OWN_FORCE, max_force=0)
                          + ring((2, 3, 5), 5))
    # A peer's state stamped long ago (only stamps ahead are refused) with a leader velocity
    # within the speed bound: a joining robot carries its leader copy forward to now.
    s["joining_old_stamp.bin"] = (node_header(flags=HAS_LEADER | JOINING | TIGHT) + tick()
                                  + n_offer(msg(2, q=10, lvx=8, raw=(0, -1e300))) + tick()
                                  + ring((2, 3), 3, seq0=2, q=10))
    s["joining_stamp_1000s_ago.bin"] = (node_header(flags=HAS_LEADER | JOINING | TIGHT) + tick()
                                        + n_offer(msg(2, q=10, lvx=20, raw=(0, -1000.0)))
                                        + tick() + ring((2, 3), 3, seq0=2, q=10))
    cb = codec.encode_batch([(2, state(2, 1, 5, 0.0)), (3, state(3, 1, 5, 0.0)),
                             (1, state(1, 1, 5, 0.0)), (4, state(5, 1, 5, 0.0))])
    s["codec_bytes.bin"] = (node_header() + n_offer_raw(state(2, 1, 1, 0.0), key=2)
                            + n_offer_raw(state(3, 1, 1, 0.0, y=NAN), key=3)
                            + n_offer_raw(state(3, 1, 1, 0.0, lx=1e300), key=3)
                            + n_offer_raw(state(3, 1, 1, 0.0)[:60], key=3) + N_BEGIN
                            + n_batch_raw(cb) + n_batch_raw(cb[:-1]) + tick()
                            + n_offer_raw(state(4, 0xFFFFFFFF, 1, 0.02), key=4) + tick())
    return s


TARGETS = {"wire": wire_seeds, "peers": peers_seeds, "node": node_seeds}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "tests" / "fuzz" / "corpus",
                    help="corpus root (default: tests/fuzz/corpus)")
    args = ap.parse_args(argv)
    total = 0
    for target, make in TARGETS.items():
        d = args.out / target
        d.mkdir(parents=True, exist_ok=True)
        seeds = make()
        for old in d.iterdir():
            if old.is_file() and old.name not in seeds:
                old.unlink()
        for name, data in seeds.items():
            (d / name).write_bytes(data)
            total += len(data)
        print(f"{d}: {len(seeds)} files")
    print(f"{total} bytes in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
