#!/usr/bin/env python3
"""Scale of the decentralized runtime: N robot processes at 50 Hz on this machine.

For each N (default 8, 16, 32, 64, 96) runs `ringleader swarm` (speed 1, no impairment) on a
generated scenario: N robots on a ring about a fixed centre, control period 0.02 s, a mission of
--seconds (default 8) mission = wall seconds. Prints, per N, one JSON object on its own line:

  n, rate_hz, delivery_ratio   messages delivered to robots' controllers over those that should
                               have been (each robot's state messages but the final tick's and
                               its 'leaving' one, x (N - 1) receivers)
  age_p50_s, age_p99_s         age of the neighbour states used at control ticks (receiver's
                               clock minus sender's stamp), pooled over all robots' ticks
  age_p99_worst_robot_s        the largest of the robots' own p99 ages (a stricter figure)
  tick_lateness_p99_s          how late control ticks ran against their schedule
  cpu_cores                    CPU seconds of all robot processes / wall seconds of the mission
  zenoh_rtt_s                  raw Zenoh round trip (two plain Python sessions, 64 B, at 50 Hz),
                               measured in the same run before the swarm
  latency_over_raw             our one-way latency (sender's send to observer's drain, p50) over
                               half that raw round trip

  relays                       router+relay: the relay's counters from the router's exit line
                               (received, superseded, forwarded, batches, ...)
  in_step_waits, ...           ticks that waited for lagging peers (agent --catch-up in-step),
                               those whose wait ran out, and the wall seconds waited

and saves all of them in benchmarks/results/swarm_scale[_nN][_TOPOLOGY][_POLICIES][_stall...].json.

    python3 benchmarks/bench_swarm_scale.py [--n 64] [--seconds 8] [--topology router+relay]
        [--catch-up in-step,free] [--repeat R] [--stall MS --stall-every S]

--catch-up in-step,free runs both catch-up policies side by side for each N (--repeat R times,
the order rotated); --stall MS stops every robot at once (stop and resume events in the
generated scenario) for MS milliseconds every --stall-every seconds, the way this VM stalls on
its own, so that the policies meet the same stalls.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fixed_ring_scenario, relay_counters_of, save, steal_s, use_repo_python  # noqa: E402

use_repo_python()

PING = r"""
import json, os, sys, time, zenoh
role, port, n = sys.argv[1], int(sys.argv[2]), int(float(sys.argv[3]))
c = zenoh.Config()
c.insert_json5("scouting/multicast/enabled", "false")
if role == "pong":
    c.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
else:
    c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port}"]))
s = zenoh.open(c)
if role == "pong":
    pub = s.declare_publisher("rtt/pong", express=True)
    sub = s.declare_subscriber("rtt/ping", lambda smp: pub.put(smp.payload.to_bytes()))
    time.sleep(float(n))
    os._exit(0)
got = []
sub = s.declare_subscriber("rtt/pong", lambda smp: got.append(time.perf_counter()))
pub = s.declare_publisher("rtt/ping", express=True)
time.sleep(1.0)
rtts = []
for i in range(n):  # 50 Hz, as the robots send
    k = len(got)
    t = time.perf_counter()
    pub.put(b"x" * 64)
    end = t + 0.5
    while len(got) == k and time.perf_counter() < end:
        time.sleep(0.00002)
    if len(got) > k:
        rtts.append(got[k] - t)
    time.sleep(max(0.0, 0.02 - (time.perf_counter() - t)))
