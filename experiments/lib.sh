# Shared by the RoboDepth experiment scripts, sourced after they set BUILD (and D5 where they use
# val48): the tools' folder, the epoch-choice and recipe flags, and the steps several of them run.
# Run from the repository root, like the scripts.
BIN=$BUILD/bin
# Epochs chosen on 240 frames of val48 (5 from each of its 48 placements).
VAL48="--val ${D5:-runs/depth5}/phantom_val48.h5 --val-max-frames 240"
# p96_long's recipe: the 21-epoch CPU profile without the tool weight.
CFG_NO_TOOL="configs/robodepth_cpu.yaml --tool-weight 0"
SEG="--tip-seg-model weights/seg_phantom.pt --tool-seg-model weights/seg_tool_phantom.pt"

# train OUT_DIR FLAGS...: train_robodepth with the caller's $CFG and $VAL, log appended to
# OUT_DIR.log. Run two at a time (one torch thread each); rerunning resumes.
train() {
  /usr/bin/time -v "$BIN/train_robodepth" --config $CFG $VAL --out "$1" --resume "${@:2}" >> "$1.log" 2>&1
}

# table2_and_pools NAME MODEL RUN_DIR: the chosen model's Table II on test48 (both methods, GT and
# segmenter masks; D5's file), the 6-placement test file and test12 (runs/depth2), and the
# 66-placement pool of those two with RUN_DIR/test48_NAME (scored by the caller before).
table2_and_pools() {
  local name=$1 model=$2 run=$3 d5=${D5:-runs/depth5}
  "$BIN/eval_depth" --depth-model "$model" --data "$d5/phantom_test48.h5" --every 4 --out "$run/test48_${name}_both"
  "$BIN/eval_depth" --depth-model "$model" --data "$d5/phantom_test48.h5" --every 4 $SEG --out "$run/test48_${name}_segmasks"
  "$BIN/eval_depth" --depth-model "$model" --data runs/depth2/phantom_test.h5 --method net --out "$run/testfile_$name"
  "$BIN/eval_depth" --depth-model "$model" --data runs/depth2/phantom_test12.h5 --every 3 --method net --out "$run/test12_$name"
  python3 experiments/depth_pool.py "$run/testfile_$name/per_frame.csv" "$run/test12_$name/per_frame.csv" \
    "$run/test48_$name/per_frame.csv"
}
