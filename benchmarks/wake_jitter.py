#!/usr/bin/env python3
"""How late a periodic 50 Hz sleeper wakes on this machine, and what a wake-up costs.

A robot process sleeps until its next tick; so do the relays and the router between messages.
This measures the platform alone (no Zenoh, no ringleader): a loop that sleeps to the next 20 ms
deadline and records how late it woke, and the thread CPU time that each sleep-and-wake cost.
It sets the floor under the swarm's tick lateness and state ages (docs/performance.md).

    python3 benchmarks/wake_jitter.py [--ticks 1000] [--quick]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import save  # noqa: E402


def run(ticks: int, period: float = 0.02) -> dict:
    late = []
    cpu = []
    nxt = time.monotonic()
    for _ in range(ticks):
        nxt += period
        c0 = time.thread_time()
        w = nxt - time.monotonic()
        if w > 0:
            time.sleep(w)
        late.append(time.monotonic() - nxt)
        cpu.append(time.thread_time() - c0)
    late.sort()
    cpu.sort()
    n = len(late)
    return {
        "ticks": n,
        "period_s": period,
        "late_p50_s": late[n // 2],
        "late_p99_s": late[min(n - 1, int(0.99 * n))],
        "late_max_s": late[-1],
        "share_late_over_5ms": sum(x > 0.005 for x in late) / n,
        "share_late_over_one_period": sum(x > period for x in late) / n,
        "wake_cpu_p50_s": cpu[n // 2],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ticks", type=int, default=1000)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    r = run(100 if a.quick else a.ticks)
    print(f"{r['ticks']} sleeps to a 20 ms deadline: late p50 {r['late_p50_s'] * 1e3:.2f} ms, "
          f"p99 {r['late_p99_s'] * 1e3:.1f} ms, max {r['late_max_s'] * 1e3:.1f} ms; "
          f"{r['share_late_over_5ms']:.1%} over 5 ms late, {r['share_late_over_one_period']:.1%} "
          f"over a period; thread CPU per sleep-and-wake p50 {r['wake_cpu_p50_s'] * 1e6:.0f} us")
    print("saved", save("quick/wake_jitter" if a.quick else "wake_jitter", r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
