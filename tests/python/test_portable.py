"""The installed module runs on x86-64 CPUs without AVX-512 (docs/install.md, "What the wheel
runs on").

The default build targets baseline x86-64 and runs the AVX-512 pairs kernel only where the CPU
has it (run-time dispatch, cpp/include/ringleader/charges.hpp). Under Debian's qemu-user
(`qemu-x86_64 -cpu MODEL`, the whole Python interpreter emulated), the installed package runs a
short `ringleader simulate` and an all-pairs World on Haswell-v4 (AVX2 + FMA, no AVX-512) and
Nehalem-v2 (SSE4.2, no AVX): a module with an AVX-512 (or AVX) instruction outside the dispatch
dies there with SIGILL, as the `-march=native` build did. What the emulated CPU computes (the
portable loop) must agree with what this machine computes (here: the AVX-512 kernel, where the
CPU has it) to rounding.
"""

from __future__ import annotations

import json
import pathlib
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "paper" / "scenario1.toml"
CPUS = ["Haswell-v4", "Nehalem-v2"]  # AVX2 without AVX-512; SSE4.2 without AVX
RINGLEADER = pathlib.Path(sys.executable).parent / "ringleader"  # the console script

# An all-pairs world of 40 robots (more than the kernel's row block of 6 and vector width of 8,
# with a partial last vector), 300 steps; prints the positions (repr: every bit).
WORLD = """
import json, math
from ringleader import _core
w = _core.World(has_leader=True, leader_fixed=True, leader_force=[[(0, 0.0)], [(0, 0.0)]],
                alpha=4.0, kr=10.0, dt=1e-3, min_distance=1e-3)
w.set_leader((0.0, 0.0), (0.0, 0.0))
for i in range(40):
    a = 2 * math.pi * i / 40
    r = 4.0 + 0.3 * math.sin(7 * i)
    w.add_robot(i + 1, (r * math.cos(a), r * math.sin(a)), (0.0, 0.0), 0.5 + 0.01 * i, 100.0)
start = w.positions().tolist()
w.step(300)
print(json.dumps({"start": start, "end": w.positions().tolist(), "kernel": _core.PAIRS_KERNEL}))
"""


@pytest.fixture(scope="module")
def qemu() -> str:
    path = shutil.which("qemu-x86_64")
    if path is None:
        pytest.fail("qemu-x86_64 not found: install Debian's qemu-user (./run.sh test does)")
    return path


def _run(cmd: list[str], cwd: pathlib.Path) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600, check=False)


def _check(p: subprocess.CompletedProcess, what: str) -> None:
    """Fail with the reason: SIGILL (an instruction this CPU lacks) or another exit."""
    if p.returncode in (-signal.SIGILL, 128 + signal.SIGILL):
        pytest.fail(f"{what}: killed by SIGILL (an instruction this CPU does not have)\n{p.stderr}")
    assert p.returncode == 0, f"{what}: exit {p.returncode}\n{p.stdout}\n{p.stderr}"


def _trajectory(folder: pathlib.Path) -> np.ndarray:
    return np.genfromtxt(folder / "trajectory.csv", delimiter=",", skip_header=1)


@pytest.fixture(scope="module")
def native(tmp_path_factory) -> dict:
    """This machine's results (the kernel its CPU gets) to compare the emulated CPUs with."""
    out = tmp_path_factory.mktemp("native")
    p = _run([sys.executable, str(RINGLEADER), "simulate", str(SCENARIO), "--t-end", "5",
              "--no-plot", "--out", str(out / "sim")], out)
    _check(p, "ringleader simulate on this CPU")
    w = _run([sys.executable, "-c", WORLD], out)
    _check(w, "the all-pairs World on this CPU")
    return {"traj": _trajectory(out / "sim"), "world": json.loads(w.stdout)}


@pytest.mark.parametrize("cpu", CPUS)
def test_simulate_runs_on_a_cpu_without_avx512(cpu, qemu, native, tmp_path):
    out = tmp_path / "sim"
    p = _run([qemu, "-cpu", cpu, sys.executable, str(RINGLEADER), "simulate", str(SCENARIO),
              "--t-end", "5", "--no-plot", "--out", str(out)], tmp_path)
    _check(p, f"ringleader simulate under qemu-x86_64 -cpu {cpu}")
    traj = _trajectory(out)
    assert traj.shape == native["traj"].shape and traj.shape[0] > 10
    assert np.all(np.isfinite(traj))
    np.testing.assert_allclose(traj, native["traj"], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("cpu", CPUS)
def test_all_pairs_world_agrees_with_this_cpu(cpu, qemu, native, tmp_path):
    p = _run([qemu, "-cpu", cpu, sys.executable, "-c", WORLD], tmp_path)
    _check(p, f"the all-pairs World under qemu-x86_64 -cpu {cpu}")
    got = json.loads(p.stdout)
    assert got["kernel"] == "portable"  # what the module says it runs on a CPU without AVX-512
    start, end, want = (np.array(a) for a in (got["start"], got["end"], native["world"]["end"]))
    assert end.shape == want.shape == (40, 2)
    assert np.all(np.isfinite(end))
    assert np.max(np.abs(end - start)) > 1e-3  # the robots moved: the pushes were not all zero
    # The two kernels differ by ~1e-15 relative per push (ctest test_pairs_native); 300 steps
    # of a stable ring keep that far below this.
    np.testing.assert_allclose(end, want, rtol=1e-10, atol=1e-12)
