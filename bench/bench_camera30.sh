#!/usr/bin/env bash
# deploy on a 30 fps camera without the renderer in the loop: phantom frames rendered beforehand
# (bench_perception --repeat 0 --dump), played by GStreamer at 30 fps (filesrc ! rawvideoparse !
# appsink sync=true: the sink waits for each frame's time), `deploy --source camera` dry with the
# shipped models. Per run, from report.json and perception_log.csv: frames captured, processed and
# dropped (captured while perception was busy, or before its first grab), frozen and failed
# frames, the perception step per processed frame (segmentation + depth: with the depth network
# beside the segmenter, depth is the wait for it after the mask) and the capture-to-measurement
# latency, p50 / p95. Run it on a quiet machine.
#   bench/bench_camera30.sh [BUILD_DIR [SECONDS [RUNS]]]      (defaults: build 10 3)
. "$(dirname "$0")/../scripts/lib.sh"  # set -euo pipefail; ROOT, BIN
SECONDS_PER_RUN="${2:-10}"
RUNS="${3:-3}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
size=$("$BIN/bench_perception" --frames $((SECONDS_PER_RUN * 30)) --repeat 0 --step-mm 0.05 \
  --dump "$TMP/frames.rgb")
W=$(/usr/bin/python3 -c 'import json,sys; print(json.loads(sys.argv[1])["width"])' "$size")
H=$(/usr/bin/python3 -c 'import json,sys; print(json.loads(sys.argv[1])["height"])' "$size")
PIPE="filesrc location=$TMP/frames.rgb ! rawvideoparse width=$W height=$H format=rgb framerate=30/1 ! videoconvert ! appsink sync=true"
for r in $(seq 1 "$RUNS"); do
  echo "load before run $r: $(cut -d' ' -f1-3 /proc/loadavg)"
  "$BIN/deploy" --source camera --perception models --duration $((SECONDS_PER_RUN + 5)) \
    --input "$PIPE" --out "$TMP/run$r" --quiet >"$TMP/run$r.log" 2>&1 ||
    { cat "$TMP/run$r.log" >&2; exit 1; }
  /usr/bin/python3 - "$TMP/run$r" "$r" <<'PY'
import csv, json, statistics, sys
out, r = sys.argv[1], sys.argv[2]
p = json.load(open(f"{out}/report.json"))["perception"]
rows = [x for x in csv.DictReader(open(f"{out}/perception_log.csv")) if x["fault"] == "0"]
step = [float(x["segmentation_ms"]) + float(x["depth_ms"]) for x in rows]
q = lambda v, pc: statistics.quantiles(v, n=100, method="inclusive")[pc - 1]
first = min(int(x["source_frame"]) for x in rows if int(x["source_frame"]) >= 0)
print(f"run {r}: captured {p['camera_frames']}, processed {p['frames_processed']}, dropped "
      f"{p['dropped_frames']} ({first} before the first grab), frozen {p['frozen_frames']}, camera "
      f"errors {p['camera_errors']}; step p50 / p95 {q(step, 50):.1f} / {q(step, 95):.1f} ms; "
      f"latency p50 / p95 {p['latency_ms_p50']:.1f} / {p['latency_ms_p95']:.1f} ms; rate "
      f"{p['rate_hz']:.1f} Hz; tips in {sum(x['tip_found'] == '1' for x in rows)} frames; first "
      f"frame's segmentation {float(rows[0]['segmentation_ms']):.1f} ms")
PY
done
