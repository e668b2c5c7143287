#!/usr/bin/env bash
# Tip-segmenter inference: C++ TorchScript (bench_seg) vs the same weights under PyTorch eager in
# Python (bench_seg_eager.py), same machine, same run, one thread each (SPEC §10).
#   bench/bench_seg.sh [BUILD_DIR=build] [MODEL=weights/seg_phantom.pt]
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BUILD="${1:-$ROOT/build}"
MODEL="${2:-$ROOT/weights/seg_phantom.pt}"
cpp_ms=$(LAPFOV_SEG_MODEL="$MODEL" "$BUILD/bin/bench_seg" --benchmark_format=json 2>/dev/null |
  /usr/bin/python3 -c 'import json,sys; print(json.load(sys.stdin)["benchmarks"][0]["real_time"])')
py=$(/usr/bin/python3 "$ROOT/bench/bench_seg_eager.py" "$MODEL")
/usr/bin/python3 - "$cpp_ms" "$py" <<'PY'
import json, sys
cpp = float(sys.argv[1]); py = json.loads(sys.argv[2])
print(f"C++ TorchScript          {cpp:8.2f} ms/frame")
print(f"Python TorchScript       {py['torchscript_py_ms']:8.2f} ms/frame")
print(f"Python eager (PyTorch)   {py['eager_ms']:8.2f} ms/frame")
print(f"ratio eager / C++        {py['eager_ms'] / cpp:8.2f}")
print(f"max |eager - TorchScript| {py['max_abs_diff_eager_vs_torchscript']:.2e}")
PY
