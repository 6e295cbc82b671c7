#!/usr/bin/env python3
"""The CPU one robot process (``ringleader agent``, its Zenoh thread included) spends per control
tick in the relay topology, without a 64-robot swarm around it: A/B of two installations.

M real agents (default 16) run as Zenoh clients of one router in this process, which is also
their relay: it takes their states and, every control period, publishes one batch of the states
of all N robots (default 64: the M real ones' latest and N - M simulated here with the core's
robot node, so each robot takes in a batch of N - 1 peers as at 64). Each agent's CPU (the time on a
CPU of all its threads, /proc/PID/task/*/schedstat) is read at mission second 3 and one second before the end. With
``--python`` given several times the runs alternate between those interpreters (each an
installed ringleader: e.g. a baseline venv and this worktree's), ``--rounds`` times, so the
comparison is side by side on the same machine state.

Prints one JSON object a run (python, round, robot_cpu_us_per_tick: mean over the agents,
its median and spread, and the agents' delivery of the batch records) and the mean per
interpreter; saves them in benchmarks/results/agent_cpu[_TAG].json.

    python3 benchmarks/bench_agent_cpu.py [--agents 16] [--n 64] [--seconds 10] [--rounds 3]
        [--python PY ...] [--tag TAG]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import save, use_repo_python  # noqa: E402
from bench_swarm_scale import PERIOD, scenario  # noqa: E402

use_repo_python()


def _cpu_s(pid: int) -> float:
    """Seconds on a CPU of every thread of process pid (/proc/PID/task/*/schedstat, ns)."""
    tot = 0
    for t in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{t}/schedstat") as f:
                tot += int(f.read().split()[0])
        except (OSError, ValueError, IndexError):
            pass
    return tot / 1e9


def run(py: str, agents: int, n: int, seconds: float, folder: Path) -> dict:
    import zenoh

    from ringleader.scenario import load_scenario
    from ringleader.sim.runtime import NetworkModel, RobotRuntime
    from ringleader.transport import codec
    from ringleader.transport.zenoh_link import free_port, limit_runtime_threads, open_router

    folder.mkdir(parents=True, exist_ok=True)
    path = scenario(n, seconds, folder)
    scn = load_scenario(str(path))
    ids = sorted(r.id for r in scn.robots)
    real = ids[:agents]
    model = NetworkModel.from_scenario(scn, {}, None)
    sims = {r.id: RobotRuntime(scn, r.id, position=r.position, velocity=r.velocity,
                               incarnation=1, impairments=model.config_for(r.id, ids))
            for r in scn.robots if r.id not in real}
    swarm = f"cpu{os.getpid()}"
    ep = f"tcp/127.0.0.1:{free_port()}"
    router = open_router([ep])
    states = router.declare_subscriber(f"ringleader/{swarm}/state/*",
                                       zenoh.handlers.RingChannel(4 * n))
    pub = router.declare_publisher(f"ringleader/{swarm}/batch/1",
                                   congestion_control=zenoh.CongestionControl.DROP)
    lead = 4.0 + 0.25 * agents  # wall seconds for the agents to start
    t0 = time.time() + lead
    env = limit_runtime_threads()
    procs = []
    out = folder / f"out-{len(list(folder.glob('out-*')))}"
    out.mkdir(parents=True)
    for rid in real:
        cmd = [py, "-m", "ringleader.swarm.agent", "--scenario", str(path), "--id", str(rid),
               "--swarm", swarm, "--mode", "client", "--connect", ep, "--relayed",
               "--relays", "1", "--t0", repr(t0), "--incarnation", "1",
               "--stats-out", str(out / f"robot{rid}.json")]
        procs.append(subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL,
                                      stdout=subprocess.DEVNULL,
                                      stderr=open(out / f"robot{rid}.log", "wb")))
    latest: dict = {}
    marks: dict = {}
    t_a, t_b = 3.0, seconds - 1.0
    k = 0
    while True:
        t = k * PERIOD
        if t > seconds + 1e-9:
            break
        wait = t0 + t - time.time()
        if wait > 0:
            time.sleep(wait)
        while True:
            s = states.try_recv()
            if s is None:
                break
            rid = codec.id_from_key(str(s.key_expr))
            if rid in real:
                latest[rid] = s.payload.to_bytes()
        recs = [(i, rt.tick(t)) for i, rt in sims.items()] + sorted(latest.items())
        latest = {}
        pub.put(codec.encode_batch(recs))
        for name, at in (("a", t_a), ("b", t_b)):
            if name not in marks and t >= at:
                marks[name] = (time.time(), [_cpu_s(p.pid) for p in procs])
        k += 1
    for p in procs:
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            p.kill()
    pub.undeclare()
    states.undeclare()
    router.close()
    (wa, ca), (wb, cb) = marks["a"], marks["b"]
    per = [1e6 * (b - a) / (wb - wa) * PERIOD for a, b in zip(ca, cb)]
    stats = [json.loads((out / f"robot{rid}.json").read_text()) for rid in real
             if (out / f"robot{rid}.json").exists()]
    sent = {s["id"]: s["sent"] for s in stats}
    got = sum(s["peers"]["accepted"] for s in stats)
    should = sum(len(ids) - 1 for _ in stats) * (len(range(k)) - 2)
    return {"python": py, "agents": agents, "n": n, "seconds": seconds,
            "robot_cpu_us_per_tick": statistics.fmean(per),
            "robot_cpu_us_per_tick_median": statistics.median(per),
            "robot_cpu_us_per_tick_min": min(per), "robot_cpu_us_per_tick_max": max(per),
            "accepted_ratio": got / should if should else None,
            "late_ticks": sum(s["late_ticks"] for s in stats),
            "agents_reported": len(stats), "agents_sent_min": min(sent.values(), default=0),
            "load_before": os.getloadavg()[0]}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", type=int, default=16)
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--python", action="append",
                    help="an interpreter with ringleader installed (default this one); "
                    "several: the runs alternate between them")
    ap.add_argument("--tag")
    args = ap.parse_args()
    if not 1 <= args.agents < args.n:
        ap.error("--agents: 1 .. n - 1")
    if args.seconds < 6.0:
        ap.error("--seconds: at least 6")
    pys = args.python or [sys.executable]
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for rnd in range(args.rounds):
            order = pys[rnd % len(pys):] + pys[:rnd % len(pys)]
            for py in order:
                row = run(py, args.agents, args.n, args.seconds, Path(d) / f"r{rnd}")
                row["round"] = rnd
                print(json.dumps(row), flush=True)
                rows.append(row)
    mean = {py: statistics.fmean(r["robot_cpu_us_per_tick"] for r in rows if r["python"] == py)
            for py in pys}
    print(json.dumps({"mean_robot_cpu_us_per_tick": mean}), flush=True)
    save("agent_cpu" + (f"_{args.tag}" if args.tag else ""),
         {"command": " ".join(sys.argv), "rows": rows, "mean_robot_cpu_us_per_tick": mean})
    return 0


if __name__ == "__main__":
    sys.exit(main())
