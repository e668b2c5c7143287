#!/usr/bin/env bash
# "Your own rig" (README) end to end on the simulator: the rendered phantom stands in for the
# capture card and SimRobot for the UR5. Each step is the command a lab runs on its rig, with the
# simulator's flags where the rig's would differ (noted per step); the checks between the steps are
# what a lab would look at. Small sizes, so that it runs in CI in a few minutes; it checks that the
# chain connects, not the accuracy of one-epoch models (docs/RESULTS.md has those).
#
#   scripts/walkthrough_rig.sh [BUILD_DIR=build] [OUT_DIR=runs/walkthrough]
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
OUT="${2:-$ROOT/runs/walkthrough}"
rm -rf "$OUT"
mkdir -p "$OUT"
step() { printf '\n== %s (%s)\n' "$1" "$(date +%T)"; }
tiny_net=(--width-mult 0.125 --input-height 64 --input-width 96 --threads 1)

step "1. calibrate: ChArUco views with logged flange poses (rig: views from --source camera)"
"$BIN/synth_board" --out "$OUT/board" --board charuco --views 20 --width 320 --height 256 \
  --hfov-deg 70 --distance-min 0.16 --distance-max 0.3 --pose-noise-mm 0.1 --pose-noise-deg 0.05
"$BIN/calibrate_camera" "$OUT/board/images" --board charuco --out "$OUT/camera.yaml" \
  --truth "$OUT/board/truth.yaml"
"$BIN/calibrate_hand_eye" "$OUT/board/images" --board charuco --poses "$OUT/board/poses.csv" \
  --camera "$OUT/camera.yaml" --out "$OUT/calib.yaml" --truth "$OUT/board/truth.yaml"

step "2. record: the RoboDepth protocol on the arm (rig: --source camera --input DEVICE --backend urscript --ur-host IP)"
"$BIN/record_sequence" --out "$OUT/rec.h5" --calibration "$OUT/calib.yaml" --frames 40 \
  --tool-seg-model "$ROOT/weights/seg_tool_phantom.pt" --truth --time-scale 4 --quiet
"$BIN/inspect_sequence" "$OUT/rec.h5"
# The recording's poses and pictures belong together: frames 0 -> 8 warped with the rendered
# depth (a rig has no depth truth: it checks with --depth model after step 5).
"$BIN/warp_check" --data "$OUT/rec.h5" -m 0 -n 8 --out "$OUT/warp_check"

step "3. label frames (rig: LabelMe / CVAT / COCO / EndoVis labels -> import_segmentation)"
"$BIN/synth_phantom" segmentation --out "$OUT/seg" --train 24 --val 6 --test 6 --phantoms 3

step "4. train_seg"
"$BIN/train_seg" --data "$OUT/seg" --out "$OUT/seg_model" --epochs 1 "${tiny_net[@]}"

step "5. train_robodepth on the recording"
"$BIN/train_robodepth" --data "$OUT/rec.h5" --out "$OUT/depth_model" --epochs 1 \
  --batch-size 2 --max-pairs-per-epoch 16 --tool-weight 12 "${tiny_net[@]}"
"$BIN/warp_check" --data "$OUT/rec.h5" -m 0 -n 8 --depth model \
  --depth-model "$OUT/depth_model/robodepth.pt" --out "$OUT/warp_check_model"

step "6. build_heatmap over surgical recordings (rig: your videos)"
"$BIN/synth_phantom" sequences --out "$OUT/videos.h5" --num-sequences 2 --frames 30 --seed 5
"$BIN/build_heatmap" --config "$ROOT/configs/heatmap.yaml" --seg-model "$OUT/seg_model/model.pt" \
  --inputs "$OUT/videos.h5" --out "$OUT/heatmap.h5"

step "7. deploy with the trained models and the heatmap (rig: --source camera --backend urscript)"
"$BIN/deploy" --source sim --backend sim --seg-model "$OUT/seg_model/model.pt" \
  --depth-model "$OUT/depth_model/robodepth.pt" --heatmap "$OUT/heatmap.h5" --duration 4 \
  --out "$OUT/deploy" --quiet

step "done"
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
rec = json.load(open(f"{out}/rec.h5.json"))
wc = json.load(open(f"{out}/warp_check/warp_check.json"))
dep = json.load(open(f"{out}/deploy/report.json"))
print(f"walk-through: recording {rec['frames']} frames, max RCM error {rec['max_rcm_error_m']*1e3:.4f} mm; "
      f"warp_check 0->8 {wc['mean_error_valid']:.3f} (unwarped {wc['mean_error_without_warp']:.3f}); "
      f"deploy {dep['backend']} backend, {dep['duration_s']:.1f} s, stop {dep['stop_reason']}, "
      f"max RCM {dep['max_rcm_error_m']*1e3:.3f} mm -> {out}")
assert wc["mean_error_valid"] < 0.7 * wc["mean_error_without_warp"], "recorded poses do not warp"
assert dep["stop_reason"] == "duration" and not dep["failure"], "deploy did not run its duration"
PY
