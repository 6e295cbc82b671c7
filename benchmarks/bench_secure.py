#!/usr/bin/env python3
"""The cost of --secure (mutual TLS and access control) and of a second router, side by side.

For each N (default 16 and 64) runs `ringleader swarm` (speed 1, no impairment) on the scale
benchmark's generated scenario (bench_swarm_scale.py: N robots on a ring, period 0.02 s, a
mission of --seconds) in the topology that carries 64 robots here: robots as Zenoh clients of
routers that are also the relays (`--routers K --agent-mode client --relays K --router-relay`,
the routers started by the orchestrator, so their CPU is counted), in these conditions, in one
run, the order rotated with --repeat:

  plain-1     one router, no --secure
  secure-1    one router, --secure (certificates made by ringleader keys in a temporary folder)
  plain-2     two routers (robot r's own first), no --secure
  secure-2    two routers, --secure

Prints one JSON object a run (n, condition, delivery_ratio, age_p50_s, age_p99_s,
tick_lateness_p99_s, cpu_cores, cpu_per_robot_pct; robot_cpu_us_per_tick, the CPU of one robot
process (its Zenoh thread included) per control tick, and routers_cpu_cores, both read from
/proc every 0.25 s over the last seconds - 3 s of the mission; the machine's 1-minute load average before
and after it, and per hop: what the robots sent, what each router's relay received, superseded,
took twice (duplicates) and forwarded, how its bursts ended, and what the robots took in) and
the ratios secure/plain per N, and saves them in benchmarks/results/secure[_TAG].json.

    python3 benchmarks/bench_secure.py [--n 16 --n 64] [--seconds 8] [--repeat 1]
        [--conditions plain-1,secure-1,plain-2,secure-2] [--keep DIR] [--tag TAG]
        [--robot-nice N]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import relay_counters_of, save, use_repo_python  # noqa: E402
from bench_swarm_scale import PERIOD, _pooled_pct, scenario  # noqa: E402

use_repo_python()

CONDITIONS = ("plain-1", "secure-1", "plain-2", "secure-2")
def relay_counters(agents: Path) -> list[dict]:
    """Each router's relay counters, from the line it prints at exit (router*.log)."""
    return [c for f in sorted(agents.glob("router*.log"))
            for c in relay_counters_of(f.read_text(errors="replace"))]


