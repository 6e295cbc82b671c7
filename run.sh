#!/usr/bin/env bash
# ringleader: set up and run, from a fresh checkout, with nothing installed by hand first.
#
#   ./run.sh demo   set up, then run the main job (ringleader demo)
#   ./run.sh test   set up, then run every test: the C++ core's ctest (host, embedded, firmware and
#                   fuzz presets) and the Python pytest suite
#
# What each installs (README.md, "What the two commands install"; docs/install.md):
#   demo  PyPI only, into .venv: the package (`pip install ".[test]"`, which compiles the module
#         against Eigen from PyPI's cmeel-eigen), NumPy, Matplotlib, eclipse-zenoh, pytest,
#         hypothesis. No root needed, no Debian package.
#   test  the same from PyPI, the package built as a user gets it (`python -m build`: the sdist,
#         and the wheel from it, in build/dist; the wheel installed into .venv and, by the wheel
#         test, into a fresh venv), plus cmake, ninja, build, auditwheel, selenium and the build
#         requirements (scikit-build-core, pybind11, cmeel-eigen: built without isolation), and
#         from Debian (apt-get, as root or through sudo) only what pip cannot
#         give: the firmware preset's Arm toolchain and qemu-system-arm, qemu-user and
#         g++-aarch64-linux-gnu (the portable build's tests), chromium and chromium-driver (the
#         live page's browser tests), clang and its libFuzzer runtime (the fuzz preset).
# The package is rebuilt and reinstalled only when what it is built from changed (a hash of those
# files, kept in the venv: .venv/.ringleader-package-stamp, .venv/.ringleader-dist-stamp). Everything comes from Debian's packages or
# PyPI by name.
set -euo pipefail
cd "$(dirname "$0")"
ROOT=$(pwd)
VENV=${RINGLEADER_VENV:-$ROOT/.venv}
PY=${PYTHON:-python3}

log() { printf '[run.sh %4ds] %s\n' "$SECONDS" "$*" >&2; }

# need_apt [--no-install-recommends] PKG...: apt-get install what of PKG is missing.
need_apt() {
  local opts=()
  if [ "${1:-}" = --no-install-recommends ]; then opts+=("$1"); shift; fi
  local missing=()
  for pkg in "$@"; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  log "installing Debian packages: ${missing[*]}"
  local SUDO=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { log "need root (or sudo) to apt-get install ${missing[*]}"; exit 1; }
    SUDO=sudo
  fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${opts[@]}" "${missing[@]}" >/dev/null
}

# The hash of an install: its pip arguments, the Python version and, with --sources, what
# `pip install .` builds the package from (the build files, the C++ headers and bindings, the
# Python package, the bundled scenarios, README.md: the package's long description).
install_hash() {
  local sources=0
  if [ "$1" = --sources ]; then sources=1; shift; fi
  {
    printf '%s\n' "$*"
    "$VENV/bin/python" -c 'import sys; print(sys.version)'
    if [ $sources -eq 1 ]; then
      find pyproject.toml CMakeLists.txt README.md cmake cpp/include cpp/src bindings python \
        scenarios -type f ! -path '*/__pycache__/*' ! -name '*.pyc' -print0 |
        LC_ALL=C sort -z | xargs -0 sha256sum
    fi
  } | sha256sum | cut -d' ' -f1
}

# pip_once NAME [--sources] ARGS...: pip install ARGS, unless the stamp NAME in the venv holds
# the hash of this install (install_hash): then it is in place and nothing is done. The stamp is
# written after a successful install only.
pip_once() {
  local stamp="$VENV/.ringleader-$1-stamp"
  shift
  local want
  want=$(install_hash "$@")
  [ "${1:-}" = --sources ] && shift
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    log "up to date in $VENV, not reinstalled: $*"
    return 0
  fi
  rm -f "$stamp"
  log "pip install $* (into $VENV)"
  "$VENV/bin/python" -m pip install -q "$@"
  printf '%s\n' "$want" >"$stamp"
}

make_venv() {
  if [ ! -x "$VENV/bin/python" ]; then
    log "creating $VENV"
    "$PY" -m venv "$VENV"
    "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
  fi
}

# dist_once: build/dist/ holds the sdist and the wheel of these sources (python -m build, its
# output in build/dist/build.log) and the wheel is installed in the venv, unless the stamp says
# both are in place already.
dist_once() {
  local stamp="$VENV/.ringleader-dist-stamp"
  local want
  want=$(install_hash --sources dist)
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] && [ -f build/dist/build.log ]; then
    log "up to date in $VENV, not rebuilt: the sdist and wheel in build/dist"
    return 0
  fi
  rm -f "$stamp"
  rm -rf build/dist && mkdir -p build/dist
  log "python -m build: the sdist, and the wheel built from it (into build/dist; ~1-3 min)"
  if ! "$VENV/bin/python" -m build --no-isolation --outdir build/dist \
      -C cmake.define.CMAKE_IGNORE_PREFIX_PATH=/usr . >build/dist/build.log 2>&1; then
    tail -40 build/dist/build.log >&2
    log "python -m build failed (the whole log: build/dist/build.log)"
    exit 1
  fi
  local wheel
  wheel=$(ls build/dist/ringleader-*.whl)
  log "pip install $wheel (into $VENV)"
  "$VENV/bin/python" -m pip install -q "$wheel"
  "$VENV/bin/python" -m pip install -q --force-reinstall --no-deps "$wheel"
  rm -f "$VENV/.ringleader-package-stamp"  # ./run.sh demo reinstalls from the sources
  printf '%s\n' "$want" >"$stamp"
}

