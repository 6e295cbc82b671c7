"""The sdist and the wheel, as a user gets them (docs/install.md, README "Install").

`python -m build` makes the sdist and builds the wheel from it (a full compile from the sdist
alone, as `pip install ringleader-*.tar.gz` does), with the system's /usr hidden from CMake
(CMAKE_IGNORE_PREFIX_PATH) so that Eigen must come from PyPI's cmeel-eigen; the wheel is
installed into a fresh virtual environment (its dependencies from the package index, pip's
cache warm) and `ringleader simulate` runs one of the scenarios the wheel carries, outside the
checkout. `auditwheel show` must find no external library beyond the system ones the manylinux
policy allows (the wheel's tag stays linux_<arch>: it is built on this Debian, not in a manylinux
image; docs/install.md says what it runs on).

The build is without isolation (the venv has the build requirements: ./run.sh test installs
them), to use no network. `./run.sh test` runs the same build once before the tests and installs
its wheel in the test venv (RINGLEADER_TEST_DIST names the folder), so the suite compiles the
module once, from the sdist.
"""

from __future__ import annotations

import os
import pathlib
import platform
import re
import shutil
import subprocess
import sys
import venv

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = pathlib.Path(sys.executable).parent


def _run(cmd: list, cwd: pathlib.Path, timeout: float = 900) -> subprocess.CompletedProcess:
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                       timeout=timeout, check=False)
    what = " ".join(map(str, cmd))
    assert p.returncode == 0, f"{what}: exit {p.returncode}\n{p.stdout[-4000:]}\n{p.stderr[-4000:]}"
    return p


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> dict:
    """The sdist and the wheel: those `./run.sh test` built with this very command before the
    tests (RINGLEADER_TEST_DIST: its build/dist, the command's output in build.log, the wheel
    installed in the test session's venv), or built here."""
    given = os.environ.get("RINGLEADER_TEST_DIST")
    if given:
        out = pathlib.Path(given)
        log = (out / "build.log").read_text()
    else:
        out = tmp_path_factory.mktemp("dist")
        p = _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", out,
                  "-C", "cmake.define.CMAKE_IGNORE_PREFIX_PATH=/usr", ROOT], ROOT)
        log = p.stdout + p.stderr
    sdists = list(out.glob("ringleader-*.tar.gz"))
    wheels = list(out.glob("ringleader-*.whl"))
    assert len(sdists) == 1 and len(wheels) == 1, sorted(os.listdir(out))
    return {"sdist": sdists[0], "wheel": wheels[0], "log": log}


def test_the_wheel_is_built_from_the_sdist_with_eigen_from_pypi(dist):
    log = dist["log"]
    assert "Building wheel from sdist" in log or "wheel from sdist" in log.lower(), log[-2000:]
    found = re.findall(r"ringleader: Eigen (\S+) from (\S+)", log)
    assert found, f"CMake did not say which Eigen it used:\n{log[-3000:]}"
    version, where = found[-1]
    assert version.startswith("3.4"), found
    assert "cmeel.prefix" in where and not where.startswith("/usr/"), found


def test_wheel_installs_into_a_fresh_venv_and_simulates(dist, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    _run([py, "-m", "pip", "install", "-q", dist["wheel"]], tmp_path)
    # A scenario the wheel carries, run outside the checkout (nothing found through ROOT).
    where = ("import ringleader, pathlib; "
             "print(pathlib.Path(ringleader.__file__).parent / 'scenarios' / 'scenario1.toml')")
    scen = _run([py, "-c", where], tmp_path).stdout.strip()
    assert pathlib.Path(scen).is_file() and not scen.startswith(str(ROOT)), scen
    _run([env_dir / "bin" / "ringleader", "simulate", scen, "--t-end", "5", "--no-plot",
          "--out", tmp_path / "wheel"], tmp_path)
    # The same run with the package of the test session: the same trajectory.
    _run([BIN / "ringleader", "simulate", ROOT / "scenarios" / "paper" / "scenario1.toml",
          "--t-end", "5", "--no-plot", "--out", tmp_path / "here"], tmp_path)
    got = np.genfromtxt(tmp_path / "wheel" / "trajectory.csv", delimiter=",", skip_header=1)
    want = np.genfromtxt(tmp_path / "here" / "trajectory.csv", delimiter=",", skip_header=1)
    assert got.shape == want.shape and got.shape[0] > 10
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    assert (tmp_path / "wheel" / "metrics.json").is_file()


def test_auditwheel_finds_no_external_library(dist, tmp_path):
    auditwheel = shutil.which("auditwheel", path=str(BIN)) or shutil.which("auditwheel")
    assert auditwheel, "auditwheel not found: pip install auditwheel (./run.sh test does)"
    machine = platform.machine()
    assert dist["wheel"].name.endswith(f"-linux_{machine}.whl"), dist["wheel"].name
    p = _run([auditwheel, "-v", "show", dist["wheel"]], tmp_path)
    text = " ".join(line for line in p.stdout.split("\n") if not line.startswith(("DEBUG", "INFO")))
    text = " ".join(text.split())
    # Only the system libraries the manylinux policy allows (libc, libm, libstdc++, libgcc_s):
    # auditwheel names a manylinux tag the wheel is consistent with, and needs nothing bundled;
    # and no instruction set extension beyond the architecture's baseline.
    tag = rf'consistent with the following platform tag: "(manylinux_\d+_\d+_{machine})"'
    assert re.search(tag, text), text
    assert "The wheel requires no external shared libraries!" in text, text
    assert "unsupported ISA extensions" not in text, text
