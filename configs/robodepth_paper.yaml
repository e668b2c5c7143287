# RoboDepth, paper profile (paper §II-A.2 / §III, SPEC §7): ResNet-18 widths at the phantom's full
# 320x256, Adam (0.9, 0.999), batch 12 pairs, 30 epochs over every hierarchical pair,
# alpha 0.85, mu 0.8, lambda 0.2 with the smoothness on metric depth as the paper writes it.
# Needs a GPU-class machine (about 10k pairs per epoch).
#   train_robodepth --config configs/robodepth_paper.yaml --data train.h5 --val val.h5 --out runs/robodepth_paper
width_mult: 1.0
input_height: 256
input_width: 320
min_depth: 0.01
max_depth: 1.0
init_depth: 0.1
epochs: 30
batch_size: 12
lr: 1.0e-4
lr_step_epochs: 15
lr_gamma: 0.1
max_pairs_per_epoch: 0
min_level: 0
max_level: -1
alpha: 0.85
mu: 0.8
lambda: 0.2
num_scales: 4
smoothness_on: depth
threads: 0
val_every: 1
val_max_frames: 200
