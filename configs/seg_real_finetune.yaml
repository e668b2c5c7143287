# Real-data path: fine-tune the phantom model on CholecSeg8k video01 frames.
# Use with --data ../shared/data/real/cholecseg8k_video01 --holdout-last 5: frames 0-14 train,
# 15-19 are held out. Their masks cover whole instruments (not just the tip), so this also
# re-targets the network. The held-out frames are the test frames, so they must not select the
# model: keep_best is off and the last epoch is exported.
# Architecture comes from the init model's card.
init_model: ../weights/seg_phantom.pt   # relative to this file
input_height: 192
input_width: 320
epochs: 30
batch_size: 2
lr: 0.001
beta1: 0.9
beta2: 0.999
w_ce: 0.1
w_lovasz: 0.1
w_gdl: 0.8
seed: 1
device: cpu
threads: 1
checkpoint_every: 4
keep_best: false
aug_hflip: 0.5
aug_vflip: 0.5
aug_rotate_deg: 15
