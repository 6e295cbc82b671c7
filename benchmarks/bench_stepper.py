#!/usr/bin/env python3
"""The core's all-pairs stepper (ringleader._core.World.step) against the NumPy reference.

For N = 10, 100, 1000, 5000 robots about a leader (no obstacles, dt = 1e-3), times, side by side
in one run, interleaved and repeated (median):
  * World.step(k)    double, one thread (the core is single-threaded)
  * WorldF32.step(k) single precision, for comparison
  * NumpyWorld.step(k) (benchmarks/numpy_reference.py), one thread
and reports seconds per simulated second (1000 steps; extrapolated from k < 1000 steps for large
N), the ratio, pair interactions per second (N (N - 1) ordered pairs per step) and GFLOP/s at
FLOPS_PER_PAIR flops per pair (see below), as a share of this machine's MEASURED single-core
FP64 peak (benchmarks/peak_flops.py, run in the same process). Also the O(N^2) kernel alone,
World.sum_repulsion(repeat), for N = 1000 and 5000.

Flops per ORDERED pair (the law's N (N - 1) interactions per step), counted from the kernel the
module runs (ringleader._core.PAIRS_KERNEL; the portable build chooses it at run time from the
CPU, charges.hpp):
  "avx512-symmetric" (cpp/include/ringleader/detail/pairs_avx512.hpp; each unordered pair once):
    dx, dy 2 sub; r2 1 mul + 1 FMA (3); rsqrt14 1; 0.5 r2 1 mul; two Newton steps
    2 x (mul + FNMA + mul) (8); y^3 2 mul; q_i u and q_k u 2 mul; four FMA/FNMA accumulations (8)
    -> 27 flops per unordered pair = 13.5 per ordered pair;
  "portable" (Stepper::sum_repulsion_portable, ordered pairs): 2 sub, 1 mul + 1 FMA, sqrt, mul,
    div, 2 FMA -> 12 flops per ordered pair, sqrt and div counted as one flop each.
An FMA counts 2; the softening max and the pair-distance min are not counted.

    python3 benchmarks/bench_stepper.py [--quick]

Before/after a change of the core (`--before PATH`: another build's ringleader/_core*.so, e.g. a
copy of the installed one taken before rebuilding): two worker processes, one per module (two
pybind11 modules of the same name cannot share one interpreter), each holding the same world;
this process asks them in turn, order rotated every round, to time World.step(k) (double and
float) and World.sum_repulsion(k) for N = 100, 1000, 5000, and prints the medians and the ratio
after / before. Only one worker runs at a time.

    python3 benchmarks/bench_stepper.py --before /tmp/before/_core.cpython-311-x86_64-linux-gnu.so
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one thread for NumPy too (BLAS is unused)
os.environ.setdefault("OMP_NUM_THREADS", "1")

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import median, save, table, use_repo_python  # noqa: E402

if "--worker" not in sys.argv:  # a --before worker loads its own module (see before_after())
    use_repo_python()

import numpy as np  # noqa: E402

import numpy_reference as ref  # noqa: E402
import peak_flops  # noqa: E402

FLOPS_PER_ORDERED_PAIR = {"avx512-symmetric": 13.5, "portable": 12.0}
FLOPS_PER_PAIR = 12.0  # set in main() from the module's kernel
DT = 1e-3
STEPS_PER_SIM_SECOND = int(round(1.0 / DT))


def _steps_for(seconds_per_step: float, budget: float, cap: int = STEPS_PER_SIM_SECOND) -> int:
    return int(max(1, min(cap, budget / max(seconds_per_step, 1e-9))))


def interleaved(fns: dict, reps: int, budget: float, cap: int) -> tuple[dict, dict]:
    """Time each fns[name](k) side by side: k calibrated per function from one warm call so a
    sample takes ~budget seconds (k <= cap), then reps rounds, interleaved with the order
    rotated every round. Returns ({name: k}, {name: [seconds per unit, one per round]})."""
    k = {}
    for name, f in fns.items():
        f(1)
        t0 = time.perf_counter()
        f(1)
        k[name] = _steps_for(time.perf_counter() - t0, budget, cap)
    samples = {name: [] for name in fns}
    names = list(fns)
    for r in range(reps):
        for name in names[r % len(names):] + names[:r % len(names)]:
            t0 = time.perf_counter()
            fns[name](k[name])
            samples[name].append((time.perf_counter() - t0) / k[name])
    return k, samples


def bench_n(n: int, reps: int, budget: float, with_numpy: bool = True) -> dict:
    pos, vel, q, ks, alpha = ref.initial_state(n)
    kw = dict(alpha=alpha, dt=DT, min_distance=1e-3)
    core = ref.core_world(pos, vel, q, ks, **kw)
    core32 = ref.core_world(pos, vel, q, ks, single=True, **kw)
    npw = ref.NumpyWorld(pos, vel, q, ks, **kw) if with_numpy else None
    bodies = {"core_f64": core.step, "core_f32": core32.step}
    if npw is not None:
        bodies["numpy_f64"] = npw.step
    k, samples = interleaved(bodies, reps, budget, STEPS_PER_SIM_SECOND)
    pairs = n * (n - 1)
    out = {"n": n, "reps": reps, "steps_per_sample": k}
    for name, s in samples.items():
        per_step = median(s)
        out[name] = {
            "s_per_step_median": per_step,
            "s_per_step_all": s,
            "s_per_sim_second": per_step * STEPS_PER_SIM_SECOND,
            "pairs_per_s": pairs / per_step if pairs else 0.0,
            "gflops": pairs * FLOPS_PER_PAIR / per_step / 1e9,
        }
    if npw is not None:
        out["numpy_over_core_f64"] = out["numpy_f64"]["s_per_step_median"] / out["core_f64"]["s_per_step_median"]
    out["f64_over_f32"] = out["core_f64"]["s_per_step_median"] / out["core_f32"]["s_per_step_median"]
    # Sanity: the two double runs did not blow up (same law, same start).
    if npw is not None:
        out["finite"] = bool(np.all(np.isfinite(core.positions())) and np.all(np.isfinite(npw.positions())))
    return out


def bench_kernel(n: int, reps: int, budget: float) -> dict:
    pos, vel, q, ks, alpha = ref.initial_state(n)
    w = {"core_f64": ref.core_world(pos, vel, q, ks, alpha=alpha),
         "core_f32": ref.core_world(pos, vel, q, ks, single=True, alpha=alpha)}
    npw = ref.NumpyWorld(pos, vel, q, ks, alpha=alpha)
    fs = {"core_f64": w["core_f64"].sum_repulsion, "core_f32": w["core_f32"].sum_repulsion,
          "numpy_f64": lambda m: [npw.sum_repulsion() for _ in range(m)]}
    k, samples = interleaved(fs, reps, budget, 10**6)
    pairs = n * (n - 1)
    out = {"n": n, "reps": reps, "repeat": k}
    for name, s in samples.items():
        t = median(s)
        out[name] = {"s_per_call_median": t, "s_per_call_all": s, "pairs_per_s": pairs / t,
                     "gflops": pairs * FLOPS_PER_PAIR / t / 1e9,
                     "ns_per_pair": t / pairs * 1e9}
    return out


def _load_core(path: str):
    """The extension module at path, imported under the name _core (not as ringleader._core)."""
    import importlib.machinery
    import importlib.util

    loader = importlib.machinery.ExtensionFileLoader("_core", path)
    spec = importlib.util.spec_from_file_location("_core", path, loader=loader)
    mod = importlib.util.module_from_spec(spec)
    loader.exec_module(mod)
    return mod


def _worker(path: str, n: int) -> int:
    """--worker: hold World (f64, f32) of n robots built by the module at path (empty: the
    installed one); answer "<what> <k>" lines on stdin with the seconds k calls took."""
    if path:
        core = _load_core(path)
    else:
        from ringleader import _core as core
    pos, vel, q, ks, alpha = ref.initial_state(n)
    worlds = {}
    for name, cls in (("f64", core.World), ("f32", core.WorldF32)):
        w = cls(has_leader=True, leader_fixed=True, leader_force=[[(0, 0.0)], [(0, 0.0)]],
                alpha=alpha, dt=DT, min_distance=1e-3)
        w.set_leader((0.0, 0.0), (0.0, 0.0))
        for i in range(n):
            w.add_robot(i + 1, pos[i], vel[i], float(q[i]), float(ks[i]))
        worlds[name] = w
    fns = {"step_f64": worlds["f64"].step, "step_f32": worlds["f32"].step,
           "kernel_f64": worlds["f64"].sum_repulsion, "kernel_f32": worlds["f32"].sum_repulsion}
    print(f"ready {getattr(core, 'PAIRS_KERNEL', 'portable')} {core.__file__}", flush=True)
    for line in sys.stdin:
        what, k = line.split()
        t0 = time.perf_counter()
        fns[what](int(k))
        print(f"{time.perf_counter() - t0!r}", flush=True)
    return 0


def before_after(before: str, plan) -> list:
    """Time the module at `before` against the installed one, side by side (see the docstring)."""
    import subprocess

    rows, out = [], []
    for n, reps, budget in plan:
        procs = {}
        for tag, path in (("before", before), ("after", "")):
            p = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--worker", path, str(n)],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
            ready = p.stdout.readline().split()
            procs[tag] = (p, ready[1] if len(ready) > 1 else "?")

        def ask(tag, what, k):
            p = procs[tag][0]
            p.stdin.write(f"{what} {k}\n")
            p.stdin.flush()
            return float(p.stdout.readline())

        res = {"n": n, "reps": reps, "kernel": {t: procs[t][1] for t in procs}}
        for what in ("step_f64", "step_f32", "kernel_f64", "kernel_f32"):
            ask("after", what, 1)
            k = _steps_for(ask("after", what, 1), budget, 1000)
            samples = {"before": [], "after": []}
            tags = ["before", "after"]
            for r in range(reps):
                for tag in tags[r % 2:] + tags[:r % 2]:
                    samples[tag].append(ask(tag, what, k) / k)
            b, a = median(samples["before"]), median(samples["after"])
            res[what] = {"k": k, "before_s": b, "after_s": a, "after_over_before": a / b,
                         "before_all": samples["before"], "after_all": samples["after"]}
            rows.append([n, what, k, f"{b * 1e3:.4f}", f"{a * 1e3:.4f}", f"{a / b:.3f}",
                         f"{min(samples['after']) / min(samples['before']):.3f}"])
        for p, _ in procs.values():
            p.stdin.close()
            p.wait()
        out.append(res)
    print(f"before: {before}")
    print(table(["N", "what", "calls", "before ms/call", "after ms/call", "after/before (median)",
                 "after/before (best)"], rows))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small N, few steps (CI smoke, < 20 s)")
    ap.add_argument("--before", metavar="PATH", help="another build's _core*.so: time it against "
                    "the installed one, side by side (and nothing else)")
    ap.add_argument("--worker", nargs=2, metavar=("PATH", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        return _worker(args.worker[0], int(args.worker[1]))
    if args.before:
        plan = [(100, 5, 0.05), (1000, 5, 0.2)] if args.quick else \
            [(100, 9, 0.3), (1000, 9, 0.6), (5000, 5, 1.2)]
        res = before_after(args.before, plan)
        path = save("quick/bench_stepper_before_after" if args.quick else "bench_stepper_before_after",
                    {"before": args.before, "dt": DT, "results": res})
        print("saved", path)
        return 0
    if args.quick:
        plan = [(10, 5, 0.02), (100, 5, 0.02), (300, 3, 0.05)]
        kplan = [(300, 3, 0.02)]
    else:
        plan = [(10, 9, 0.3), (100, 7, 0.3), (1000, 5, 0.6), (5000, 3, 1.2)]
        kplan = [(1000, 7, 0.4), (5000, 5, 0.8)]

    from ringleader import _core

    global FLOPS_PER_PAIR
    kernel = getattr(_core, "PAIRS_KERNEL", "portable")
    FLOPS_PER_PAIR = FLOPS_PER_ORDERED_PAIR[kernel]
    print(f"pairs kernel: {kernel}, {FLOPS_PER_PAIR} flops per ordered pair")
    peak = peak_flops.measure(quick=args.quick)
    pk = peak["peak_gflops"]
    res = [bench_n(n, reps, budget) for n, reps, budget in plan]
    kres = [bench_kernel(n, reps, budget) for n, reps, budget in kplan]
    peak_after = peak_flops.measure(quick=True)  # was the machine as fast at the end?

    print(f"ringleader._core: {_core.__file__}")
    print(f"measured single-core FP64 peak: {pk:.1f} GFLOP/s (clock {peak['clock_ghz_measured']:.2f} GHz); "
          f"after the run (quick): {peak_after['peak_gflops']:.1f}")
    print(f"World.step, dt = {DT:g}: seconds per simulated second (= 1000 steps), median; "
          f"GFLOP/s at {FLOPS_PER_PAIR} flop/pair")
    rows = []
    for r in res:
        c, f, nm = r["core_f64"], r["core_f32"], r.get("numpy_f64")
        rows.append([r["n"], f"{c['s_per_sim_second']:.4g}", f"{nm['s_per_sim_second']:.4g}",
                     f"{r['numpy_over_core_f64']:.1f}x", f"{c['pairs_per_s']:.3g}",
                     f"{c['gflops']:.2f}", f"{100 * c['gflops'] / pk:.1f}%",
                     f"{f['s_per_sim_second']:.4g}", f"{r['f64_over_f32']:.1f}x",
                     f"{r['reps']}"])
    print(table(["N", "core s/sim-s", "numpy s/sim-s", "numpy/core", "pairs/s", "GFLOP/s",
                 "of peak", "f32 s/sim-s", "f64/f32", "reps"], rows))
    print("\nWorld.sum_repulsion alone (the O(N^2) kernel), median")
    krows = []
    for r in kres:
        for name in ("core_f64", "core_f32", "numpy_f64"):
            d = r[name]
            krows.append([r["n"], name, f"{d['s_per_call_median'] * 1e3:.3f}", f"{d['ns_per_pair']:.3f}",
                          f"{d['pairs_per_s']:.3g}", f"{d['gflops']:.2f}",
                          f"{100 * d['gflops'] / pk:.1f}%"])
    print(table(["N", "what", "ms/call", "ns/pair", "pairs/s", "GFLOP/s", "of FP64 peak"], krows))
    path = save("quick/bench_stepper" if args.quick else "bench_stepper",
                {"flops_per_ordered_pair": FLOPS_PER_PAIR, "pairs_kernel": kernel, "dt": DT, "core_file": _core.__file__,
                 "peak": peak, "peak_after_quick": peak_after, "step": res, "kernel": kres})
    print("saved", path)
    return 0 if all(r.get("finite", True) for r in res) else 1


if __name__ == "__main__":
    sys.exit(main())
