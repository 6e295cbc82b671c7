#!/usr/bin/env python3
"""Two shell commands side by side: run in interleaved pairs (A then B, B then A, ...), each
timed in wall time and in CPU time (user + system of the command and of every descendant it
waited for: getrusage's RUSAGE_CHILDREN), then the medians and the median of the pairs'
differences A - B, and in how many pairs B was the faster (docs/performance.md, "End to end":
how each change was measured against the code before it, with the two versions installed in
two venvs).

    python3 benchmarks/ab_commands.py "VENV_A/bin/ringleader simulate S.toml --out /tmp/a" \\
        "VENV_B/bin/ringleader simulate S.toml --out /tmp/b" [--pairs 40] [--tag TAG]

On a noisy machine the pairs' differences say more than either median: the two commands of a
pair ran within a second of each other.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import median, save  # noqa: E402


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("a", help="command A (a shell command line)")
    ap.add_argument("b", help="command B")
    ap.add_argument("--pairs", type=int, default=30)
    ap.add_argument("--tag", default="", help="saved as benchmarks/results/ab_TAG.json")
    args = ap.parse_args()
    got: dict = {"a": {"wall": [], "cpu": []}, "b": {"wall": [], "cpu": []}}
    for i in range(args.pairs):
        for who in (("a", "b") if i % 2 == 0 else ("b", "a")):
            cmd = args.a if who == "a" else args.b
            c0, t0 = _children_cpu(), time.perf_counter()
            r = subprocess.run(cmd, shell=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
            wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
            if r.returncode != 0:
                raise SystemExit(f"ab_commands: {who.upper()} failed ({r.returncode}): "
                                 f"{r.stderr.strip()[-2000:]}")
            got[who]["wall"].append(wall)
            got[who]["cpu"].append(cpu)
    out: dict = {"a": args.a, "b": args.b, "pairs": args.pairs, "all_s": got}
    for k in ("wall", "cpu"):
        a, b = got["a"][k], got["b"][k]
        d = [x - y for x, y in zip(a, b)]
        faster = sum(x > 0 for x in d)
        out[k] = {"median_a_s": median(a), "median_b_s": median(b),
                  "median_a_minus_b_s": median(d), "b_faster_in": faster}
        print(f"{k}: A {median(a) * 1e3:.1f} ms  B {median(b) * 1e3:.1f} ms  "
              f"median(A - B) {median(d) * 1e3:+.1f} ms  B faster in {faster}/{args.pairs}")
    if args.tag:
        save(f"ab_{args.tag}", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
