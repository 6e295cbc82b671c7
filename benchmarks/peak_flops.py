#!/usr/bin/env python3
"""This machine's single-core double-precision FMA peak, measured and theoretical.

Builds benchmarks/peak_fma.cpp with ``g++ -O3 -march=native`` in a temporary folder and runs it:
a register-blocked loop of 16 independent AVX-512 (and, for comparison, AVX2) FMA accumulators,
best of several repetitions. The clock is measured with a dependent integer-multiply chain, and
the theoretical peak is  2 FMA ports x 8 doubles x 2 flops x clock  (AVX-512; x 4 doubles for
AVX2). Saves benchmarks/results/peak_flops.json.

    python3 benchmarks/peak_flops.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import HERE, save, table  # noqa: E402

FMA_PORTS = 2  # Sapphire Rapids / Golden Cove server cores: FMA on ports 0 and 5 (512-bit)


def measure(quick: bool = False) -> dict:
    cxx = shutil.which(os.environ.get("CXX", "g++")) or shutil.which("c++")
    if cxx is None:
        raise SystemExit("peak_flops: no C++ compiler (g++) found")
    src = HERE / "peak_fma.cpp"
    flags = ["-O3", "-march=native"]
    with tempfile.TemporaryDirectory() as tmp:
        exe = os.path.join(tmp, "peak_fma")
        subprocess.run([cxx, *flags, "-o", exe, str(src)], check=True)
        iters, reps = (2_000_000, 3) if quick else (20_000_000, 7)
        out = subprocess.run([exe, str(iters), str(reps)], check=True, capture_output=True,
                             text=True).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.strip()]
    by = {r["variant"]: r for r in rows}
    ghz = max(by["clock"]["ghz"], by.get("clock_after", by["clock"])["ghz"])
    res = {"compiler": cxx, "flags": flags, "iters": iters, "reps": reps,
           "clock_ghz_measured": ghz, "clock_ghz_before": by["clock"]["ghz"],
           "clock_ghz_after": by.get("clock_after", {}).get("ghz"), "fma_ports": FMA_PORTS}
    for v, lanes in (("avx512", 8), ("avx2", 4)):
        if v in by:
            theo = FMA_PORTS * lanes * 2 * ghz
            res[v] = {"gflops_measured": by[v]["gflops"], "gflops_theoretical": theo,
                      "flops_per_cycle_measured": by[v]["gflops"] / ghz,
                      "measured_over_theoretical": by[v]["gflops"] / theo}
    res["peak_gflops"] = res.get("avx512", res.get("avx2"))["gflops_measured"]
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="short run (CI smoke)")
    args = ap.parse_args()
    r = measure(args.quick)
    rows = []
    for v in ("avx512", "avx2"):
        if v in r:
            d = r[v]
            rows.append([v, f"{d['gflops_measured']:.1f}", f"{d['gflops_theoretical']:.1f}",
                         f"{d['flops_per_cycle_measured']:.1f}",
                         f"{100 * d['measured_over_theoretical']:.0f}%"])
    print(f"clock (dependent imul chain): {r['clock_ghz_measured']:.2f} GHz")
    print(table(["ISA", "GFLOP/s meas.", "GFLOP/s theo.", "flop/cycle", "meas/theo"], rows))
    print(f"single-core FP64 peak used by bench_stepper: {r['peak_gflops']:.1f} GFLOP/s")
    print("saved", save("quick/peak_flops" if args.quick else "peak_flops", r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