setup() {
  make_venv
  # The package: its C++ module compiled against Eigen from PyPI (cmeel-eigen), ~40 s idle.
  [ -x "$VENV/bin/ringleader" ] || rm -f "$VENV/.ringleader-package-stamp"
  pip_once package --sources ".[test]"
}

cmd=${1:-}
case "$cmd" in
  demo)
    setup
    shift
    exec "$VENV/bin/ringleader" demo "$@"
    ;;
  test)
    make_venv
    # Test tools, and the build requirements of the sdist and wheel built below (without
    # isolation: the venv has them).
    pip_once tools cmake ninja build auditwheel selenium pytest pytest-xdist hypothesis \
      "foxglove-sdk>=0.30" \
      "scikit-build-core>=0.10" "pybind11>=2.12" "cmeel-eigen>=3.4,<3.5"
    # The package as a user gets it: `python -m build` makes the sdist and builds the wheel from
    # it (Eigen from PyPI: the system's /usr hidden from CMake), the wheel is installed here, and
    # tests/python/test_wheel.py installs the same files into a fresh venv (one compile, not two).
    dist_once
    export RINGLEADER_TEST_DIST="$PWD/build/dist"
    # The firmware preset's cross toolchain and emulator (docs/firmware.md); without recommends
    # (qemu-system-arm's would bring a GUI). qemu-user and the aarch64 cross compiler: the
    # portable build's tests (a CPU without AVX-512 under qemu-x86_64, the portable path built
    # for aarch64 and run under qemu-aarch64; docs/install.md).
    need_apt --no-install-recommends gcc-arm-none-eabi libstdc++-arm-none-eabi-newlib \
      libnewlib-arm-none-eabi qemu-system-arm qemu-user g++-aarch64-linux-gnu
    # The live page's browser tests (tests/python/test_live.py): headless Chromium and its
    # WebDriver (selenium comes from PyPI with the tools above; it is given the driver's path, so
    # it downloads nothing).
    need_apt --no-install-recommends chromium chromium-driver
    # The fuzz preset's clang and its libFuzzer runtime (docs/fuzzing.md). clang only recommends
    # the runtime (libclang-rt-<major>-dev), so an install without recommends lacks it.
    need_apt clang
    FUZZ_RT="$(clang --print-runtime-dir)/libclang_rt.fuzzer-$(uname -m).a"
    [ -f "$FUZZ_RT" ] || need_apt "libclang-rt-$(clang -dumpversion | cut -d. -f1)-dev"
    [ -f "$FUZZ_RT" ] || { log "no libFuzzer runtime at $FUZZ_RT after installing it"; exit 1; }
    # Eigen for every CMake build below: the venv's (PyPI's cmeel-eigen), no system Eigen.
    EIGEN_DIR="$("$VENV/bin/python" -m cmeel cmake 2>/dev/null || true)/share/eigen3/cmake"
    [ -f "$EIGEN_DIR/Eigen3Config.cmake" ] ||
      { log "no Eigen3Config.cmake from the venv's cmeel-eigen (looked in $EIGEN_DIR)"; exit 1; }
    EIGEN=(-DEigen3_DIR="$EIGEN_DIR")
    NINJA=(-G Ninja -DCMAKE_MAKE_PROGRAM="$VENV/bin/ninja")
    export PATH="$VENV/bin:$PATH"
    log "C++ core: configure, build, ctest"
    "$VENV/bin/cmake" -S . -B build/ctest "${NINJA[@]}" "${EIGEN[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
    "$VENV/bin/cmake" --build build/ctest
    "$VENV/bin/ctest" --test-dir build/ctest --output-on-failure -j 2
    log "embedded profile on the host (sanitizers): cmake --preset embedded, build, ctest"
    "$VENV/bin/cmake" --preset embedded "${NINJA[@]}" "${EIGEN[@]}" >/dev/null
    "$VENV/bin/cmake" --build --preset embedded
    "$VENV/bin/ctest" --preset embedded -j 2
    log "firmware (Cortex-M4F cross build, run under QEMU, size check): cmake --preset firmware"
    "$VENV/bin/cmake" --preset firmware "${NINJA[@]}" "${EIGEN[@]}" >/dev/null
    "$VENV/bin/cmake" --build --preset firmware
    "$VENV/bin/ctest" --preset firmware
    log "fuzzing the receive path (libFuzzer, ASan + UBSan, 20 s a target): cmake --preset fuzz"
    "$VENV/bin/cmake" --preset fuzz "${NINJA[@]}" "${EIGEN[@]}" >/dev/null
    "$VENV/bin/cmake" --build --preset fuzz
    "$VENV/bin/ctest" --preset fuzz -j 3
    # Two workers (pytest-xdist; this machine's two cores): most of the suite's time is robot
    # processes running missions in real time, so two tests at once halve it (683 s -> 362 s
    # here); every test that spawns processes uses free ports (the README's blocks their own
    # fixed, distinct ones) and waits for its conditions with deadlines.
    log "Python: pytest, two workers"
    exec "$VENV/bin/python" -m pytest -n 2 --dist worksteal --durations=25
    ;;
  *)
    echo "usage: ./run.sh demo | test" >&2
    exit 2
    ;;
esac
