#!/usr/bin/env bash
# Idempotent set-up for pip mode (no ROS distribution needed):
#   1. a virtual environment in .venv (CPython 3.11: the ROS 2 Kilted wheels are cp311),
#   2. the ROS 2 wheels and Python dependencies from requirements/*.txt,
#   3. msg_defs/ compiled and installed into the venv (skipped when unchanged),
#   4. pe_ros installed in editable mode.
# Each step is skipped when its inputs have not changed since the last run.
# Source it (". scripts/setup.sh") or run it; afterwards .venv/bin has pe-ros and the nodes.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${PE_ROS_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3.11}"

say() { printf '[setup] %s\n' "$*" >&2; }

if [ ! -x "$VENV/bin/python" ]; then
  if ! command -v "$PYTHON" >/dev/null 2>&1; then
    say "error: $PYTHON not found; the ROS 2 wheels need CPython 3.11 (set PYTHON=...)"
    exit 1
  fi
  say "creating virtual environment $VENV"
  "$PYTHON" -m venv "$VENV"
fi
PY="$VENV/bin/python"
if ! "$PY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
  say "error: $VENV is not CPython 3.11; remove it or set PE_ROS_VENV"
  exit 1
fi

stamp_dir="$VENV/.pe_ros-stamps"
mkdir -p "$stamp_dir"
hash_of() { cat "$@" | sha256sum | cut -d' ' -f1; }

req_hash="$(hash_of "$ROOT"/requirements/*.txt)"
if [ "$(cat "$stamp_dir/requirements" 2>/dev/null)" != "$req_hash" ]; then
  say "installing ROS 2 wheels and Python dependencies (requirements/*.txt)"
  "$PY" -m pip install --quiet --disable-pip-version-check \
    -r "$ROOT/requirements/runtime.txt" \
    -r "$ROOT/requirements/build-interfaces.txt" \
    -r "$ROOT/requirements/dev.txt" 2> >(grep -v "^WARNING: Location" >&2)
  echo "$req_hash" > "$stamp_dir/requirements"
fi

"$PY" "$ROOT/tools/build_interfaces.py"

# the node registry makes the console scripts (setup.py reads it): a new node reinstalls
pkg_hash="$(hash_of "$ROOT/setup.py" "$ROOT/setup.cfg" "$ROOT/package.xml" \
  "$ROOT/pe_ros/nodes/registry.py")"
if [ "$(cat "$stamp_dir/package" 2>/dev/null)" != "$pkg_hash" ] \
    || ! "$PY" -c 'import pe_ros.cli' 2>/dev/null; then
  say "installing pe_ros (editable)"
  "$PY" -m pip install --quiet --disable-pip-version-check --no-deps -e "$ROOT" \
    2> >(grep -v "^WARNING: Location" >&2)
  echo "$pkg_hash" > "$stamp_dir/package"
fi
say "ready: $VENV"
