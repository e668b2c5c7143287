#!/usr/bin/env bash
# A heatmap from the built-in phantom (no recordings needed): synthetic pose-logged sequences
# (HDF5, the RoboDepth protocol), tips from weights/seg_phantom.pt, run as two partial jobs and
# merged, as a lab would over many machines. Output under runs/heatmap/phantom/.
#
#   scripts/build_heatmap_phantom.sh [BUILD_DIR=build] [OUT_DIR=runs/heatmap/phantom] [SEQUENCES=10] [FRAMES=40]
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
OUT="${2:-$ROOT/runs/heatmap/phantom}"
NSEQ="${3:-10}"
FRAMES="${4:-40}"
mkdir -p "$OUT"
HALF=$((NSEQ / 2))
"$BIN/synth_phantom" sequences --out "$OUT/part_a_seqs.h5" --num-sequences "$HALF" --frames "$FRAMES" --seed 11
"$BIN/synth_phantom" sequences --out "$OUT/part_b_seqs.h5" --num-sequences $((NSEQ - HALF)) \
  --first-index "$HALF" --frames "$FRAMES" --seed 11
for p in a b; do
  "$BIN/build_heatmap" --config "$ROOT/configs/heatmap.yaml" --seg-model "$ROOT/weights/seg_phantom.pt" \
    --inputs "$OUT/part_${p}_seqs.h5" --partial --out "$OUT/part_$p.h5"
done
"$BIN/build_heatmap" --merge "$OUT/part_a.h5" "$OUT/part_b.h5" --out "$OUT/heatmap.h5"
python3 -c "
import json; s = json.load(open('$OUT/heatmap.json')); st = s['stats']
print('phantom heatmap: frames', st['frames'], 'detections %.1f%%' % (100*st['detection_rate']),
      'bridged %.1f%%' % (100*st['bridged_rate']), 'rejected', st['rejected'], 'peak_px', s['peak_px'])"
