# Tip segmentation, CPU profile, second phase: continue on crops from the configs/seg_cpu.yaml
# model with the learning rate lowered to 3e-4 for 5 more epochs (a step decay; Adam restarts). Use
# with --init-model <seg_cpu.yaml run>/model.pt. scripts/train_seg_phantom.sh runs all three phases
# (then configs/seg_cpu_fullframe.yaml).
input_height: 256
input_width: 320
epochs: 5
batch_size: 2
lr: 0.0003
beta1: 0.9
beta2: 0.999
w_ce: 0.1
w_lovasz: 0.1
w_gdl: 0.8
seed: 2
device: cpu
threads: 1
checkpoint_every: 50
aug_hflip: 0.5
aug_vflip: 0.5
aug_rotate_deg: 15
crop_height: 128
crop_width: 160
crop_tip_p: 0.6
