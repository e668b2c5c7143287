#!/usr/bin/env bash
# Training throughput, one process x T threads against T processes x 1 thread (data-parallel on
# c10d Gloo, loopback), for train_seg and train_robodepth on synthetic phantom data, the same
# global batch in both layouts. Prints one table row per run (images per second over the second
# epoch, so start-up, the rendezvous and the first epoch's warm-up are left out) and `uptime`'s
# load before each run, since the machine may be shared.
#   bench/bench_ddp.sh [BUILD_DIR] [WORK_DIR]      (defaults: build, runs/bench_ddp)
# Environment: THREADS (2), REPEATS (2), SEG_IMAGES (64), DEPTH_PAIRS (48), LAYOUTS (processes x
# threads each, default "1x$THREADS ${THREADS}x1"; e.g. "1x1" for the one-thread reference).
# train_seg: configs/seg_cpu.yaml (crops 128x160, width 0.125), 4 images per step in total;
# train_robodepth: configs/robodepth_cpu.yaml without --val, 4 pairs (8 views) per step in total.
# An image is one training image (train_seg) or one target view (train_robodepth, 2 per pair).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
WORK=${2:-runs/bench_ddp}
THREADS=${THREADS:-2}
REPEATS=${REPEATS:-2}
SEG_IMAGES=${SEG_IMAGES:-64}
DEPTH_PAIRS=${DEPTH_PAIRS:-48}
LAYOUTS=${LAYOUTS:-"1x$THREADS ${THREADS}x1"}
BIN=$BUILD/bin
mkdir -p "$WORK"

# Data: a segmentation set with a 2-image validation split (validation is not what is timed),
# and two short pose-logged sequences with instrument masks.
if [ ! -d "$WORK/seg/train" ]; then
  "$BIN/synth_phantom" segmentation --out "$WORK/seg_full" --train "$SEG_IMAGES" --val 2 \
    --test 1 --seed 1 >/dev/null
  mkdir -p "$WORK/seg"
  mv "$WORK/seg_full/train" "$WORK/seg_full/val" "$WORK/seg/"
  rm -rf "$WORK/seg_full"
fi
[ -f "$WORK/seq.h5" ] ||
  "$BIN/synth_phantom" sequences --out "$WORK/seq.h5" --num-sequences 2 --frames 40 --seed 1 \
    >/dev/null

port=$((29600 + $$ % 1000))
# launch N THREADS_PER_RANK OUT CMD...: N ranks (or one plain process when N = 1).
launch() {
  local n=$1 t=$2 out=$3
  shift 3
  rm -rf "$out"
  if [ "$n" -eq 1 ]; then
    "$@" --threads "$t" --out "$out" >"$out.log" 2>&1
  else
    port=$((port + 1))
    local pids=()
    for ((r = 0; r < n; r++)); do
      RANK=$r LOCAL_RANK=$r WORLD_SIZE=$n MASTER_ADDR=127.0.0.1 MASTER_PORT=$port \
        "$@" --threads "$t" --out "$out" >"$out.rank$r.log" 2>&1 &
      pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p"; done
  fi
}

# Images per second over epoch 2: train_seg's curve.csv epoch_time_s; train_robodepth's
# curves.csv elapsed_s at the ends of epochs 1 and 2.
seg_rate() {
  python3 - "$1/curve.csv" "$SEG_IMAGES" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("%.2f" % (int(sys.argv[2]) / float(rows[1]["epoch_time_s"])))
EOF
}
depth_rate() {
  python3 - "$1/curves.csv" "$DEPTH_PAIRS" <<'EOF'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
end = {int(float(r["epoch"])): float(r["elapsed_s"]) for r in rows}
print("%.2f" % (2 * int(sys.argv[2]) / (end[2] - end[1])))
EOF
}

echo "| trainer | layout | global batch | images/s | load before (1/5/15 min) |"
echo "|---|---|---|---|---|"
for ((rep = 0; rep < REPEATS; rep++)); do
  for layout in $LAYOUTS; do
    n=${layout%x*} t=${layout#*x}
    per=$((4 / n))
    load=$(uptime | sed 's/.*load average: //')
    launch "$n" "$t" "$WORK/seg_${n}x$t" "$BIN/train_seg" --config configs/seg_cpu.yaml \
      --data "$WORK/seg" --epochs 2 --batch-size "$per" --no-resume
    echo "| train_seg | $n process(es) x $t thread(s), $per images each | 4 images |" \
      "$(seg_rate "$WORK/seg_${n}x$t") | $load |"
    load=$(uptime | sed 's/.*load average: //')
    launch "$n" "$t" "$WORK/depth_${n}x$t" "$BIN/train_robodepth" \
      --config configs/robodepth_cpu.yaml --data "$WORK/seq.h5" --epochs 2 \
      --max-pairs-per-epoch "$DEPTH_PAIRS" --batch-size "$per" --no-resume
    echo "| train_robodepth | $n process(es) x $t thread(s), $per pairs each | 4 pairs |" \
      "$(depth_rate "$WORK/depth_${n}x$t") | $load |"
  done
done