print(json.dumps(sorted(rtts)), flush=True)
os._exit(0)  # a callback subscriber can hang the interpreter's exit (zenoh-python 624)
"""


def zenoh_rtt(n: int = 300) -> float:
    from ringleader.transport.zenoh_link import free_port

    port = free_port()
    pong = subprocess.Popen([sys.executable, "-c", PING, "pong", str(port), str(n * 0.02 + 10)])
    try:
        time.sleep(1.0)
        out = subprocess.run([sys.executable, "-c", PING, "ping", str(port), str(n)],
                             capture_output=True, text=True, timeout=60).stdout
        rtts = json.loads(out.strip().splitlines()[-1])
    finally:
        pong.kill()
        pong.wait()
    return statistics.median(rtts)




def stall_times(t_end: float, stall_ms: float, every: float) -> list[float]:
    """Mission times of the made stalls: every ``every`` s from ``every`` on, each over a second
    before the end."""
    if not (stall_ms > 0 and every > 0):
        return []
    out, t = [], every
    while t + stall_ms / 1000.0 < t_end - 1.0:
        out.append(round(t, 6))
        t += every
    return out


def scenario(n: int, t_end: float, folder: Path, stall_ms: float = 0.0,
             stall_every: float = 0.0) -> Path:
    """The scenario file. With ``stall_ms``: at each of ``stall_times`` every robot is stopped
    (SIGSTOP, a ``stop`` event) and resumed ``stall_ms`` later, all at once: a stall of the
    whole machine as this VM has them on its own (docs/performance.md), made on purpose and the
    same for every policy compared."""
    radius = max(3.0, 1.5 * n / (2 * math.pi))  # neighbours ~1.5 apart on the ring
    robots = "\n".join(
        f"[[robots]]\nposition = [{0.9 * radius * math.cos(2 * math.pi * k / n + 0.1):.6f}, "
        f"{0.9 * radius * math.sin(2 * math.pi * k / n + 0.1):.6f}]" for k in range(n))
    events = "".join(
        f'[[events]]\nt = {t + dt:.6f}\naction = "{act}"\nrobot = {r}\n'
        for t in stall_times(t_end, stall_ms, stall_every)
        for act, dt in (("stop", 0.0), ("resume", stall_ms / 1000.0)) for r in range(1, n + 1))
    p = folder / f"scale{n}.toml"
    p.write_text(fixed_ring_scenario(f"scale{n}", radius, robots, t_end) + events)
    return p


PERIOD = 0.02  # the scenario's control period (s)


def _pooled_pct(hist: dict, q: float, period: float):
    """The q-quantile of a {periods: count} histogram, in seconds."""
    n = sum(hist.values())
    if not n:
        return None
    need, acc = q * n, 0
    for k in sorted(hist):
        acc += hist[k]
        if acc >= need:
            return k * period
    return max(hist) * period


def run_n(n: int, seconds: float, rtt: float, folder: Path, topology: str = "mesh",
          robot_nice: Optional[int] = None, catch_up: str = "in-step",
          stall_ms: float = 0.0, stall_every: float = 0.0) -> dict:
    from ringleader.transport.zenoh_link import free_port

    folder.mkdir(parents=True, exist_ok=True)
    path = scenario(n, seconds, folder, stall_ms, stall_every)
    out = folder / f"out{n}-{topology}-{catch_up}"
    extra, router = [], None
    if topology in ("router", "router+relays", "router+relay"):
        port = free_port()
        ep = f"tcp/127.0.0.1:{port}"
        built_in = topology == "router+relay"
        router = subprocess.Popen([sys.executable, "-m", "ringleader.cli", "router", "--listen",
                                   ep, *(["--relay", "1"] if built_in else [])],
                                  stdout=subprocess.PIPE, text=True)
        router.stdout.readline()  # "listening on ..."
        extra = ["--router", ep, "--agent-mode", "client"]
        if topology == "router+relays":
            extra += ["--relays", "2"]
        elif built_in:
            extra += ["--relays", "1", "--router-relay"]
    steal0 = steal_s()
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.time()
    try:
        r = subprocess.run([sys.executable, "-m", "ringleader.cli", "swarm", str(path), "--out",
                            str(out), "--speed", "1", "--quiet", "--no-gif", *extra,
                            "--catch-up", catch_up,
                            *([] if robot_nice is None else ["--robot-nice", str(robot_nice)])],
                           capture_output=True, text=True, timeout=600)
    finally:
        router_out = ""
        if router is not None:
            router.terminate()
            router_out = router.communicate(timeout=10)[0] or ""  # its relay's exit line
    wall = time.time() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    steal1 = steal_s()
    steal = steal1 - steal0 if steal0 is not None and steal1 is not None else None
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if r.returncode != 0:
        return {"n": n, "topology": topology, "catch_up": catch_up,
                "error": r.stderr.strip().splitlines()[-3:]}
    net = json.loads((out / "network.json").read_text())
    stats = [json.loads(f.read_text()) for f in sorted((out / "agents").glob("robot*.json"))]
    sent = sum(s["sent"] for s in stats)
    delivered = sum(s["peers"]["accepted"] for s in stats)  # unique states taken in
    # every state message should have reached the n - 1 others, but the last two: the one of
    # the final tick (a peer uses tick k's message at tick k + 1, and there is none after t_end)
    # and the "leaving" one (sent when the others are leaving too)
    should = sum(s["sent"] - 2 for s in stats) * (n - 1)
    pooled: dict = {}  # every age used at any robot's tick, in control periods
    for s in stats:
        for k, v in s.get("age_periods", {}).items():
            pooled[int(k)] = pooled.get(int(k), 0) + v
    ages = [s["age_p50"] for s in stats if s["age_p50"] is not None]
    ages99 = [s["age_p99"] for s in stats if s["age_p99"] is not None]
    late = [s["tick_lateness_p99_s"] for s in stats if s["tick_lateness_p99_s"] is not None]
    ticks = sum(s["ticks"] for s in stats)
    lat = net["observer_latency_wall_s"]["p50"]
    return {
        "n": n,
        "topology": topology,
        "catch_up": catch_up,
        "stall_ms": stall_ms,
        "stall_every_s": stall_every,
        "stalls_made": len(stall_times(seconds, stall_ms, stall_every)),
        "robot_nice": robot_nice,
        "rate_hz": ticks / n / seconds,
        "delivery_ratio": delivered / should if should else None,
        "age_p50_s": _pooled_pct(pooled, 0.50, PERIOD),
        "age_p99_s": _pooled_pct(pooled, 0.99, PERIOD),
        "age_p99_worst_robot_s": max(ages99) if ages99 else None,
        "age_p50_median_robot_s": statistics.median(ages) if ages else None,
        "tick_lateness_p99_s": max(late) if late else None,
        "cpu_cores": cpu / wall,
        "cpu_s": cpu,
        # CPU time the hypervisor took from this VM's runnable vCPUs during the run (/proc/stat
        # "steal"), in cores: the platform's share of the noise (docs/performance.md)
        "steal_cores": steal / wall if steal is not None else None,
        "wall_s": wall,
        "mission_s": seconds,
        "messages_sent": sent,
        "zenoh_rtt_s": rtt,
        "latency_p50_s": lat,
        "latency_over_raw": (lat / (rtt / 2)) if lat and rtt else None,
        "hangs": sum(s.get("hangs", 0) for s in stats),
        "direct_ticks": sum(s.get("direct_ticks", 0) for s in stats),
        # ticks that waited for lagging peers (agent --catch-up in-step), those whose wait ran
        # out, and the wall time waited, over all robots
        "in_step_waits": sum(s.get("in_step_waits", 0) for s in stats),
        "in_step_timeouts": sum(s.get("in_step_timeouts", 0) for s in stats),
        "in_step_wait_s": sum(s.get("in_step_wait_s", 0.0) for s in stats),
        # the router's relay (router+relay), from its exit line: what it received, superseded,
        # forwarded (docs/performance.md "64 robots again": where a loss of delivery was)
        "relays": relay_counters_of(router_out),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, action="append", help="one size (repeatable)")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--robot-nice", type=int, help="ringleader swarm --robot-nice (default: its own)")
    ap.add_argument("--topology", choices=["mesh", "router", "router+relays", "router+relay",
                                           "both", "all"],
                    default="both",
                    help="mesh: robots as Zenoh peers (the default runtime); router: robots as "
                    "clients of one `ringleader router` process")
    ap.add_argument("--catch-up", default="in-step",
                    help="the robots' catch-up policy (ringleader swarm --catch-up): in-step, "
                    "free, or both, comma-separated, run side by side for each N")
    ap.add_argument("--stall", type=float, default=0.0, metavar="MS",
                    help="stop every robot (SIGSTOP: stop and resume events) for MS milliseconds "
                    "every --stall-every seconds: the machine's own stalls, made on purpose "
                    "(default 0: none)")
    ap.add_argument("--stall-every", type=float, default=2.0, metavar="S")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run every (N, policy) this many times, the policies' order rotated")
    ap.add_argument("--keep", help="keep each run's swarm output (agents' statistics, "
                    "network.json) under this folder")
    args = ap.parse_args()
    sizes = args.n or [8, 16, 32, 64, 96]
    policies = [p.strip() for p in args.catch_up.split(",") if p.strip()]
    if not policies or any(p not in ("in-step", "free") for p in policies):
        ap.error(f"--catch-up: expected in-step, free or both comma-separated, got {args.catch_up!r}")
    rtt = zenoh_rtt()
    results = []
    with tempfile.TemporaryDirectory() as d:
        if args.keep:
            d = args.keep
            Path(d).mkdir(parents=True, exist_ok=True)
        tops = ({"both": ["mesh", "router"],
                 "all": ["mesh", "router", "router+relays", "router+relay"]}
                .get(args.topology, [args.topology]))
        for rep in range(max(1, args.repeat)):
            order = policies[rep % len(policies):] + policies[:rep % len(policies)]
            for topology in tops:
                for n in sizes:
                    for pol in order:
                        res = run_n(n, args.seconds, rtt, Path(d) / f"rep{rep}", topology,
                                    args.robot_nice, pol, args.stall, args.stall_every)
                        results.append(res)
                        print(json.dumps(res), flush=True)
    name = "swarm_scale" if not args.n else f"swarm_scale_n{'_'.join(map(str, sizes))}"
    if args.topology not in ("both", "router+relays"):  # (the names of the earlier records)
        name += "_" + args.topology.replace("+", "_")
    if policies != ["in-step"]:
        name += "_" + "_".join(p.replace("-", "_") for p in policies)
    if args.stall > 0:
        name += f"_stall{args.stall:g}ms_every{args.stall_every:g}s"
    path = save(name, {"raw_zenoh_rtt_s": rtt, "sizes": results})
    print("saved", path, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
