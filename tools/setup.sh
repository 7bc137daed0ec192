#!/usr/bin/env bash
# Idempotent set-up on a fresh Debian machine with python3: a virtual environment in .venv with
# ROS 2 Jazzy (rclpy, common_interfaces) from PyPI wheels and everything klwind_ros needs.
# Re-running it is cheap: it skips the install when the requirements have not changed.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
REQ=tools/requirements.txt
STAMP=.venv/.klwind_requirements.sha256
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv with $($PY --version 2>&1)"
  "$PY" -m venv .venv
fi
want=$(sha256sum "$REQ" | cut -d' ' -f1)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
  echo "[setup] .venv is up to date"
else
  echo "[setup] installing $REQ into .venv (a few minutes on a fresh machine)"
  .venv/bin/python -m pip install --quiet --upgrade pip >/dev/null 2>&1 || true
  .venv/bin/python -m pip install --quiet -r "$REQ" 2> >(grep -v "is ignored: it is neither" >&2)
  echo "$want" > "$STAMP"
fi
.venv/bin/python -c 'import rclpy, pinocchio, rosbags, mcap, sensor_msgs.msg' \
  || { echo "[setup] the environment in .venv does not import; remove .venv and rerun" >&2; exit 1; }
# compile the numba kernels once (cached next to their sources), so the first planner start and
# the first training do not each pay a few seconds of compilation
.venv/bin/python -c 'from klwind_ros.core.learning import passes; from klwind_ros.core.control import kernels; from klwind_ros.core.band import physics; passes.warm_up(); kernels.warm_up(); physics.warm_up()' \
  || { echo "[setup] the numba kernels do not compile" >&2; exit 1; }
