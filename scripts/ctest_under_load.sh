#!/usr/bin/env bash
# The suite's robustness to a loaded machine: `ctest -j2` RUNS times in a row while two
# single-thread trainings run beside it (a segmenter on the real frames, RoboDepth on a phantom
# sequence), stopping at the first failing run. One line per run in RECORD (run, exit status,
# tests passed/total, seconds, load average, the series' commit, the commit checked out, when the
# run ended) and each run's ctest output in WORK/ctest_N.log.
#
#   scripts/ctest_under_load.sh BUILD [RUNS=20] [WORK=runs/ctest_under_load]
#   RECORD=docs/results/ctest_under_load.tsv RESUME=1 scripts/ctest_under_load.sh BUILD 20
#
# BUILD is a configured and built build folder (its tests included), built from this checkout
# (the script does not build). RECORD is WORK/runs.tsv unless set. The trainings are stopped when
# the script ends, however it ends.
#
# Twenty runs take about 3 hours on a 2-core machine (8 to 10 min each), so a series can be resumed
# (RESUME=1), on another day or machine, from the next run of RECORD (a run cut short records
# nothing): provided every run in RECORD passed, and the checkout holds the series' code, i.e. it
# differs from the series' commit in nothing but Markdown pages no test reads (every *.md but
# docs/formats.md, whose examples ctest parses) and RECORD itself. Otherwise the script refuses
# (exit 2) and a new series has to start. A series started on a checkout with other local changes
# is recorded as COMMIT+changes and can never be resumed.
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
RUNS="${2:-20}"
WORK="$(realpath -m "${3:-$ROOT/runs/ctest_under_load}")"
RECORD="$(realpath -m "${RECORD:-$WORK/runs.tsv}")"
BUILD_DIR="$(realpath "$1")"
REAL="$ROOT/../shared/data/real/cholecseg8k_video01"
[ -d "$REAL" ] || { echo "ctest_under_load: no real frames at $REAL" >&2; exit 2; }

# The paths in which the checkout differs from commit $1 (tracked files, committed or not, and
# untracked files git does not ignore), less those that no build or test reads: Markdown pages
# (docs/formats.md is read by ctest), RECORD.
code_changes_since() {
  local record_rel="${RECORD#"$ROOT"/}"
  { git -C "$ROOT" diff --name-only "$1" -- && git -C "$ROOT" ls-files --others --exclude-standard; } |
    awk -v record="$record_rel" '$0 != record && (!/\.md$/ || $0 == "docs/formats.md")'
}
HEAD="$(git -C "$ROOT" rev-parse HEAD 2>/dev/null || echo unknown)"
mkdir -p "$WORK" "$(dirname "$RECORD")"
first=1
if [ "${RESUME:-0}" = 1 ] && [ -s "$RECORD" ]; then
  COMMIT="$(awk -F'\t' 'NR == 2 { print $7 }' "$RECORD")"
  why=""
  if ! awk -F'\t' -v c="$COMMIT" 'NR > 1 && ($2 != 0 || $7 != c) { bad = 1 } END { exit bad }' "$RECORD"; then
    why="it holds a failed run, or runs of more than one commit"
  elif [[ "$COMMIT" == *+changes ]] || ! git -C "$ROOT" cat-file -e "$COMMIT^{commit}" 2>/dev/null; then
    why="its commit '$COMMIT' is not a commit of this repository"
  elif [ -n "$(code_changes_since "$COMMIT")" ]; then
    why="this checkout's code differs from $COMMIT's: $(code_changes_since "$COMMIT" | head -3 | paste -sd' ')"
  fi
  [ -z "$why" ] || { echo "ctest_under_load: cannot resume from $RECORD: $why" >&2; exit 2; }
  first=$(($(tail -n +2 "$RECORD" | wc -l) + 1))
  if [ "$first" -gt "$RUNS" ]; then
    echo "ctest_under_load: $((first - 1)) runs in a row passed beside two trainings, as recorded" \
      "($RECORD, the code of $COMMIT)"
    exit 0
  fi
  echo "ctest_under_load: resuming at run $first of $RUNS (the code of $COMMIT, checked out $HEAD)"
else
  COMMIT="$HEAD"
  [ -z "$(code_changes_since "$HEAD")" ] || COMMIT="$HEAD+changes"
  printf 'run\texit\tpassed\ttotal\tseconds\tload_average\tcommit\tcheckout\tfinished_utc\n' >"$RECORD"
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
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$i" "$rc" "$((total - failed))" "$total" \
    "$((t1 - t0))" "$(cut -d' ' -f1 /proc/loadavg)" "$COMMIT" "$HEAD" \
    "$(date -u +%Y-%m-%dT%H:%M:%SZ)" >>"$RECORD"
  echo "run $i/$RUNS: exit $rc, $((total - failed))/$total passed, $((t1 - t0)) s"
  [ "$rc" -eq 0 ] || { echo "ctest_under_load: run $i failed (see $WORK/ctest_$i.log)" >&2; exit 1; }
done
echo "ctest_under_load: $RUNS runs in a row passed beside two trainings ($RECORD)"
