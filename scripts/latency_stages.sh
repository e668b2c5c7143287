#!/usr/bin/env bash
# Glass-to-command latency of `deploy` on the simulator, per stage (docs/RESULTS.md): the
# rendered camera stands in for the capture card (a frame's "glass" time is the robot time it
# was rendered at), the shipped models run on the CPU. From perception_log.csv (per frame) and
# deploy_log.csv (per tick: the measurement's frame and age), for every frame that reached the
# controller: render, segmentation, depth, the rest of the perception step, the wait for the next
# control period, and the total from capture to the first control period that used it.
#
#   scripts/latency_stages.sh [BUILD_DIR=build] [OUT_DIR=runs/latency] [DURATION_S=20]
. "$(dirname "$0")/lib.sh"  # set -euo pipefail; ROOT, BIN
OUT="${2:-$ROOT/runs/latency}"
DURATION="${3:-20}"
"$BIN/deploy" --source sim --backend sim --perception models --duration "$DURATION" \
  --out "$OUT" --quiet
python3 - "$OUT" <<'PY'
import csv, sys
out = sys.argv[1]
frames = list(csv.DictReader(open(f"{out}/perception_log.csv")))
first_age = {}  # frame id (1-based) -> measurement age at the first tick that used it [s]
for r in csv.DictReader(open(f"{out}/deploy_log.csv")):
    k = int(float(r["frame"]))
    if k > 0 and k not in first_age:
        first_age[k] = float(r["measurement_age_s"])
rows = []
for k, age in sorted(first_age.items()):
    f = frames[k - 1]
    lat, grab = float(f["latency_ms"]), float(f["frame_ms"])
    seg, dep = float(f["segmentation_ms"]), float(f["depth_ms"])
    rows.append({"render (capture)": grab, "segmentation": seg, "depth": dep,
                 "rest of perception": lat - grab - seg - dep,
                 "wait for the control period": 1e3 * age - lat,
                 "glass to command": 1e3 * age})
def pct(v, p):
    v = sorted(v); i = (len(v) - 1) * p; lo = int(i); hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (i - lo)
print(f"{len(rows)} frames of {len(frames)} reached the controller")
print(f"| stage | p50 [ms] | p95 [ms] |\n|---|---|---|")
for key in rows[0]:
    vals = [r[key] for r in rows]
    print(f"| {key} | {pct(vals, 0.5):.1f} | {pct(vals, 0.95):.1f} |")
PY
