#!/usr/bin/env bash
# The README's main job: install what is missing, configure + build `deploy` into build/, and run it
# closed loop on the simulator (rendered phantom, UR5 kinematics through a trocar) with the shipped
# weights. Writes out/deploy/{report.json, report.md, errors.png, frames.png, deploy_log.csv}.
#   scripts/run_main.sh                      # configs/deploy.yaml
#   scripts/run_main.sh --motion spiral      # any deploy flag overrides the config
# Env: BUILD_DIR (build), OUT (out/deploy).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
export CCACHE_BASEDIR="$PWD"
OUT=${OUT:-out/deploy}
scripts/install_deps.sh
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD_DIR" -j "$(nproc)" --target deploy

SEG=weights/seg_phantom.pt
DEPTH=weights/robodepth_phantom.pt
have() { [ -f "$1" ] && [ -f "${1%.pt}.json" ]; }
MODE=(--perception models)
if ! have "$SEG"; then
  echo "[run_main] $SEG (+ card) is missing: running with ground-truth perception" \
       "(--perception gt) instead of the shipped models" >&2
  MODE=(--perception gt)
elif ! have "$DEPTH"; then
  echo "[run_main] $DEPTH (+ card) is missing: segmenter with ground-truth depth" \
       "(--depth-source gt) instead of RoboDepth" >&2
  MODE=(--perception models --depth-source gt)
fi
EXTRA=()
for h in weights/heatmap_phantom.h5 weights/heatmap.h5; do
  if [ -f "$h" ]; then EXTRA+=(--heatmap "$h"); echo "[run_main] targets from $h"; break; fi
done
mkdir -p "$OUT"
"$BUILD_DIR/bin/deploy" --config configs/deploy.yaml "${MODE[@]}" \
    --seg-model "$SEG" --depth-model "$DEPTH" --out "$OUT" "${EXTRA[@]}" "$@"
echo "[run_main] report: $OUT/report.md"
cat "$OUT/report.md"
