# Tip segmentation, CPU profile, last phase: whole 320x256 frames (no crops) at lr 1e-4 for 2
# epochs, from the configs/seg_cpu_lowlr.yaml model (--init-model <seg_cpu_lowlr.yaml run>/model.pt). The crop-trained model's main
# error is calling the brightly lit shaft near the scope "tip"; whole frames give the context
# (the shaft runs to the image border) that 160x128 crops lack.
input_height: 256
input_width: 320
epochs: 2
batch_size: 2
lr: 0.0001
beta1: 0.9
beta2: 0.999
w_ce: 0.1
w_lovasz: 0.1
w_gdl: 0.8
seed: 3
device: cpu
threads: 1
checkpoint_every: 50
aug_hflip: 0.5
aug_vflip: 0.5
aug_rotate_deg: 15
