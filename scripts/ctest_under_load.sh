#!/usr/bin/env bash
# The suite's robustness to a loaded machine: `ctest -j2` RUNS times in a row while two
# single-thread trainings run beside it (a segmenter on the real frames, RoboDepth on a phantom
# sequence), stopping at the first failing run. One line per run in WORK/runs.tsv (run, exit
# status, tests passed/total, seconds, load average, commit) and each run's ctest output in
# WORK/ctest_N.log.
#
#   scripts/ctest_under_load.sh BUILD [RUNS=20] [WORK=runs/ctest_under_load]
#   RESUME=1 scripts/ctest_under_load.sh BUILD 20    # go on after an interrupted series
#
# BUILD is a configured and built build folder (its tests included). The trainings are stopped
# when the script ends, however it ends. With RESUME=1 an interrupted series (the machine stopped,
# not a test) goes on from its next run, provided every run recorded so far passed at the
# commit checked out now, with no local change; otherwise the script refuses (exit 2) and a new
# series has to start. BUILD must be built from that checkout (the script does not build).
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
RUNS="${2:-20}"
WORK="$(realpath -m "${3:-$ROOT/runs/ctest_under_load}")"
BUILD_DIR="$(realpath "$1")"
REAL="$ROOT/../shared/data/real/cholecseg8k_video01"
[ -d "$REAL" ] || { echo "ctest_under_load: no real frames at $REAL" >&2; exit 2; }
# The commit the runs test; "+changes" when the checkout differs from it (never resumed).
COMMIT="$(git -C "$ROOT" rev-parse HEAD 2>/dev/null || echo unknown)"
[ -z "$(git -C "$ROOT" status --porcelain --untracked-files=no 2>/dev/null)" ] ||
  COMMIT="$COMMIT+changes"
mkdir -p "$WORK"
first=1
if [ "${RESUME:-0}" = 1 ] && [ -s "$WORK/runs.tsv" ]; then
  awk -F'\t' -v c="$COMMIT" 'NR > 1 && ($2 != 0 || $7 != c) { bad = 1 } END { exit bad }' \
    "$WORK/runs.tsv" && [[ "$COMMIT" != *+changes ]] || {
    echo "ctest_under_load: cannot resume: $WORK/runs.tsv holds a failed run or another commit" \
      "than $COMMIT" >&2
    exit 2
  }
  first=$(($(tail -n +2 "$WORK/runs.tsv" | wc -l) + 1))
  echo "ctest_under_load: resuming at run $first of $RUNS (commit $COMMIT)"
else
  printf 'run\texit\tpassed\ttotal\tseconds\tload_average\tcommit\n' >"$WORK/runs.tsv"
fi

# The trainings are found by their output folders (below WORK), whatever their process ids.
trainings_alive() { pgrep -f -- "--out $WORK/load_seg" >/dev/null && pgrep -f -- "--out $WORK/load_depth" >/dev/null; }
stop_trainings() { pkill -f -- "--out $WORK/load_" || true; }
trap stop_trainings EXIT

"$BIN/synth_phantom" sequences --out "$WORK/load_train.h5" --num-sequences 2 --frames 60 \
  --seed 7 >"$WORK/synth.log" 2>&1
# Far more epochs than the runs take: the trainings run for as long as the script does.
"$BIN/train_seg" --config "$ROOT/configs/seg_real.yaml" --data "$REAL" --holdout-last 5 \
  --threads 1 --epochs 100000 --no-resume --out "$WORK/load_seg" >"$WORK/load_seg.log" 2>&1 &
"$BIN/train_robodepth" --config "$ROOT/configs/robodepth_cpu.yaml" --data "$WORK/load_train.h5" \
  --threads 1 --epochs 100000 --no-resume --out "$WORK/load_depth" >"$WORK/load_depth.log" 2>&1 &
sleep 20  # both trainings past their start-up
trainings_alive || { echo "ctest_under_load: a training did not start (see $WORK/load_*.log)" >&2; exit 1; }

for i in $(seq "$first" "$RUNS"); do
  t0=$(date +%s)
  rc=0
  (cd "$BUILD_DIR" && ctest -j2 --timeout 900 -LE slow) >"$WORK/ctest_$i.log" 2>&1 || rc=$?
  t1=$(date +%s)
  summary=$(grep -E "tests passed, [0-9]+ tests failed out of" "$WORK/ctest_$i.log" || true)
  total=$(sed -E 's/.* out of ([0-9]+).*/\1/' <<<"$summary")
  failed=$(sed -E 's/.*tests passed, ([0-9]+) tests failed.*/\1/' <<<"$summary")
  trainings_alive || { echo "ctest_under_load: a training ended during run $i" >&2; exit 1; }
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$i" "$rc" "$((total - failed))" "$total" \
    "$((t1 - t0))" "$(cut -d' ' -f1 /proc/loadavg)" "$COMMIT" >>"$WORK/runs.tsv"
  echo "run $i/$RUNS: exit $rc, $((total - failed))/$total passed, $((t1 - t0)) s"
  [ "$rc" -eq 0 ] || { echo "ctest_under_load: run $i failed (see $WORK/ctest_$i.log)" >&2; exit 1; }
done
echo "ctest_under_load: $RUNS runs in a row passed beside two trainings ($WORK/runs.tsv)"
