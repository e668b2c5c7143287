# RoboDepth, CPU profile: what trains here (2 shared cores, 1 torch thread) in 75-90 minutes.
# Same loss and sampler as the paper profile; a quarter-width encoder/decoder at 160x128, fewer
# pairs per epoch (random subsets of S, all levels), lr 3e-4 divided by 3 every 7 epochs (21
# epochs, 4200 steps); the epoch with the lowest validation tip AbsRel is exported. The instrument
# is weighted in Eq. (4): pixels within tool_dilate_px of its mask count 1 + tool_weight times
# (needs /tool_mask in the training files; import_sequence --tool-seg-model writes it). This
# profile on 192 placements gave the shipped weights/robodepth_phantom.pt (docs/results/depth.md);
# W = 12 beat W = 4 on 96 placements (7.31 against 7.46 % on 144 selection placements). The
# experiment scripts that reproduce older models pin their recipe (--epochs 9 --lr-step-epochs 3,
# --tool-weight 0 or 4; experiments/README.md).
#   train_robodepth --config configs/robodepth_cpu.yaml --data train.h5 --val val.h5 --out runs/robodepth_cpu
width_mult: 0.25
input_height: 128
input_width: 160
min_depth: 0.01
max_depth: 1.0
init_depth: 0.1
epochs: 21
batch_size: 4
lr: 3.0e-4
lr_step_epochs: 7
lr_gamma: 0.3333333
max_pairs_per_epoch: 800
min_level: 0
max_level: -1
alpha: 0.85
mu: 0.8
lambda: 0.2
num_scales: 4
smoothness_on: depth
tool_weight: 12
tool_dilate_px: 2
threads: 1
val_every: 1
val_max_frames: 120
keep_best: true
