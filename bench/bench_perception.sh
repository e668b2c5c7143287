#!/usr/bin/env bash
# deploy's perception step against the same weights in PyTorch eager (Python, Debian's
# python3-torch), on the same rendered phantom frames, in one run (SPEC §10): the C++ step as
# deploy serves it (optimized graphs, depth beside the segmenter, keep_inference_memory), the same
# step without keep_inference_memory, and eager Python as a script runs it (glibc defaults, one
# and two threads) and with the same malloc setting (MALLOC_MMAP_THRESHOLD_/MALLOC_TRIM_THRESHOLD_).
# Run it on a quiet machine: every process here is timed on the same cores.
#   bench/bench_perception.sh [BUILD_DIR [FRAMES [REPEAT]]]      (defaults: build 60 3)
#   (models: $LAPFOV_SEG_MODEL, $LAPFOV_DEPTH_MODEL; default the shipped phantom ones)
. "$(dirname "$0")/../scripts/lib.sh"  # set -euo pipefail; ROOT, BIN
FRAMES="${2:-60}"
REPEAT="${3:-3}"
SEG="${LAPFOV_SEG_MODEL:-$ROOT/weights/seg_phantom.pt}"
DEPTH="${LAPFOV_DEPTH_MODEL:-$ROOT/weights/robodepth_phantom.pt}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
run_cpp() {
  "$BIN/bench_perception" --seg-model "$SEG" --depth-model "$DEPTH" --frames "$FRAMES" \
    --repeat "$REPEAT" "$@"
}
run_cpp --dump "$TMP/frames.rgb" >"$TMP/cpp_keep.json"
run_cpp --glibc-defaults >"$TMP/cpp_default.json"
W=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["width"])' "$TMP/cpp_keep.json")
H=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["height"])' "$TMP/cpp_keep.json")
eager() {  # LibTorch's Python warnings go to a log, shown if the script fails
  /usr/bin/python3 "$ROOT/bench/bench_perception_eager.py" "$SEG" "$DEPTH" "$TMP/frames.rgb" "$W" \
    "$H" "$@" 2>"$TMP/eager.err" || { cat "$TMP/eager.err" >&2; return 1; }
}
eager 1 "$REPEAT" >"$TMP/py1.json"
eager 2 "$REPEAT" >"$TMP/py2.json"
MALLOC_MMAP_THRESHOLD_=268435456 MALLOC_TRIM_THRESHOLD_=1073741824 eager 1 "$REPEAT" >"$TMP/py1_keep.json"
MALLOC_MMAP_THRESHOLD_=268435456 MALLOC_TRIM_THRESHOLD_=1073741824 eager 2 "$REPEAT" >"$TMP/py2_keep.json"
/usr/bin/python3 - "$TMP" "$SEG" "$DEPTH" <<'PY'
import json, os, sys
d = sys.argv[1]
load = lambda n: json.load(open(os.path.join(d, n + ".json")))
ck, cd = load("cpp_keep"), load("cpp_default")
py = {n: load(n) for n in ("py1", "py2", "py1_keep", "py2_keep")}
print(f"models: {os.path.basename(sys.argv[2])}, {os.path.basename(sys.argv[3])}; "
      f"{ck['frames']} phantom frames {ck['width']}x{ck['height']} x {ck['repeat']} passes")
print(f"eager vs TorchScript max |diff|: {py['py1']['max_abs_diff_eager_vs_torchscript']}")
rows = [("C++ " + k + (" (keep_inference_memory)" if c is ck else " (glibc defaults)"), v)
        for c in (ck, cd) for k, v in c["variants"].items()]
names = {"py1": "1 thread, glibc defaults", "py2": "2 threads, glibc defaults",
         "py1_keep": "1 thread, same malloc setting", "py2_keep": "2 threads, same malloc setting"}
for n, r in py.items():
    rows += [(f"Python eager {k}, {names[n]}", v) for k, v in r["variants"].items()]
print("| variant | p50 [ms] | p95 [ms] |\n|---|---|---|")
for name, v in rows:
    print(f"| {name} | {v['p50_ms']:.2f} | {v['p95_ms']:.2f} |")
ours = ck["variants"]["step, optimized, depth beside the segmenter"]
print("\ntips found per pass:", {k: v["tips_found"] for k, v in ck["variants"].items() if "tips_found" in v},
      "eager:", py["py1"]["tips_found"] // ck["repeat"])
print("whole step, eager / deploy's C++ step (p50, p95; deploy's step uses two cores, one thread per network):")
for n, r in py.items():
    e = r["variants"]["step"]
    print(f"  eager {names[n]}: {e['p50_ms'] / ours['p50_ms']:.2f}x, {e['p95_ms'] / ours['p95_ms']:.2f}x")
for part, cpp in (("segmenter", "segmenter, optimized"), ("depth", "depth, optimized")):
    e, c = py["py1"]["variants"][part], ck["variants"][cpp]
    ek = py["py1_keep"]["variants"][part]
    print(f"{part}, eager 1 thread / C++ optimized (p50): {e['p50_ms'] / c['p50_ms']:.2f}x "
          f"(same malloc setting: {ek['p50_ms'] / c['p50_ms']:.2f}x)")
PY
