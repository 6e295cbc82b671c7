#!/usr/bin/env python3
"""Whole-machine stalls of this VM, and the floor they put under a 50 Hz swarm's state ages.

Two sleeper processes (nothing else of ours running) each wake every 2 ms and record every
wake-up more than 5 ms late (a stall). A stall seen by both at the same time is the whole machine
stopped (the hypervisor ran something else), not one process starved. The figures:

  stalls_over_{5,20,40}ms_per_s   stalls of process A longer than that, per second
  coincident_share                of A's stalls over 20 ms, the share that B saw too
  stalled_share                   share of the time A spent in stalls over 5 ms
  steal_s                         CPU seconds /proc/stat counts as stolen meanwhile
  floor_catch_up_share            modelled share of a 50 Hz robot's control ticks that use a
                                  peer state older than two periods (40 ms) because of these
                                  stalls alone, when missed ticks are caught up back to back
                                  (ringleader agent), a state taking --path-ms to arrive

The model: every stall of A, at a uniformly random phase of the 20 ms tick grid, stops every
process at once; the ticks due during it run at its end, before anything sent during it arrives,
with the newest peer state the last one that arrived before it (docs/performance.md).

    python3 benchmarks/vm_pauses.py [--seconds 60] [--path-ms 2] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import save, steal_s  # noqa: E402

SLEEPER = r"""
import json, sys, time
period, n, out = 0.002, int(sys.argv[1]), sys.argv[2]
stalls, nxt = [], time.monotonic()
for _ in range(n):
    nxt += period
    w = nxt - time.monotonic()
    if w > 0:
        time.sleep(w)
    now = time.monotonic()
    late = now - nxt
    if late > 0.005:
        stalls.append((nxt, late))
    if late > period:
        nxt = now  # one record per stall, not one per missed wake-up
json.dump(stalls, open(out, "w"))
"""


def floor_share(stalls: list, seconds: float, path_s: float, period: float = 0.02,
                trials: int = 200, seed: int = 1) -> float:
    """Modelled share of control ticks using a peer state older than 2 periods (see above)."""
    rng = random.Random(seed)
    bad = 0.0
    for _t, length in stalls:
        n = 0
        for _ in range(trials):
            u = rng.uniform(0.0, period)  # the first tick due after the stall began, from its start
            newest = (u - period) if (u - period + path_s) < 0.0 else (u - 2 * period)
            k = 0
            while u + k * period < length:  # ticks due during the stall run at its end
                if u + k * period - newest > 2 * period + 1e-12:
                    n += 1
                k += 1
        bad += n / trials
    return bad / (seconds / period)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--path-ms", type=float, default=2.0,
                    help="how long a state takes to reach a peer when nothing stalls (ms)")
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    seconds = 5.0 if a.quick else a.seconds
    n = int(seconds / 0.002)
    with tempfile.TemporaryDirectory() as d:
        outs = [os.path.join(d, f"{k}.json") for k in "ab"]
        s0 = steal_s()
        procs = [subprocess.Popen([sys.executable, "-c", SLEEPER, str(n), o]) for o in outs]
        for p in procs:
            p.wait()
        s1 = steal_s()
        steal = s1 - s0 if s0 is not None and s1 is not None else None
        sa, sb = (json.load(open(o)) for o in outs)
    long_a = [(t, x) for t, x in sa if x > 0.020]
    both = sum(1 for t, x in long_a if any(tb < t + x and t < tb + xb for tb, xb in sb))
    r = {
        "seconds": seconds,
        "stalls_over_5ms_per_s": len(sa) / seconds,
        "stalls_over_20ms_per_s": len(long_a) / seconds,
        "stalls_over_40ms_per_s": sum(1 for _t, x in sa if x > 0.040) / seconds,
        "stall_max_s": max((x for _t, x in sa), default=0.0),
        "coincident_share": both / len(long_a) if long_a else None,
        "stalled_share": sum(x for _t, x in sa) / seconds,
        "steal_s": steal,
        "path_s": a.path_ms / 1e3,
        "floor_catch_up_share": floor_share(sa, seconds, a.path_ms / 1e3),
    }
    print(f"{seconds:.0f} s, two sleepers: stalls over 5/20/40 ms: "
          f"{r['stalls_over_5ms_per_s']:.2f}/{r['stalls_over_20ms_per_s']:.2f}/"
          f"{r['stalls_over_40ms_per_s']:.2f} per s (max {r['stall_max_s'] * 1e3:.0f} ms); "
          f"{(r['coincident_share'] or 0):.0%} of those over 20 ms seen by both; "
          f"{r['stalled_share']:.1%} of the time stalled; steal "
          f"{'n/a' if steal is None else f'{steal:.2f} s'}; "
          f"modelled ticks with a state older than 40 ms: {r['floor_catch_up_share']:.2%}")
    print("saved", save("quick/vm_pauses" if a.quick else "vm_pauses", r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
