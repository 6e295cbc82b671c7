#!/usr/bin/env python3
"""One robot's control tick with N - 1 peers, in one process (no Zenoh): the CPU a robot process
spends per tick on what it heard, side by side in one run.

  core batch    the peers' states arrive as relay batches and the core takes them in one call
                (RobotRuntime.offer_batches with a transparent receive path: the relay topology
                with no impairment; the robot node takes the batches in one call)
  per record    the same records, one at a time through the seeded receive path, then decoded and
                checked by the core one call each (what any impairment or partition takes, and the
                mesh's direct messages)

Both then run the same tick of the core's robot node (leader agreement, neighbours, the onboard
loop's 20 physics sub-steps, encoding our state). A moving leader, so the agreement runs. Hot caches: a real
robot among 64 processes pays several times more per tick (docs/performance.md).

    python3 benchmarks/bench_robot_tick.py [--n 64] [--ticks 2000] [--quick]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import save, table, use_repo_python  # noqa: E402

use_repo_python()

SCN = """name = "tick{n}"
[robot]
mass = 1.0
damping = 1.0
kd = 9.0
[formation]
radius = 3.0
ks = 100.0
kr = 10.0
charge = 10.0
[leader]
position = [0.0, 0.0]
force = ["1", "0"]
{robots}
[network]
control_period = 0.02
[run]
t_end = 1000.0
"""


def make(n: int, per_record: bool):
    from ringleader.sim.runtime import RobotRuntime
    from ringleader.scenario import load_scenario

    pts = [(3 * math.cos(2 * math.pi * i / n), 3 * math.sin(2 * math.pi * i / n)) for i in range(n)]
    d = Path(tempfile.mkdtemp())
    p = d / "s.toml"
    p.write_text(SCN.format(n=n, robots="\n".join(
        f"[[robots]]\nposition = [{x:.6f}, {y:.6f}]" for x, y in pts)))
    rt = RobotRuntime(load_scenario(str(p)), 1, position=pts[0])
    if per_record:  # a partition that blocks nobody: the receive path is no longer transparent
        rt.rx.set_partition([list(range(1, n + 1))])
    return rt, pts


def run(n: int, ticks: int, per_record: bool) -> float:
    from ringleader.transport import codec

    rt, pts = make(n, per_record)
    half = n // 2
    total = 0.0
    for k in range(ticks):
        t = k * 0.02
        recs = [(i, codec.encode(i, 1, k + 1, t - 0.02, *pts[i - 1], 0.0, 0.0, 10.0, math.inf,
                                 0.02 * t, 0.0, 0.02, 0.0)) for i in range(2, n + 1)]
        batches = [codec.encode_batch(recs[:half]), codec.encode_batch(recs[half:])]
        t0 = time.perf_counter()
        rt.offer_batches(batches, t)
        rt.tick(t)
        total += time.perf_counter() - t0
    st = rt.stats(ticks * 0.02)["peers"]
    assert st["accepted"] >= (ticks - 1) * (n - 1), st  # every record was taken in
    return total / ticks


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--ticks", type=int, default=2000)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    ticks = 200 if a.quick else a.ticks
    rows, out = [], {"n": a.n, "ticks": ticks, "rounds": []}
    for r in range(3):  # interleaved: the machine's noise hits both alike
        b = run(a.n, ticks, False)
        p = run(a.n, ticks, True)
        out["rounds"].append({"core_batch_s": b, "per_record_s": p})
        rows.append((r + 1, f"{b * 1e6:.1f}", f"{p * 1e6:.1f}", f"{p / b:.2f}x"))
    print(f"one robot's tick, {a.n - 1} peers, {ticks} ticks (microseconds per tick):")
    print(table(["round", "core batch", "per record", "ratio"], rows))
    best_b = min(x["core_batch_s"] for x in out["rounds"])
    best_p = min(x["per_record_s"] for x in out["rounds"])
    out.update(core_batch_best_s=best_b, per_record_best_s=best_p, ratio=best_p / best_b)
    print(f"best: core batch {best_b * 1e6:.1f} us, per record {best_p * 1e6:.1f} us "
          f"({best_p / best_b:.2f}x)")
    print("saved", save("quick/robot_tick" if a.quick else "robot_tick", out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