def _procs(root: int) -> dict:
    """{pid: (kind, CPU jiffies)} of the processes under ``root`` (its descendants): kind
    "robot" (a ringleader agent), "router" or "other", CPU utime + stime from /proc/PID/stat."""
    parent, cpu = {}, {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                st = f.read()
        except OSError:
            continue
        f = st[st.rindex(")") + 2:].split()  # (the command name may hold spaces)
        parent[int(d)] = int(f[1])
        cpu[int(d)] = int(f[11]) + int(f[12])
    out = {}
    for pid in cpu:
        p, seen = parent.get(pid), 0
        while p not in (None, 0, 1, root) and seen < 64:
            p, seen = parent.get(p), seen + 1
        if p != root:
            continue
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                argv = f.read().split(b"\0")
        except OSError:
            continue
        kind = ("robot" if b"agent" in argv or b"ringleader.swarm.agent" in argv
                else "router" if b"router" in argv or b"ringleader.swarm.router" in argv
                else "other")
        out[pid] = (kind, cpu[pid])
    return out


def _steady_cpu(samples: list, n: int, window_s: float) -> dict:
    """CPU per robot process per control tick (us) and the routers' (cores), over the last
    ``window_s`` wall seconds during which all n robot processes were running, ending half a
    second before the first of them left (the end of the mission): the robots' steady state,
    without their start-up (imports, connecting) or their exit."""
    full = [(t, ps) for t, ps in samples if sum(k == "robot" for k, _ in ps.values()) >= n]
    if len(full) < 2:
        return {}
    t_end = full[-1][0] - 0.5
    t_beg = t_end - window_s
    win = [(t, ps) for t, ps in full if t_beg <= t <= t_end]
    if len(win) < 2:
        return {}
    (ta, a), (tb, b) = win[0], win[-1]
    hz = os.sysconf("SC_CLK_TCK")
    rob = sum(b[p][1] - a[p][1] for p in b if p in a and b[p][0] == "robot") / hz
    rtr = sum(b[p][1] - a[p][1] for p in b if p in a and b[p][0] == "router") / hz
    dt = tb - ta
    return {"steady_window_s": round(dt, 2),
            "robot_cpu_us_per_tick": 1e6 * rob / dt / n * PERIOD,
            "robot_cpu_per_robot_pct": 100.0 * rob / dt / n,
            "routers_cpu_cores": rtr / dt}


def run(n: int, seconds: float, cond: str, folder: Path, keys: Path,
        robot_nice: int = 0) -> dict:
    secure, routers = cond.split("-")[0] == "secure", int(cond.split("-")[1])
    folder.mkdir(parents=True, exist_ok=True)
    path = scenario(n, seconds, folder)
    out = folder / f"out{n}-{cond}"
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(path), "--out", str(out),
           "--speed", "1", "--quiet", "--no-gif", "--routers", str(routers), "--agent-mode",
           "client", "--relays", str(routers), "--router-relay"]
    if secure:
        cmd += ["--secure", str(keys)]
    if robot_nice:
        cmd += ["--robot-nice", str(robot_nice)]
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.time()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    samples: list = []  # (wall s, {pid: (kind, jiffies)}) every 0.25 s: the steady-state CPU
    done = threading.Event()

    def sample() -> None:
        while not done.wait(0.25):
            samples.append((time.time(), _procs(proc.pid)))

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    try:
        so, se = proc.communicate(timeout=900)
    finally:
        done.set()
        th.join()
    r = subprocess.CompletedProcess(cmd, proc.returncode, so, se)
    wall = time.time() - t0
    load_after = os.getloadavg()[0]
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if r.returncode != 0:
        return {"n": n, "condition": cond, "error": r.stderr.strip().splitlines()[-3:],
                "load_before": load, "load_after": load_after}
    stats = [json.loads(f.read_text()) for f in sorted((out / "agents").glob("robot*.json"))]
    delivered = sum(s["peers"]["accepted"] for s in stats)
    should = sum(s["sent"] - 2 for s in stats) * (n - 1)  # (as bench_swarm_scale counts it)
    pooled: dict = {}
    for s in stats:
        for k, v in s.get("age_periods", {}).items():
            pooled[int(k)] = pooled.get(int(k), 0) + v
    late = [s["tick_lateness_p99_s"] for s in stats if s["tick_lateness_p99_s"] is not None]
    relays = relay_counters(out / "agents")
    hops = {  # robot -> router (its relay) -> robots
        "robots_sent": sum(s["sent"] for s in stats),
        "relays_received": [x["received"] for x in relays],  # (their own robots', if split)
        "relays_left_to_others": [x["left_to_other_relays"] for x in relays],
        "relays_superseded": [x["superseded"] for x in relays],
        "relays_duplicates": [x["duplicates"] for x in relays],
        "relays_forwarded": [x["forwarded"] for x in relays],
        "robots_batches": sum(s.get("batches", 0) for s in stats),
        "robots_accepted": delivered,
        "robots_relay_switches": sum(s.get("relay_switches", 0) for s in stats),
        "robots_direct_ticks": sum(s.get("direct_ticks", 0) for s in stats),
        "robots_forgot_for_silence": sum(1 for s in stats for f in s.get("forgotten", [])
                                         if isinstance(f, dict) and f.get("why") == "silent"),
    }
    return {"n": n, "condition": cond, "secure": secure, "routers": routers,
            "robot_nice": robot_nice,
            "delivery_ratio": delivered / should if should else None,
            "age_p50_s": _pooled_pct(pooled, 0.50, PERIOD),
            "age_p99_s": _pooled_pct(pooled, 0.99, PERIOD),
            "tick_lateness_p99_s": max(late) if late else None,
            "cpu_cores": cpu / wall, "cpu_per_robot_pct": 100.0 * cpu / wall / n,
            **_steady_cpu(samples, n, max(1.0, seconds - 3.0)),
            "wall_s": wall, "mission_s": seconds, "load_before": load,
            "load_after": load_after, "hops": hops, "relays": relays}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, action="append")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--conditions", default=",".join(CONDITIONS))
    ap.add_argument("--keep", help="keep each run's swarm output (agents' statistics and logs, "
                    "the routers' logs) under this folder")
    ap.add_argument("--tag", help="save as results/secure_TAG.json")
    ap.add_argument("--robot-nice", type=int, default=0,
                    help="ringleader swarm --robot-nice N: the robots yield to the routers")
    args = ap.parse_args()
    conds = [c for c in args.conditions.split(",") if c]
    for c in conds:
        if c not in CONDITIONS:
            ap.error(f"--conditions: {c!r} is not one of {', '.join(CONDITIONS)}")
    ns = args.n or [16, 64]
    rows = []
    with tempfile.TemporaryDirectory() as d:
        if args.keep:
            d = args.keep
            Path(d).mkdir(parents=True, exist_ok=True)
        keys = Path(d) / "keys"
        from ringleader.swarm.keys import issue

        issue(keys, robots=range(1, max(ns) + 1), routers=2)
        for rep in range(args.repeat):
            for n in ns:
                order = conds[rep % len(conds):] + conds[:rep % len(conds)]
                for c in order:
                    row = run(n, args.seconds, c, Path(d) / f"rep{rep}", keys,
                              args.robot_nice)
                    row["repeat"] = rep
                    print(json.dumps(row), flush=True)
                    rows.append(row)
    ratios = {}
    for n in ns:
        for k in (1, 2):
            p = [r for r in rows if r["n"] == n and r.get("condition") == f"plain-{k}"
                 and "error" not in r]
            s = [r for r in rows if r["n"] == n and r.get("condition") == f"secure-{k}"
                 and "error" not in r]
            if p and s:
                mean = lambda xs, f: sum(x[f] for x in xs) / len(xs)  # noqa: E731
                ratios[f"n{n}-routers{k}"] = {
                    f: mean(s, f) / mean(p, f) for f in ("cpu_cores", "age_p99_s",
                                                         "delivery_ratio") if mean(p, f)}
    print(json.dumps({"secure_over_plain": ratios}), flush=True)
    save("secure" + (f"_{args.tag}" if args.tag else ""),
         {"command": " ".join(sys.argv), "rows": rows, "secure_over_plain": ratios})
    return 0


if __name__ == "__main__":
    sys.exit(main())
