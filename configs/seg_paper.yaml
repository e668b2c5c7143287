# Tip segmentation, paper profile (paper §III-A): full-width UNet11 (TernausNet-11 shape), Adam
# lr 1e-3, betas (0.9, 0.999), batch 2, 50 epochs. Meant for a GPU (--device cuda); no ImageNet
# weights are available offline, so the encoder trains from scratch.
width_mult: 1.0
input_height: 256
input_width: 320
epochs: 50
batch_size: 2
lr: 0.001
beta1: 0.9
beta2: 0.999
w_ce: 0.1
w_lovasz: 0.1
w_gdl: 0.8
seed: 1
device: cuda
checkpoint_every: 200
aug_hflip: 0.5
aug_vflip: 0.5
aug_rotate_deg: 15
