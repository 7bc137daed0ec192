#!/usr/bin/env bash
# Consecutive runs of the DDS test files, each with the core closed-loop grid tests running
# beside them as load (issue 15: no DDS test may flake on a loaded 2-core machine).
#   bash bench/dds_stress.sh [RUNS]      (default 10; logs and a summary in $OUT, default /tmp)
set -u
cd "$(dirname "$0")/.."
RUNS=${1:-10}
OUT=${OUT:-/tmp/klwind_dds_stress}
mkdir -p "$OUT"
export KLWIND_CACHE_DIR="$OUT/cache"          # the default model is built once, then reused
DDS="test/test_planner.py test/test_mock_servo.py test/test_mock_winding.py
     test/test_record_roundtrip.py test/test_baxter_interface.py test/test_bad_input.py
     test/test_controller.py"
for i in $(seq 1 "$RUNS"); do
  .venv/bin/python -m pytest -q -p no:cacheprovider test/test_simulation.py -k grid \
    > "$OUT/load_$i.log" 2>&1 &
  load=$!
  start=$(date +%s)
  # shellcheck disable=SC2086
  .venv/bin/python -m pytest -q -p no:cacheprovider $DDS > "$OUT/run_$i.log" 2>&1
  rc=$?
  echo "run $i: rc $rc, $(( $(date +%s) - start )) s, $(tail -1 "$OUT/run_$i.log")" \
    | tee -a "$OUT/summary.log"
  wait $load
done
