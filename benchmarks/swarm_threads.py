#!/usr/bin/env python3
"""Per thread, what the processes of a running swarm cost per control tick: wake-ups (voluntary
context switches), preemptions (involuntary), and CPU time, read from /proc before and after a
window, summed by kind (robot: a `ringleader agent`; router: `ringleader router`) and thread name
(`python`: the interpreter's main thread; `app-0`, ...: Zenoh's runtime threads), per process.

Start a swarm first (bench_secure.py, bench_swarm_scale.py, or `ringleader swarm`), then:

    python3 benchmarks/swarm_threads.py [--after 11] [--window 2] [--period 0.02] [--tag TAG]

waits --after seconds, reads /proc, waits --window seconds, reads again, prints one line per
(kind, thread name) and saves the rows in benchmarks/results/swarm_threads[_TAG].json. A process
or thread that ends within the window is left out. Linux only; no ringleader import (it only
reads /proc), so it runs with any Python.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def swarm_processes() -> dict[int, str]:
    """{pid: 'robot' | 'router'} of the ringleader agents (not standby interpreters) and routers
    running now."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{d}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"ringleader.swarm.agent" in cmd and b"--standby" not in cmd:
            out[int(d)] = "robot"
        elif b"ringleader.swarm.router" in cmd:
            out[int(d)] = "router"
    return out


def threads(pid: int) -> dict[str, tuple]:
    """{tid: (name, voluntary switches, involuntary switches, CPU ns)} of one process."""
    got = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return got
    for t in tids:
        base = f"/proc/{pid}/task/{t}"
        try:
            status = Path(f"{base}/status").read_text()
            name = Path(f"{base}/comm").read_text().strip()
            cpu_ns = int(Path(f"{base}/schedstat").read_text().split()[0])
        except (OSError, ValueError, IndexError):
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        got[t] = (name, int(fields["voluntary_ctxt_switches"]),
                  int(fields["nonvoluntary_ctxt_switches"]), cpu_ns)
    return got


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--after", type=float, default=11.0, help="seconds to wait first")
    ap.add_argument("--window", type=float, default=2.0, help="seconds between the two reads")
    ap.add_argument("--period", type=float, default=0.02, help="control period (s)")
    ap.add_argument("--tag", default="")
    a = ap.parse_args()
    time.sleep(a.after)
    procs = swarm_processes()
    before = {p: threads(p) for p in procs}
    t0 = time.monotonic()
    time.sleep(a.window)
    dt = time.monotonic() - t0
    after = {p: threads(p) for p in procs}
    ticks = dt / a.period
    per_kind = {k: sum(1 for v in procs.values() if v == k) for k in ("robot", "router")}
    agg: dict = {}
    for p, kind in procs.items():
        for t, (name, vol, invol, cpu) in after[p].items():
            if t not in before[p]:
                continue
            _n, vol0, invol0, cpu0 = before[p][t]
            row = agg.setdefault((kind, name), [0, 0, 0, 0])
            row[0] += vol - vol0
            row[1] += invol - invol0
            row[2] += cpu - cpu0
            row[3] += 1
    rows = []
    print(f"{per_kind['robot']} robot and {per_kind['router']} router processes, "
          f"{dt:.2f} s ({ticks:.0f} ticks); per process and tick:")
    for (kind, name), (vol, invol, cpu, n) in sorted(agg.items()):
        if vol == invol == cpu == 0:
            continue  # (an idle thread)
        m = per_kind[kind] * ticks
        r = {"kind": kind, "thread": name, "threads": n, "wakeups_per_tick": vol / m,
             "preemptions_per_tick": invol / m, "cpu_us_per_tick": cpu / 1000.0 / m}
        rows.append(r)
        print(f"  {kind:6} {name:8} ({n:3} threads)  wake-ups {r['wakeups_per_tick']:5.2f}  "
              f"preempted {r['preemptions_per_tick']:5.2f}  CPU {r['cpu_us_per_tick']:7.1f} us")
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"swarm_threads{'_' + a.tag if a.tag else ''}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({"processes": per_kind, "window_s": dt, "period_s": a.period,
                               "rows": rows}, indent=1) + "\n")
    os.replace(tmp, path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
