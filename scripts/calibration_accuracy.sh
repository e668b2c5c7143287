#!/usr/bin/env bash
# Calibration accuracy against the board renderer's ground truth (docs/RESULTS.md §9): for a
# chessboard and a ChArUco board and several seeds, synth_board renders 20 views (640x480,
# 60 deg, k1 = -0.12, k2 = 0.03, off-centre principal point, logged flange poses with 0.1 mm /
# 0.05 deg noise per axis), then calibrate_camera and calibrate_hand_eye run on them and print
# their errors against the truth (K in %, T_ee_cam per hand-eye method in deg and mm).
#
#   scripts/calibration_accuracy.sh [BUILD_DIR=build] [OUT_DIR=runs/calibration] [SEEDS="1 2 3"]
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
OUT="${2:-$ROOT/runs/calibration}"
SEEDS="${3:-1 2 3}"
for board in chessboard charuco; do
  for seed in $SEEDS; do
    d="$OUT/$board/seed$seed"
    mkdir -p "$d"
    echo "== $board, seed $seed"
    "$BIN/synth_board" --out "$d" --board "$board" --views 20 --seed "$seed" \
      --dist=-0.12,0.03,0,0,0 --cx-offset 6 --cy-offset -4 --aspect 1.002 \
      --pose-noise-mm 0.1 --pose-noise-deg 0.05 2>/dev/null
    "$BIN/calibrate_camera" "$d/images" --board "$board" --out "$d/camera.yaml" \
      --truth "$d/truth.yaml" 2>/dev/null
    "$BIN/calibrate_hand_eye" "$d/images" --board "$board" --poses "$d/poses.csv" \
      --camera "$d/camera.yaml" --out "$d/calib.yaml" --truth "$d/truth.yaml" 2>/dev/null
  done
done
