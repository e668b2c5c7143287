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
# Every instrument's distal tip (configs/heatmap_real.yaml; the model was trained on
# whole-instrument masks), scored against the hand-marked tips of both instruments; for
# comparison the one tracked tip per frame (as deploy follows it), the same without the tracker,
# and the SPEC's centroid of the largest component.
TRUTH="$ROOT/data/annotations/video3_tips.csv"
hm() { "$BIN/build_heatmap" --config "$ROOT/configs/heatmap_real.yaml" --seg-model "$MODEL" \
  --inputs "$VIDEO" --truth-points "$TRUTH" "$@"; }
hm --out "$OUT/heatmap.h5"
TRACKED="--instruments tracked --min-edge-distance 0"  # the edge margin is for every-instrument tips
hm $TRACKED --out "$OUT/heatmap_tracked.h5"
hm $TRACKED --max-bridge 0 --out "$OUT/heatmap_no_tracker.h5"
hm $TRACKED --tip-mode largest --field-stop 0 --out "$OUT/heatmap_centroid.h5"
cp "$OUT/heatmap.png" "$ROOT/docs/figures/heatmap_video3.png"
cp "$OUT/heatmap_tracked.png" "$ROOT/docs/figures/heatmap_video3_tracked.png"
python3 - "$OUT" <<'PY'
import json, sys
out = sys.argv[1]
for name in ("heatmap", "heatmap_tracked", "heatmap_no_tracker", "heatmap_centroid"):
    s = json.load(open(f"{out}/{name}.json"))
    st, t = s["stats"], s["truth"]
    print(f"{name:20s} frames {st['frames']}  detections {st['detections']} ({100*st['detection_rate']:.1f}%)"
          f"  bridged {st['bridged']}  rejected {st['rejected']}  missed {st['missed']}"
          f"  peak_px {s['peak_px']}  truth peak {t['peak_px']}: error {100*t['peak_error_diag']:.1f} % of"
          f" the diagonal, correlation {t['correlation']:.3f} ({t['correlation_as_built']:.3f} as built)"
          f"  {s['fps']:.1f} frames/s")
PY
