#!/usr/bin/env python3
"""simulate's network mode (netsim.py): wall time per control tick for N robots on a ring, no
impairment, and how it grows with N. With --compare PYTHON (another checkout's interpreter, e.g.
one built from an older commit), the same runs with that package, interleaved in one run, and the
ratio.

    python3 benchmarks/bench_netsim.py [--n 8,16,32,64] [--seconds 10] [--compare OTHER/python]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import save, table, use_repo_python  # noqa: E402

SCN = """name = "netsim{n}"
[robot]
mass = 1.0
damping = 1.0
kd = 9.0
max_force = 50.0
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
t_end = {t_end}
dt = 0.001
"""

CHILD = r"""
import json, math, sys, time
from ringleader.scenario import load_scenario
from ringleader.sim import simulate
scn = load_scenario(sys.argv[1])
t = time.perf_counter()
res = simulate(scn)
wall = time.perf_counter() - t
ticks = round(scn.run.t_end / scn.network.control_period) + 1
print(json.dumps({"wall_s": wall, "ticks": ticks}))
"""


def scenario(n: int, t_end: float, d: Path) -> Path:
    import math

    pts = [(4 * math.cos(2 * math.pi * i / n), 4 * math.sin(2 * math.pi * i / n)) for i in range(n)]
    p = d / f"ring{n}.toml"
    p.write_text(SCN.format(n=n, t_end=t_end, robots="\n".join(
        f"[[robots]]\nposition = [{x:.6f}, {y:.6f}]" for x, y in pts)))
    return p


def run(python: str, path: Path) -> dict:
    out = subprocess.run([python, "-c", CHILD, str(path)], capture_output=True, text=True,
                         check=True, timeout=1800)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", default="8,16,32,64")
    ap.add_argument("--seconds", type=float, default=10.0, help="mission seconds per run")
    ap.add_argument("--compare", help="another interpreter with ringleader installed")
    a = ap.parse_args()
    use_repo_python()
    ns = [int(x) for x in a.n.split(",")]
    d = Path(tempfile.mkdtemp())
    rows, out = [], {"seconds": a.seconds, "runs": []}
    for n in ns:
        p = scenario(n, a.seconds, d)
        ours = run(sys.executable, p)
        rec = {"n": n, "ticks": ours["ticks"], "ms_per_tick": 1e3 * ours["wall_s"] / ours["ticks"]}
        row = [n, f"{rec['ms_per_tick']:.3f}", f"{1e3 * rec['ms_per_tick'] / n:.1f}"]
        if a.compare:
            other = run(a.compare, p)
            rec["other_ms_per_tick"] = 1e3 * other["wall_s"] / other["ticks"]
            rec["ratio_other_over_ours"] = rec["other_ms_per_tick"] / rec["ms_per_tick"]
            row += [f"{rec['other_ms_per_tick']:.3f}", f"{rec['ratio_other_over_ours']:.2f}x"]
        out["runs"].append(rec)
        rows.append(row)
    head = ["N", "ms / tick", "us / robot-tick"]
    if a.compare:
        head += ["other ms / tick", "other / ours"]
    print(f"simulate's network mode, {a.seconds:g} s of mission at 50 Hz, no impairment:")
    print(table(head, rows))
    print("saved", save("netsim", out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
