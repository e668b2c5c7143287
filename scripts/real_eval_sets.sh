#!/usr/bin/env bash
# The sets the real-frame segmentation measures use, built from the tree and ../shared/data/real:
#   OUT/phantom_tools  200 phantom renders, 640x360, whole-instrument masks: instruments to paste
#   OUT/video3         frames of video3.mp4 with the instrument polygons of data/annotations/
#                      video3_cvat.xml (CVAT for video 1.1): a video the segmenter never trains on
#
#   scripts/real_eval_sets.sh [BUILD_DIR=build] [OUT=runs/seg_measures/eval_sets]
# A set that exists already is kept.
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
OUT="${2:-$ROOT/runs/seg_measures/eval_sets}"
mkdir -p "$OUT"
if [ ! -d "$OUT/phantom_tools/train" ]; then
  "$BIN/synth_phantom" segmentation --out "$OUT/phantom_tools" --train 200 --val 1 --test 1 \
    --phantoms 12 --mask tool --width 640 --height 360 --seed 7 >/dev/null
fi
if [ ! -d "$OUT/video3/masks" ]; then
  "$BIN/import_segmentation" --format cvat --input "$ROOT/data/annotations/video3_cvat.xml" \
    --images "$ROOT/../shared/data/real/video3.mp4" --out "$OUT/video3" >/dev/null
fi
