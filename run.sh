#!/usr/bin/env bash
# ringleader: set up and run, from a fresh checkout, with nothing installed by hand first.
#
#   ./run.sh demo   set up, then run the main job (ringleader demo)
#   ./run.sh test   set up, then run every test: the C++ core's ctest (host, embedded, firmware and
#                   fuzz presets) and the Python pytest suite
#
# Set-up (idempotent): Eigen 3.4 from Debian's libeigen3-dev (apt-get, as root or through sudo),
# a virtual environment in .venv with the package installed from this checkout (pip install .),
# and the test tools. Everything comes from Debian's packages or PyPI by name.
set -euo pipefail
cd "$(dirname "$0")"
ROOT=$(pwd)
VENV=${RINGLEADER_VENV:-$ROOT/.venv}
PY=${PYTHON:-python3}

log() { printf '[run.sh] %s\n' "$*" >&2; }

need_apt() {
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
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
}

setup() {
  need_apt libeigen3-dev
  if [ ! -x "$VENV/bin/python" ]; then
    log "creating $VENV"
    "$PY" -m venv "$VENV"
  fi
  "$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null
  log "building and installing ringleader (C++ core + bindings) into $VENV"
  "$VENV/bin/python" -m pip install -q ".[test]"
}

cmd=${1:-}
case "$cmd" in
  demo)
    setup
    shift
    exec "$VENV/bin/ringleader" demo "$@"
    ;;
  test)
    setup
    "$VENV/bin/python" -m pip install -q cmake ninja
    # The firmware preset's cross toolchain and emulator (docs/firmware.md); without recommends
    # (qemu-system-arm's would bring a GUI).
    fw_missing=()
    for pkg in gcc-arm-none-eabi libstdc++-arm-none-eabi-newlib libnewlib-arm-none-eabi qemu-system-arm; do
      dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || fw_missing+=("$pkg")
    done
    if [ ${#fw_missing[@]} -gt 0 ]; then
      log "installing Debian packages: ${fw_missing[*]}"
      FW_SUDO=""
      if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null || { log "need root (or sudo) to apt-get install ${fw_missing[*]}"; exit 1; }
        FW_SUDO=sudo
      fi
      $FW_SUDO apt-get update -qq
      DEBIAN_FRONTEND=noninteractive $FW_SUDO apt-get install -y -qq --no-install-recommends \
        "${fw_missing[@]}" >/dev/null
    fi
    # The fuzz preset's clang and its libFuzzer runtime (docs/fuzzing.md). clang only recommends
    # the runtime (libclang-rt-<major>-dev), so an install without recommends lacks it.
    need_apt clang
    FUZZ_RT="$(clang --print-runtime-dir)/libclang_rt.fuzzer-$(uname -m).a"
    [ -f "$FUZZ_RT" ] || need_apt "libclang-rt-$(clang -dumpversion | cut -d. -f1)-dev"
    [ -f "$FUZZ_RT" ] || { log "no libFuzzer runtime at $FUZZ_RT after installing it"; exit 1; }
    NINJA=(-G Ninja -DCMAKE_MAKE_PROGRAM="$VENV/bin/ninja")
    log "C++ core: configure, build, ctest"
    "$VENV/bin/cmake" -S . -B build/ctest "${NINJA[@]}" -DCMAKE_BUILD_TYPE=Release >/dev/null
    "$VENV/bin/cmake" --build build/ctest
    "$VENV/bin/ctest" --test-dir build/ctest --output-on-failure
    log "embedded profile on the host (sanitizers): cmake --preset embedded, build, ctest"
    "$VENV/bin/cmake" --preset embedded "${NINJA[@]}" >/dev/null
    "$VENV/bin/cmake" --build --preset embedded
    "$VENV/bin/ctest" --preset embedded
    log "firmware (Cortex-M4F cross build, run under QEMU, size check): cmake --preset firmware"
    "$VENV/bin/cmake" --preset firmware "${NINJA[@]}" >/dev/null
    "$VENV/bin/cmake" --build --preset firmware
    "$VENV/bin/ctest" --preset firmware
    log "fuzzing the receive path (libFuzzer, ASan + UBSan, 20 s a target): cmake --preset fuzz"
    "$VENV/bin/cmake" --preset fuzz "${NINJA[@]}" >/dev/null
    "$VENV/bin/cmake" --build --preset fuzz
    "$VENV/bin/ctest" --preset fuzz
    log "Python: pytest"
    exec "$VENV/bin/python" -m pytest
    ;;
  *)
    echo "usage: ./run.sh demo | test" >&2
    exit 2
    ;;
esac
