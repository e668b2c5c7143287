#!/usr/bin/env bash
# Regenerates the seed corpora under fuzz/corpus/<target>/ from the project's own files and
# tools: the pose CSV and calibration YAML examples of docs/formats.md, configs/*.yaml, the model
# cards in weights/, sequences written by import_sequence (three real frames of
# ../shared/data/real/cholecseg8k_video01, scaled to 8x8) and synth_phantom (32x32), heatmaps
# written by build_heatmap, UR state messages laid out as tests/robot/test_ur_realtime.cpp builds
# them, and UDP tip packets laid out as include/lapfov/robot/udp_bridge.hpp documents; the HDF5
# seeds again in the objects form of the *_h5_objects targets (fuzz/h5_objects_encode).
#   fuzz/make_seeds.sh            (BUILD_DIR=build: a LibTorch build with the data tools)
# The HDF5 seeds are the smallest files these writers make (HDF5's own structure is most of it).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=$(realpath "${BUILD_DIR:-build}/bin")
ENCODE=$(realpath "${BUILD_DIR:-build}/fuzz/h5_objects_encode")
OUT=fuzz/corpus
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$OUT"/{sequence_h5,heatmap_h5,pose_csv,calibration_yaml,config_yaml,model_card,ur_state,udp_packet}

# The file blocks of docs/formats.md (<!-- file: NAME --> then a fenced block).
doc_file() {
  awk -v name="$1" '$0 == "<!-- file: " name " -->" {f = 1; next}
    f && /^```/ {if (g) exit; g = 1; next} g {print}' docs/formats.md
}
doc_file poses.csv > "$OUT/pose_csv/quaternion.csv"
doc_file calib.yaml > "$OUT/calibration_yaml/calib.yaml"

python3 - "$OUT" <<'PY'
import struct, sys, zlib
out = sys.argv[1]
# Pose CSV: the docs' rows as 4x4 matrices, with and without header and time.
rows = [(0.000, 0.400), (0.033, 0.401), (0.067, 0.402)]
def mat(x): return [1, 0, 0, x, 0, 1, 0, 0, 0, 0, 1, 0.3, 0, 0, 0, 1]
hdr = ["t"] + [f"T_base_ee_{r}{c}" for r in range(4) for c in range(4)]
with open(f"{out}/pose_csv/matrix_header.csv", "w") as f:
    f.write(",".join(hdr) + "\n")
    for t, x in rows: f.write(",".join(str(v) for v in [t] + mat(x)) + "\n")
with open(f"{out}/pose_csv/matrix_no_time.csv", "w") as f:
    f.write("# 16 values a row: t = row / 30\n")
    for t, x in rows: f.write(",".join(str(v) for v in mat(x)) + "\n")
# Calibration: OpenCV's {rows, cols, data} form, camera only (calibrate_camera's output).
with open(f"{out}/calibration_yaml/opencv_camera_only.yaml", "w") as f:
    f.write("K: {rows: 3, cols: 3, data: [300.0, 0.0, 160.0, 0.0, 300.0, 128.0, 0.0, 0.0, 1.0]}\n"
            "dist: [-0.12, 0.03]\nimage_size: [320, 256]\n"
            "residuals:\n  camera: {rms_px: 0.2, views: 12}\n")
# UR state messages (tests/robot/test_ur_realtime.cpp's make_message).
def be_f64(v): return struct.pack(">d", v)
for length in (1060, 1108, 1116):
    m = bytearray(length)
    for off in range(4, length - 7, 8): m[off:off + 8] = be_f64(1000.0 + off)
    m[0:4] = struct.pack(">I", length)
    m[4:12] = be_f64(123.456)
    q = (0.1, -1.3, 1.6, -1.9, -1.57, 0.2)
    for i in range(6):
        m[252 + 8 * i:260 + 8 * i] = be_f64(q[i])
        m[300 + 8 * i:308 + 8 * i] = be_f64(0.01 * (i + 1))
        m[444 + 8 * i:452 + 8 * i] = be_f64(0.1 * (i + 1))
    m[756:764] = be_f64(7); m[812:820] = be_f64(1); m[940:948] = be_f64(0.75)
    m[1052:1060] = be_f64(2.0)
    open(f"{out}/ur_state/state_{length}.bin", "wb").write(bytes(m))
# UDP tip packets (udp_bridge.hpp: '<4sHHIdddddddII', CRC-32 of bytes 0..71).
def tip(seq, vals, status):
    body = struct.pack("<4sHHIdddddddI", b"LFTP", 1, 76, seq, *vals, status)
    return body + struct.pack("<I", zlib.crc32(body) & 0xffffffff)
open(f"{out}/udp_packet/tip_target.bin", "wb").write(
    tip(41, (12.5, 160.0, 128.0, 0.09, 150.0, 120.0, 0.1), 0b01111))
open(f"{out}/udp_packet/no_tip.bin", "wb").write(tip(42, (12.533, 0, 0, 0, 0, 0, 0), 0))
PY

cp configs/deploy_udp.yaml configs/servo_sim.yaml configs/seg_cpu.yaml "$OUT/config_yaml/"
cat > "$OUT/config_yaml/every_kind.yaml" <<'YAML'
# the fuzz app's options (fuzz/fuzz_config_yaml.cpp): numbers, text, flag, list, paths, subcommand
epochs: 5
learning_rate: 0.0005
out: runs/x
model: ../weights/seg_phantom.pt
partial: true
limits: [0.05, 0.4]
inputs: [a.h5, b.h5]
train: {batch: 4}
YAML
cp weights/seg_phantom.json weights/robodepth_phantom.json "$OUT/model_card/"

# HDF5: sequences (import_sequence, synth_phantom) and heatmaps (build_heatmap).
mkdir -p "$TMP/frames"
for i in 0 1 2; do
  convert "../shared/data/real/cholecseg8k_video01/images/video01_00000$i.png" ppm:- \
    > "$TMP/f$i.ppm"
  python3 - "$TMP/f$i.ppm" "$TMP/frames/f$i.png" <<'PY'
import struct, sys, zlib
data = open(sys.argv[1], "rb").read()
fields, i = [], 0
while len(fields) < 4:  # P6 header: magic, width, height, maxval
    while data[i:i + 1].isspace(): i += 1
    j = i
    while not data[j:j + 1].isspace(): j += 1
    fields.append(data[i:j]); i = j
w, h, px, n = int(fields[1]), int(fields[2]), data[i + 1:], 8
raw = b"".join(b"\0" + b"".join(px[3 * ((y * h // n + h // 16) * w + x * w // n + w // 16):][:3]
                                for x in range(n)) for y in range(n))
chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
open(sys.argv[2], "wb").write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", n, n, 8, 2, 0, 0, 0))
                              + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
PY
done
grep -v '^image_size' "$OUT/calibration_yaml/calib.yaml" > "$TMP/calib.yaml"
"$BIN/import_sequence" --images "$TMP/frames" --poses "$OUT/pose_csv/quaternion.csv" \
  --calib "$TMP/calib.yaml" --out "$OUT/sequence_h5/real_8x8.h5" >/dev/null
"$BIN/synth_phantom" sequences --out "$TMP/synth.h5" --num-sequences 1 --frames 2 --width 32 \
  --height 32 >/dev/null
cp "$TMP/synth.h5" "$OUT/sequence_h5/synth_32x32_labels.h5"
# Run from $TMP: a heatmap records its sources as given, and a seed keeps no machine path.
REPO=$PWD
(cd "$TMP" && "$BIN/build_heatmap" --seg-model "$REPO/weights/seg_phantom.pt" \
  --inputs synth.h5 --out hm.h5 --size 16x16 --bins 8 >/dev/null)
(cd "$TMP" && "$BIN/build_heatmap" --seg-model "$REPO/weights/seg_phantom.pt" \
  --inputs synth.h5 --out hm_partial.h5 --partial --bins 8 >/dev/null)
cp "$TMP/hm.h5" "$OUT/heatmap_h5/heatmap_16x16.h5"
cp "$TMP/hm_partial.h5" "$OUT/heatmap_h5/partial.h5"
# The same files in the objects form of the *_h5_objects targets (fuzz/h5_objects.hpp).
for kind in sequence_h5 heatmap_h5; do
  mkdir -p "$OUT/${kind}_objects"
  for f in "$OUT/$kind"/*.h5; do
    "$ENCODE" "$f" "$OUT/${kind}_objects/$(basename "$f" .h5).bin" >/dev/null
  done
done
du -ab "$OUT" | sort -k2
