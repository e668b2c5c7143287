#!/usr/bin/env bash
# deploy on a 30 fps camera without the renderer in the loop: phantom frames rendered beforehand
# (bench_perception --repeat 0 --dump), played by GStreamer at 30 fps (filesrc ! rawvideoparse !
# appsink sync=true: the sink waits for each frame's time), `deploy --source camera` dry with the
# shipped models. Per run, from report.json and perception_log.csv: frames captured, processed and
# dropped (dropped = captured while perception was busy), the perception step per frame
# (segmentation + depth, the depth's share being its wait when it runs beside the segmenter) and
# the capture-to-measurement latency, p50 / p95. Run it on a quiet machine.
#   bench/bench_camera30.sh [BUILD_DIR=build] [SECONDS=10] [RUNS=3]
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="$(cd "${1:-$ROOT/build}" && pwd)"
SECONDS_PER_RUN="${2:-10}"
RUNS="${3:-3}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
FRAMES=$((SECONDS_PER_RUN * 30))
"$BUILD/bin/bench_perception" --frames "$FRAMES" --repeat 0 --step-mm 0.05 --dump "$TMP/frames.rgb" \
  >/dev/null
PIPE="filesrc location=$TMP/frames.rgb ! rawvideoparse width=320 height=256 format=rgb framerate=30/1 ! videoconvert ! appsink sync=true"
for r in $(seq 1 "$RUNS"); do
  echo "load before run $r: $(cut -d' ' -f1-3 /proc/loadavg)"
  "$BUILD/bin/deploy" --source camera --perception models --duration $((SECONDS_PER_RUN + 5)) \
    --input "$PIPE" --out "$TMP/run$r" --quiet >/dev/null 2>&1
  /usr/bin/python3 - "$TMP/run$r" "$r" <<'PY'
import csv, json, sys
out, r = sys.argv[1], sys.argv[2]
p = json.load(open(f"{out}/report.json"))["perception"]
rows = list(csv.DictReader(open(f"{out}/perception_log.csv")))
step = sorted(float(x["segmentation_ms"]) + float(x["depth_ms"]) for x in rows)
lat = sorted(float(x["latency_ms"]) for x in rows)
def pct(v, q):
    i = (len(v) - 1) * q; lo = int(i); hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (i - lo)
first = min(int(x["source_frame"]) for x in rows)
print(f"run {r}: captured {p['camera_frames']}, processed {p['frames_processed']}, dropped "
      f"{p['dropped_frames']} (of them before the first grab: {first}); step p50 / p95 "
      f"{pct(step, .5):.1f} / {pct(step, .95):.1f} ms; latency p50 / p95 {pct(lat, .5):.1f} / "
      f"{pct(lat, .95):.1f} ms; rate {p['rate_hz']:.1f} Hz; tips {sum(x['tip_found'] == '1' for x in rows)}")
PY
done
