#!/usr/bin/env python3
"""Baseline for bench_swarm_scale.py: N bare zenoh-python processes in a peer mesh, each
publishing 112 B at 50 Hz on its own key and draining a ring-buffer subscriber to all the others
once per tick, for 8 s -- the least a one-message-per-robot design costs, with none of ringleader.

    python3 benchmarks/raw_zenoh_mesh.py [--n N ...]

Prints one JSON line per N: delivery (others' messages drained over those published x (N - 1);
the last tick's messages are never drained, so ~0.997 is the ceiling at 8 s) and the CPU
seconds of all processes, start-up included; saves results/raw_zenoh_mesh.json.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import resource
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import save  # noqa: E402

SECONDS = 8.0


def child(i: int, ports: list, t0: float) -> None:
    import zenoh

    c = zenoh.Config()
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("listen/endpoints", json.dumps([f"tcp/127.0.0.1:{ports[i]}"]))
    c.insert_json5("connect/endpoints",
                   json.dumps([f"tcp/127.0.0.1:{ports[j]}" for j in range(max(0, i - 2), i)]))
    s = zenoh.open(c)
    sub = s.declare_subscriber("raw/state/*", zenoh.handlers.RingChannel(8192))
    pub = s.declare_publisher(f"raw/state/{i}", congestion_control=zenoh.CongestionControl.DROP)
    got = k = 0
    while time.time() < t0:
        time.sleep(0.001)
    while True:
        due = t0 + k * 0.02
        if due > t0 + SECONDS:
            break
        w = due - time.time()
        if w > 0:
            time.sleep(w)
        while sub.try_recv() is not None:
            got += 1
        pub.put(b"x" * 112)
        k += 1
    print(json.dumps({"i": i, "got": got, "sent": k}), flush=True)
    os._exit(0)  # zenoh-python 624: do not wait for the interpreter's exit


def run(n: int) -> dict:
    ports = random.sample(range(21000, 32000), n)
    t0 = time.time() + 3 + 0.15 * n
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    procs = [subprocess.Popen([sys.executable, __file__, "--child", str(i), json.dumps(ports),
                               repr(t0)], stdout=subprocess.PIPE, text=True) for i in range(n)]
    outs = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    sent = sum(o["sent"] for o in outs)
    got = sum(o["got"] - o["sent"] for o in outs)  # a session also hears its own publications
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"n": n, "delivery": got / (sent * (n - 1)), "cpu_s": cpu, "seconds": SECONDS}


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(int(sys.argv[2]), json.loads(sys.argv[3]), float(sys.argv[4]))
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, action="append")
    args = ap.parse_args()
    res = []
    for n in args.n or [8, 16, 32, 64]:
        r = run(n)
        res.append(r)
        print(json.dumps(r), flush=True)
    save("raw_zenoh_mesh", {"sizes": res})
    return 0


if __name__ == "__main__":
    sys.exit(main())
