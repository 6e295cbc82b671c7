#!/usr/bin/env python3
"""What watching costs: a swarm of N robots (default 32) with and without the live page, side by
side in one run, and the page's update rate.

For each of --repeat rounds (the order of the conditions rotated) runs `ringleader swarm` on
bench_swarm_scale's generated scenario (N robots on a ring about a fixed centre, control period
0.02 s, --seconds of mission at speed 1, topology router+relay by default: the one that carries
64 robots here) in two conditions:

  none   no --live
  page   --live, and a headless Chromium showing the page for the whole mission

and prints, per run, one JSON object: delivery_ratio and state_age_p99_s (network.json: what the
robots' controllers got, and the age of the neighbour states they used), observer_latency_p99_s,
and for `page` the frames the browser drew per wall second (frames_per_s) over the mission.
Then the medians per condition and their ratios (page / none), and saves everything in
benchmarks/results/live[_nN].json.

    python3 benchmarks/bench_live.py [--n 32] [--seconds 30] [--repeat 2] [--topology mesh]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import save, use_repo_python  # noqa: E402
from bench_swarm_scale import scenario  # noqa: E402


def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    o = webdriver.ChromeOptions()
    o.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
              "--window-size=1280,800"):
        o.add_argument(a)
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")
                                            or "/usr/bin/chromedriver"), options=o)


def run(n: int, seconds: float, folder: Path, condition: str, topology: str, k: int) -> dict:
    from ringleader.transport.zenoh_link import free_port

    path = scenario(n, seconds, folder)
    out = folder / f"out-{condition}-{k}"
    extra, router = [], None
    if topology == "router+relay":
        ep = f"tcp/127.0.0.1:{free_port()}"
        router = subprocess.Popen([sys.executable, "-m", "ringleader.cli", "router", "--listen",
                                   ep, "--relay", "1"], stdout=subprocess.PIPE, text=True)
        router.stdout.readline()
        extra = ["--router", ep, "--agent-mode", "client", "--relays", "1", "--router-relay"]
    port = free_port()
    if condition == "page":
        extra += ["--live", f"127.0.0.1:{port}"]
    cmd = [sys.executable, "-m", "ringleader.cli", "swarm", str(path), "--out", str(out),
           "--speed", "1", "--no-gif", *extra]
    d = None
    frames = None
    try:
        orc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if condition == "page":
            d = browser()
            deadline = time.time() + 120
            while time.time() < deadline:  # the server is up before the robots are
                line = orc.stdout.readline()
                if "live page" in line:
                    break
            d.get(f"http://127.0.0.1:{port}/")
            # count frames over the mission only (t from 1 to seconds - 1)
            def t_now():
                try:
                    return float(d.find_element("id", "mission-time").text)
                except (ValueError, Exception):
                    return -1.0
            while t_now() < 1.0 and orc.poll() is None:
                time.sleep(0.1)
            f0, w0 = d.execute_script("return window.ringleaderFrames || 0"), time.time()
            while t_now() < seconds - 1.0 and orc.poll() is None:
                time.sleep(0.2)
            f1, w1 = d.execute_script("return window.ringleaderFrames || 0"), time.time()
            frames = (f1 - f0) / (w1 - w0) if w1 > w0 else None
        _o, err = orc.communicate(timeout=600)
    finally:
        if d is not None:
            d.quit()
        if router is not None:
            router.terminate()
            router.wait(timeout=10)
            router.stdout.close()
    if orc.returncode != 0:
        return {"condition": condition, "error": err.strip().splitlines()[-3:]}
    net = json.loads((out / "network.json").read_text())
    return {"condition": condition, "n": n, "topology": topology,
            "delivery_ratio": net["delivery_ratio"],
            "state_age_p99_s": net["state_age_s"]["p99"],
            "state_age_p50_s": net["state_age_s"]["p50"],
            "observer_latency_p99_s": net["observer_latency_wall_s"]["p99"],
            "frames_per_s": frames}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=32)
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--topology", choices=["router+relay", "mesh"], default="router+relay")
    ap.add_argument("--conditions", default="none,page")
    args = ap.parse_args()
    use_repo_python()
    conditions = args.conditions.split(",")
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench-live-") as tmp:
        for k in range(args.repeat):
            order = conditions[k % len(conditions):] + conditions[:k % len(conditions)]
            for c in order:
                r = run(args.n, args.seconds, Path(tmp), c, args.topology, k)
                print(json.dumps(r), flush=True)
                runs.append(r)
    summary = {}
    for c in conditions:
        ok = [r for r in runs if r["condition"] == c and "error" not in r]
        summary[c] = {key: (statistics.median([r[key] for r in ok if r[key] is not None])
                            if any(r[key] is not None for r in ok) else None)
                      for key in ("delivery_ratio", "state_age_p99_s", "state_age_p50_s",
                                  "observer_latency_p99_s", "frames_per_s")}
    if "none" in summary and "page" in summary:
        a, b = summary["none"], summary["page"]
        summary["page_over_none"] = {k: (b[k] / a[k] if a[k] and b[k] is not None else None)
                                     for k in ("delivery_ratio", "state_age_p99_s",
                                               "observer_latency_p99_s")}
    print(json.dumps(summary, indent=1))
    path = save(f"live_n{args.n}" if args.n != 32 else "live",
                {"command": " ".join(["python3", "benchmarks/bench_live.py", *sys.argv[1:]]),
                 "runs": runs, "summary": summary})
    print(f"saved {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
