#!/usr/bin/env bash
# ringleader: set up and run, from a fresh checkout, with nothing installed by hand first.
#
#   ./run.sh demo   set up, then run the main job (ringleader demo)
#   ./run.sh test   set up, then run every test: the C++ core's ctest and the Python pytest suite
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
    log "C++ core: configure, build, ctest"
    "$VENV/bin/cmake" -S . -B build/ctest -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DCMAKE_MAKE_PROGRAM="$VENV/bin/ninja" >/dev/null
    "$VENV/bin/cmake" --build build/ctest
    "$VENV/bin/ctest" --test-dir build/ctest --output-on-failure
    log "Python: pytest"
    exec "$VENV/bin/python" -m pytest
    ;;
  *)
    echo "usage: ./run.sh demo | test" >&2
    exit 2
    ;;
esac
