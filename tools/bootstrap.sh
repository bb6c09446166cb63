#!/usr/bin/env bash
# One bootstrap for both README commands: creates .venv, installs the pinned requirements (ROS 2
# Kilted wheels included), installs trc_monitor in editable mode and, when msg_defs/ holds an
# interface package, builds it into the venv. Idempotent: with nothing changed it only compares
# a hash and returns.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${TRC_VENV:-.venv}
PYTHON=${PYTHON:-python3.11}
command -v "$PYTHON" >/dev/null 2>&1 || PYTHON=python3

inputs() {
  cat requirements.txt setup.py setup.cfg pyproject.toml package.xml tools/bootstrap.sh
  find msg_defs -type f \( -name '*.msg' -o -name 'CMakeLists.txt' -o -name 'package.xml' \) \
    -print0 2>/dev/null | sort -z | xargs -0 -r cat
  "$PYTHON" --version
}
want=$(inputs | sha256sum | cut -d' ' -f1)
stamp="$VENV/.trc-bootstrap"

# numba's compiled loops, cached (cache=True) so that no command compiles on first use; redone
# when a compiled module changes (tools/warm_numba.py says where the cache lives)
warm() {
  local have
  have=$(cat $(grep -rl --include='*.py' 'numba.njit' trc_monitor | sort) tools/warm_numba.py \
    | sha256sum | cut -d' ' -f1)
  [ -f "$VENV/.trc-numba" ] && [ "$(cat "$VENV/.trc-numba")" = "$have" ] && return 0
  echo "bootstrap: compiling the numba loops into their cache" >&2
  "$VENV/bin/python" tools/warm_numba.py >&2
  echo "$have" >"$VENV/.trc-numba"
}

# the package's bytecode, written even where PYTHONDONTWRITEBYTECODE is set (as on CI), so a
# command does not compile its modules on every start (about 0.1 s of `trc replay`)
bytecode() {
  "$VENV/bin/python" -m compileall -q trc_monitor >/dev/null
}

if [ -x "$VENV/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  warm
  bytecode
  echo "bootstrap: $VENV is up to date" >&2
  exit 0
fi

echo "bootstrap: setting up $VENV" >&2
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
pip=("$VENV/bin/python" -m pip --disable-pip-version-check -q)
"${pip[@]}" install -r requirements.txt 2> >(grep -v "^WARNING: Location" >&2)
"${pip[@]}" install --no-deps --no-build-isolation -e . 2> >(grep -v "^WARNING: Location" >&2)

if [ -f msg_defs/CMakeLists.txt ]; then
  echo "bootstrap: building the interfaces in msg_defs/" >&2
  venv_abs=$(cd "$VENV" && pwd)
  build=$(mktemp -d)
  AMENT_PREFIX_PATH="$venv_abs" PATH="$venv_abs/bin:$PATH" cmake -S msg_defs -B "$build" \
    -DCMAKE_PREFIX_PATH="$venv_abs" -DCMAKE_INSTALL_PREFIX="$venv_abs" \
    -DPython3_EXECUTABLE="$venv_abs/bin/python" -DBUILD_TESTING=OFF >"$build/cmake.log" 2>&1 \
    || { cat "$build/cmake.log" >&2; exit 1; }
  AMENT_PREFIX_PATH="$venv_abs" cmake --build "$build" --target install -j2 \
    >"$build/build.log" 2>&1 || { tail -50 "$build/build.log" >&2; exit 1; }
  rm -rf "$build"
fi
echo "$want" >"$stamp"
warm
bytecode
echo "bootstrap: done" >&2
