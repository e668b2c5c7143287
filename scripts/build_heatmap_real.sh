#!/usr/bin/env bash
# The real-video heatmap: build_heatmap over ../shared/data/real/video3.mp4 (854x480, 81
# frames, two instruments) with the segmenter fine-tuned on real frames, then the PNG into
# docs/figures. The heatmap file stays under runs/ (it holds a real frame; real data never goes
# into the repository).
#
#   scripts/build_heatmap_real.sh [BUILD_DIR=build] [MODEL=weights/seg_real.pt] [OUT_DIR=runs/heatmap/video3]
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
MODEL="${2:-$ROOT/weights/seg_real.pt}"
OUT="${3:-$ROOT/runs/heatmap/video3}"
VIDEO="$ROOT/../shared/data/real/video3.mp4"
if [[ ! -f "$VIDEO" ]]; then
  echo "build_heatmap_real.sh: $VIDEO not found (the shared real-data folder is absent)" >&2
  exit 1
fi
mkdir -p "$OUT"
# Distal tip (the model was trained on whole-instrument masks) and, for comparison, the SPEC's
# centroid of the largest component.
"$BIN/build_heatmap" --config "$ROOT/configs/heatmap_real.yaml" --seg-model "$MODEL" \
  --inputs "$VIDEO" --out "$OUT/heatmap.h5"
"$BIN/build_heatmap" --config "$ROOT/configs/heatmap_real.yaml" --seg-model "$MODEL" \
  --inputs "$VIDEO" --tip-mode largest --out "$OUT/heatmap_centroid.h5"
# Without the tracker: what the segmenter alone gives.
"$BIN/build_heatmap" --config "$ROOT/configs/heatmap_real.yaml" --seg-model "$MODEL" \
  --inputs "$VIDEO" --max-bridge 0 --out "$OUT/heatmap_no_tracker.h5"
cp "$OUT/heatmap.png" "$ROOT/docs/figures/heatmap_video3.png"
cp "$OUT/heatmap_centroid.png" "$ROOT/docs/figures/heatmap_video3_centroid.png"
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
for name in ("heatmap", "heatmap_centroid", "heatmap_no_tracker"):
    s = json.load(open(f"{out}/{name}.json"))
    st = s["stats"]
    print(f"{name:20s} frames {st['frames']}  detections {st['detections']} ({100*st['detection_rate']:.1f}%)"
          f"  bridged {st['bridged']} ({100*st['bridged_rate']:.1f}%)  rejected {st['rejected']}"
          f"  missed {st['missed']}  peak_px {s['peak_px']}  bandwidth {s['bandwidth']}  {s['fps']:.1f} frames/s")
PY
