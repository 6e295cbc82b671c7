#!/usr/bin/env python3
"""Soak: N robot processes (default 16) at 50 Hz for M minutes (default 10), their memory and CPU.

Runs `ringleader swarm` (speed 1, mesh, no impairment) on a generated scenario: N robots on a ring
about a fixed leader, control period 0.02 s, t_end = M minutes. Every --interval seconds of
mission time (default 60) it reads, for each robot process and for the orchestrator:

  rss_mb        VmRSS from /proc/PID/status
  anon_mb       RssAnon from the same: the anonymous pages (the heap), what a leak grows; VmRSS
                also counts the file-backed pages of the shared libraries, which the kernel
                takes back when the machine (or its cgroup) is short of memory, so VmRSS can
                fall by 10 MB in a minute while nothing was freed
  cpu_s         utime + stime from /proc/PID/stat (all its threads: the Zenoh thread too)

and prints one line per sample (min / median / max over the robots of the RSS and of the CPU
time per control tick over the last interval: CPU seconds / ticks, ms). At the end it prints, for
each robot, its RSS at every sample and the least-squares slope of RSS against time over the
samples from --fit-from (default minute 2) on, in MB per hour (the goal, issue 9: under 1 MB per
robot per hour), of VmRSS and of RssAnon, and its CPU ms per tick at every interval; the same for the orchestrator (its
observer keeps what it saw for trajectory.csv). Saves everything in
benchmarks/results/soak_nN_mM[_TAG].json (--quick: benchmarks/results/quick/soak.json, not
kept).

    nice -n 10 python3 benchmarks/bench_soak.py [--robots 16] [--minutes 10] [--interval 60]
    python3 benchmarks/bench_soak.py --quick      # 4 robots, 2 minutes, a sample every 15 s

The machine's load average is recorded with each sample (other work on the machine inflates the
CPU per tick; it does not change the memory figures).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Optional

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fixed_ring_scenario, save, steal_s, table, use_repo_python  # noqa: E402

use_repo_python()

PERIOD = 0.02  # the scenario's control period (mission s)
CLK = os.sysconf("SC_CLK_TCK")



def scenario(n: int, t_end: float, folder: Path) -> Path:
    radius = max(3.0, 1.5 * n / (2 * math.pi))  # neighbours ~1.5 apart on the ring
    robots = "\n".join(
        f"[[robots]]\nposition = [{0.9 * radius * math.cos(2 * math.pi * k / n + 0.1):.6f}, "
        f"{0.9 * radius * math.sin(2 * math.pi * k / n + 0.1):.6f}]" for k in range(n))
    p = folder / f"soak{n}.toml"
    p.write_text(fixed_ring_scenario(f"soak{n}", radius, robots, t_end, PERIOD))
    return p


def robot_pids(swarm: str) -> dict[int, int]:
    """{pid: robot id} of the running `ringleader agent` processes of this swarm."""
    out = {}
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            cmd = (Path("/proc") / d / "cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"ringleader.swarm.agent" in cmd and swarm.encode() in cmd and b"--id" in cmd:
            try:
                out[int(d)] = int(cmd[cmd.index(b"--id") + 1])
            except (ValueError, IndexError):
                pass
    return out


def read_proc(pid: int) -> Optional[dict]:
    """{rss_mb, anon_mb, file_mb, cpu_s} of a process (VmRSS, RssAnon, RssFile of
    /proc/PID/status, utime + stime of /proc/PID/stat), or None if it is gone."""
    want = {"VmRSS:": "rss_mb", "RssAnon:": "anon_mb", "RssFile:": "file_mb"}
    out: dict = {}
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            k = line.split(maxsplit=1)[0] if line else ""
            if k in want:
                out[want[k]] = int(line.split()[1]) / 1024.0
        stat = Path(f"/proc/{pid}/stat").read_text()
        fields = stat[stat.rindex(")") + 2:].split()  # after the command name
        out["cpu_s"] = (int(fields[11]) + int(fields[12])) / CLK  # utime, stime (fields 14, 15)
    except (OSError, ValueError, IndexError):
        return None
    return out if "rss_mb" in out else None


def slope_mb_per_h(ts: list[float], ys: list[float]) -> Optional[float]:
    """Least-squares slope of ys (MB) against ts (s), in MB per hour; None with < 2 points."""
    if len(ts) < 2:
        return None
    mt, my = statistics.fmean(ts), statistics.fmean(ys)
    den = sum((t - mt) ** 2 for t in ts)
    if den == 0:
        return None
    return sum((t - mt) * (y - my) for t, y in zip(ts, ys)) / den * 3600.0


class Progress:
    """The orchestrator's progress lines ('[swarm] t = X / T ...'), read on a thread: mission time
    now = (wall - t0) x speed, t0 taken from the latest line."""

    def __init__(self, proc, speed: float):
        self.proc = proc
        self.speed = speed
        self.t0: Optional[float] = None
        self.lines: list[str] = []
        self.th = threading.Thread(target=self._read, daemon=True)
        self.th.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            del self.lines[:-50]
            if line.startswith("[swarm] t ="):
                try:
                    t = float(line.split("=")[1].split("/")[0])
                except ValueError:
                    continue
                if t > 0.0:
                    self.t0 = time.time() - t / self.speed

    def now(self) -> Optional[float]:
        return None if self.t0 is None else (time.time() - self.t0) * self.speed


def run(n: int, minutes: float, interval: float, fit_from: float, folder: Path) -> dict:
    t_end = minutes * 60.0
    path = scenario(n, t_end + 1.0, folder)
    out = folder / "out"
    swarm = f"soak{n}-{os.getpid()}"
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(path), "--out", str(out),
           "--speed", "1", "--no-gif", "--swarm-name", swarm]
    load0, steal0 = os.getloadavg(), steal_s()
    orc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    prog = Progress(orc, 1.0)
    samples: list[dict] = []
    try:
        deadline = time.time() + 120.0 + n
        while prog.now() is None:
            if orc.poll() is not None or time.time() > deadline:
                raise SystemExit("bench_soak: the swarm did not start:\n"
                                 + "\n".join(prog.lines[-5:]) + orc.stderr.read()[-2000:])
            time.sleep(0.1)
        pids = robot_pids(swarm)
        if len(pids) != n:
            raise SystemExit(f"bench_soak: {len(pids)} robot processes of {n}")
        k = 0
        print(f"bench_soak: {n} robots, {minutes:g} min, a sample every {interval:g} s "
              f"(swarm {swarm})", flush=True)
        print(f"{'t_s':>6} {'rss_min':>8} {'rss_med':>8} {'rss_max':>8} {'anon_med':>8} "
              f"{'ms/tick_min':>11} "
              f"{'ms/tick_med':>11} {'ms/tick_max':>11} {'orch_rss':>8} {'load1':>6}", flush=True)
        while k * interval <= t_end + 1e-9:
            target = k * interval
            while (prog.now() or 0.0) < target:
                if orc.poll() is not None:
                    break
                time.sleep(min(0.5, max(0.01, target - (prog.now() or 0.0))))
            t = prog.now()
            s = {"t": t, "wall": time.time(), "load1": os.getloadavg()[0], "robots": {},
                 "orchestrator": read_proc(orc.pid)}
            for pid, rid in pids.items():
                r = read_proc(pid)
                if r is not None:
                    s["robots"][str(rid)] = {"pid": pid, **r}
            samples.append(s)
            _print_sample(samples)
            k += 1
            if orc.poll() is not None:
                break
        _so, se = orc.communicate(timeout=600)
    finally:
        if orc.poll() is None:
            orc.kill()
            orc.wait()
        for pid in robot_pids(swarm):
            try:
                os.kill(pid, 9)
            except ProcessLookupError:
                pass
    steal1 = steal_s()
    res = summarize(samples, n, fit_from)
    res.update({"robots": n, "minutes": minutes, "interval_s": interval, "fit_from_s": fit_from,
                "orchestrator_exit": orc.returncode, "orchestrator_stderr": se[-2000:],
                "load_before": load0, "load_after": os.getloadavg(),
                "steal_s": (steal1 - steal0) if steal0 is not None and steal1 is not None
                else None, "samples": samples})
    return res


def _cpu_ms_per_tick(a: dict, b: dict, dt: float) -> Optional[float]:
    if a is None or b is None or dt <= 0:
        return None
    return (b["cpu_s"] - a["cpu_s"]) / (dt / PERIOD) * 1000.0


def _print_sample(samples: list[dict]) -> None:
    s = samples[-1]
    rss = [r["rss_mb"] for r in s["robots"].values()]
    anon = [r.get("anon_mb", math.nan) for r in s["robots"].values()]
    cpu = []
    if len(samples) > 1:
        p = samples[-2]
        dt = s["t"] - p["t"]
        for rid, r in s["robots"].items():
            v = _cpu_ms_per_tick(p["robots"].get(rid), r, dt)
            if v is not None:
                cpu.append(v)

    def f(xs, fn):
        return f"{fn(xs):.2f}" if xs else "-"

    orch = s["orchestrator"]["rss_mb"] if s["orchestrator"] else float("nan")
    print(f"{s['t']:6.0f} {f(rss, min):>8} {f(rss, statistics.median):>8} {f(rss, max):>8} "
          f"{f(anon, statistics.median):>8} "
          f"{f(cpu, min):>11} {f(cpu, statistics.median):>11} {f(cpu, max):>11} "
          f"{orch:8.1f} {s['load1']:6.2f}", flush=True)


def summarize(samples: list[dict], n: int, fit_from: float) -> dict:
    ids = sorted({int(r) for s in samples for r in s["robots"]})
    def fit(pts: list, key: str) -> Optional[float]:
        xy = [(t, r[key]) for t, r in pts if t >= fit_from - 1.0 and r.get(key) is not None]
        return slope_mb_per_h([t for t, _ in xy], [y for _, y in xy])

    def spread(xs: list) -> dict:
        xs = [x for x in xs if x is not None]
        return {"min": min(xs) if xs else None, "median": statistics.median(xs) if xs else None,
                "max": max(xs) if xs else None}

    per: dict = {}
    for rid in ids:
        pts = [(s["t"], s["robots"][str(rid)]) for s in samples if str(rid) in s["robots"]]
        cpu = [_cpu_ms_per_tick(a[1], b[1], b[0] - a[0]) for a, b in zip(pts, pts[1:])]
        per[str(rid)] = {
            "rss_mb": [r["rss_mb"] for _, r in pts],
            "anon_mb": [r.get("anon_mb") for _, r in pts],
            "rss_slope_mb_per_h": fit(pts, "rss_mb"),
            "anon_slope_mb_per_h": fit(pts, "anon_mb"),
            "cpu_ms_per_tick": cpu,
        }
    orch = [(s["t"], s["orchestrator"]) for s in samples if s["orchestrator"]]
    cpus = [c for v in per.values() for c in v["cpu_ms_per_tick"] if c is not None]
    return {
        "times_s": [s["t"] for s in samples],
        "per_robot": per,
        "rss_slope_mb_per_h": spread([v["rss_slope_mb_per_h"] for v in per.values()]),
        "anon_slope_mb_per_h": spread([v["anon_slope_mb_per_h"] for v in per.values()]),
        "cpu_ms_per_tick": {"median": statistics.median(cpus) if cpus else None,
                            "max": max(cpus) if cpus else None},
        "orchestrator": {"rss_mb": [r["rss_mb"] for _, r in orch],
                         "anon_mb": [r.get("anon_mb") for _, r in orch],
                         "rss_slope_mb_per_h": fit(orch, "rss_mb"),
                         "anon_slope_mb_per_h": fit(orch, "anon_mb")},
    }


def _sl(x) -> str:
    return f"{x:+.2f}" if x is not None else "-"


def print_tables(res: dict) -> None:
    times = res["times_s"]
    for key, what in (("rss_mb", "VmRSS"), ("anon_mb", "RssAnon (the heap: what a leak grows)")):
        slope = key.replace("_mb", "_slope_mb_per_h")
        heads = ["robot"] + [f"{t / 60:.1f}m" for t in times] + ["MB/h"]
        rows = []
        for rid, v in sorted(res["per_robot"].items(), key=lambda kv: int(kv[0])):
            rows.append([rid] + [f"{x:.1f}" if x is not None else "-" for x in v[key]]
                        + [_sl(v[slope])])
        o = res["orchestrator"]
        rows.append(["orch"] + [f"{x:.1f}" if x is not None else "-" for x in o[key]]
                    + [_sl(o[slope])])
        print(f"\n{what} (MB) at each sample; slope: least squares from "
              f"t = {res['fit_from_s']:g} s on, MB per hour")
        print(table(heads, rows))
    heads = ["robot"] + [f"{a / 60:.1f}-{b / 60:.1f}m" for a, b in zip(times, times[1:])]
    rows = [[rid] + [f"{c:.3f}" if c is not None else "-" for c in v["cpu_ms_per_tick"]]
            for rid, v in sorted(res["per_robot"].items(), key=lambda kv: int(kv[0]))]
    print("\nCPU per control tick (ms: utime + stime of the process / ticks) in each interval")
    print(table(heads, rows))
    for key, what in (("rss_slope_mb_per_h", "VmRSS"), ("anon_slope_mb_per_h", "RssAnon")):
        sl = res[key]
        print(f"{what} slope per robot (MB/h): min {_sl(sl['min'])}, median "
              f"{_sl(sl['median'])}, max {_sl(sl['max'])}  (goal: under 1)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", type=int, default=16)
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--interval", type=float, default=60.0, help="mission s between samples")
    ap.add_argument("--fit-from", type=float, default=120.0,
                    help="fit the RSS slope over the samples from this mission time (s) on")
    ap.add_argument("--quick", action="store_true",
                    help="a smoke run: 4 robots, 2 minutes, a sample every 15 s, fit from 30 s")
    ap.add_argument("--keep", help="keep the swarm's output under this folder")
    ap.add_argument("--tag", help="added to the results' file name (soak_n16_m10_TAG.json)")
    args = ap.parse_args()
    if args.quick:
        args.robots, args.minutes, args.interval, args.fit_from = 4, 2.0, 15.0, 30.0
    if args.robots < 2 or args.minutes <= 0 or args.interval <= 0:
        ap.error("--robots >= 2, --minutes > 0, --interval > 0")
    with tempfile.TemporaryDirectory() as d:
        folder = Path(args.keep or d)
        folder.mkdir(parents=True, exist_ok=True)
        res = run(args.robots, args.minutes, args.interval, args.fit_from, folder)
    print_tables(res)
    name = "quick/soak" if args.quick else f"soak_n{args.robots}_m{args.minutes:g}"
    if args.tag:
        name += f"_{args.tag}"
    path = save(name, res)
    print("saved", path, file=sys.stderr)
    return 0 if res["orchestrator_exit"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
