"""Shared helpers of the benchmark scripts (not a test; see docs/performance.md)."""

from __future__ import annotations

import json
import os
import platform
import re
import statistics
import subprocess
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RESULTS = HERE / "results"


def use_repo_python() -> None:
    """The benchmarks time the INSTALLED package (pip install . / ./run.sh test builds it);
    fail early with a clear message if it is missing."""
    try:
        import ringleader._core  # noqa: F401
    except ImportError as e:  # pragma: no cover
        raise SystemExit(f"benchmarks: the ringleader package is not installed ({e}); "
                         "run ./run.sh test or pip install . first") from None


def steal_s():
    """CPU seconds /proc/stat counts as stolen from this machine so far, all CPUs (None where it
    is not reported)."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def median(xs):
    return statistics.median(xs)


def timer(fn, *args):
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def machine() -> dict:
    info = {"python": platform.python_version(), "platform": platform.platform(),
            "cpus": os.cpu_count()}
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                if line.startswith("cpu MHz"):
                    info["cpu_mhz_reported"] = float(line.split(":", 1)[1])
                if line.startswith("flags"):
                    fl = line.split(":", 1)[1].split()
                    info["avx512f"] = "avx512f" in fl
                    info["fma"] = "fma" in fl
                    break
    except OSError:
        pass
    try:
        import numpy

        info["numpy"] = numpy.__version__
    except ImportError:
        pass
    try:
        info["git_head"] = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                                          capture_output=True, text=True).stdout.strip() or None
    except OSError:
        pass
    return info


def save(name: str, data: dict) -> Path:
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {"machine": machine(), "unix_time": int(time.time()), **data}
    with open(path, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=False)
        f.write("\n")
    return path


def table(headers, rows) -> str:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    w = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    out = ["  ".join(c.rjust(w[i]) for i, c in enumerate(r)) for r in cells]
    out.insert(1, "  ".join("-" * x for x in w))
    return "\n".join(out)


_FIXED_RING = """name = "{name}"
[robot]
mass = 1.0
damping = 1.0
kd = 9.0
max_force = 20.0
[formation]
radius = {radius}
ks = 100.0
kr = 10.0
charge = 10.0
[leader]
position = [0.0, 0.0]
fixed = true
{robots}
[network]
control_period = {period}
{network}[run]
t_end = {t_end}
"""


def fixed_ring_scenario(name: str, radius: float, robots: str, t_end: float,
                        period: float = 0.02, network: str = "") -> str:
    """The scenario text the swarm benchmarks share: robots (their [[robots]] tables) about a
    fixed leader at the origin, Scenario 1's gains, control period `period` (mission s);
    `network`: more [network] lines."""
    return _FIXED_RING.format(name=name, radius=radius, robots=robots, period=period,
                              network=network, t_end=t_end)


_RELAY_LINE = re.compile(r"relay (\d+) forwarded (\d+) in (\d+) batches, dropped (\d+), superseded "
                         r"(\d+), duplicates (\d+), bursts sent complete (\d+) / at the deadline "
                         r"(\d+) \(latest ([0-9.]+) ms past it\)(?:, left to the other relays (\d+), taken over "
                         r"from a silent one (\d+))?")


def relay_counters_of(text: str) -> list[dict]:
    """The relay counters in the exit line(s) a relay or a router with a relay prints
    (swarm/relay.py's Batcher.summary): one dict per relay."""
    out = []
    for m in _RELAY_LINE.finditer(text):
        k, fw, nb, dr, sup, dup, comp, dead, late, others, taken = m.groups()
        out.append({"relay": int(k), "received": int(fw) + int(dr) + int(sup) + int(dup),
                    "forwarded": int(fw), "batches": int(nb), "dropped": int(dr),
                    "superseded": int(sup), "duplicates": int(dup),
                    "bursts_complete": int(comp), "bursts_at_deadline": int(dead),
                    "deadline_late_max_ms": float(late),
                    "left_to_other_relays": int(others or 0),
                    "taken_over": int(taken or 0)})
    return out
