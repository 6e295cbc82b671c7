#!/usr/bin/env python3
"""The portable build against a native one and the NumPy reference, side by side.

The default build (pip install ., the wheel) targets baseline x86-64 and runs the AVX-512 pairs
kernel where the CPU has it (run-time dispatch); a native build (-march=native) compiles
everything for this CPU. For N robots (default 1000; benchmarks/numpy_reference.initial_state,
about a fixed leader, dt = 1e-3) this times, in one run, interleaved with the order rotated every
round (median):
  * World.step(k) and World.sum_repulsion(k) (double) of the INSTALLED module ("portable"),
  * the same of the module at --native ("native"), and of any --extra NAME=PATH module,
    each module in its own worker process (benchmarks/bench_stepper.py --worker: two pybind11
    modules of one name cannot share an interpreter; one worker runs at a time),
  * NumpyWorld.step / .sum_repulsion (benchmarks/numpy_reference.py) in this process,
and prints seconds per step, NumPy / module and module / portable. Saves
benchmarks/results/bench_portable.json.

The native module, built aside (its own build dir, so the installed one is not touched):

    pip wheel . --no-deps --no-build-isolation -w /tmp/native \\
        -C cmake.define.RINGLEADER_NATIVE=ON -C build-dir=/tmp/native-build
    unzip -o -d /tmp/native /tmp/native/ringleader-*.whl 'ringleader/_core*'
    python3 benchmarks/bench_portable.py --native /tmp/native/ringleader/_core.cpython-311-x86_64-linux-gnu.so
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import median, save, table, use_repo_python  # noqa: E402

use_repo_python()

import numpy_reference as ref  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
DT = 1e-3


class Worker:
    """A bench_stepper.py --worker holding the world of n robots in the module at path."""

    def __init__(self, path: str, n: int):
        self.p = subprocess.Popen([sys.executable, os.path.join(HERE, "bench_stepper.py"),
                                   "--worker", path, str(n)],
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        ready = self.p.stdout.readline().split()
        if not ready or ready[0] != "ready":
            raise SystemExit(f"bench_portable: the worker for {path or 'the installed module'} "
                             f"did not start ({' '.join(ready)})")
        self.kernel, self.file = ready[1], ready[2]

    def time(self, what: str, k: int) -> float:
        self.p.stdin.write(f"{what} {k}\n")
        self.p.stdin.flush()
        return float(self.p.stdout.readline())

    def close(self) -> None:
        self.p.stdin.close()
        self.p.wait()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--native", required=True, metavar="PATH",
                    help="the _core*.so of a RINGLEADER_NATIVE=ON build")
    ap.add_argument("--extra", action="append", default=[], metavar="NAME=PATH",
                    help="another module to time alongside (repeatable)")
    ap.add_argument("-n", type=int, default=1000, help="robots (default 1000)")
    ap.add_argument("--reps", type=int, default=9, help="rounds (default 9)")
    ap.add_argument("--budget", type=float, default=0.4, help="seconds per sample (default 0.4)")
    ap.add_argument("--quick", action="store_true", help="N = 300, 3 rounds, short samples")
    args = ap.parse_args()
    if args.quick:
        args.n, args.reps, args.budget = 300, 3, 0.05
    paths = {"portable": "", "native": os.path.abspath(args.native)}
    for e in args.extra:
        name, sep, path = e.partition("=")
        if not sep or not name or not os.path.isfile(path):
            raise SystemExit(f"bench_portable: --extra {e!r}: expected NAME=PATH of a _core*.so")
        paths[name] = os.path.abspath(path)
    if not os.path.isfile(paths["native"]):
        raise SystemExit(f"bench_portable: --native {args.native}: no such file")

    n = args.n
    workers = {name: Worker(path, n) for name, path in paths.items()}
    pos, vel, q, ks, alpha = ref.initial_state(n)
    npw = ref.NumpyWorld(pos, vel, q, ks, alpha=alpha, dt=DT, min_distance=1e-3)
    numpy_fns = {"step_f64": npw.step,
                 "kernel_f64": lambda m: [npw.sum_repulsion() for _ in range(m)]}

    def run(name: str, what: str, k: int) -> float:
        if name == "numpy":
            t0 = time.perf_counter()
            numpy_fns[what](k)
            return time.perf_counter() - t0
        return workers[name].time(what, k)

    names = list(workers) + ["numpy"]
    results = {}
    rows = []
    for what in ("step_f64", "kernel_f64"):
        k = {}
        for name in names:  # calibrate: a sample takes about the budget
            run(name, what, 1)
            k[name] = max(1, min(1000, int(args.budget / max(run(name, what, 1), 1e-9))))
        samples = {name: [] for name in names}
        for r in range(args.reps):
            for name in names[r % len(names):] + names[:r % len(names)]:
                samples[name].append(run(name, what, k[name]) / k[name])
        med = {name: median(s) for name, s in samples.items()}
        results[what] = {name: {"k": k[name], "s_median": med[name], "s_all": samples[name]}
                         for name in names}
        for name in names:
            rows.append([n, what, name, workers[name].kernel if name in workers else "-",
                         k[name], f"{med[name] * 1e3:.4f}", f"{med['numpy'] / med[name]:.1f}x",
                         f"{med[name] / med['portable']:.3f}"])
    for w in workers.values():
        w.close()
    print(f"N = {n}, double, one thread; median of {args.reps} rounds, interleaved, order rotated")
    for name, w in workers.items():
        print(f"  {name}: {w.file} (pairs kernel: {w.kernel})")
    print(table(["N", "what", "module", "pairs kernel", "calls", "ms/call", "NumPy / it",
                 "it / portable"], rows))
    path = save("quick/bench_portable" if args.quick else "bench_portable",
                {"n": n, "dt": DT, "reps": args.reps,
                 "modules": {name: {"path": w.file, "kernel": w.kernel}
                             for name, w in workers.items()},
                 "results": results})
    print("saved", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
