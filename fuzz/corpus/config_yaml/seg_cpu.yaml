# Tip segmentation, CPU profile: trains on a 2-core machine in well under an hour. The
# first of three phases (then configs/seg_cpu_lowlr.yaml and configs/seg_cpu_fullframe.yaml, as
# scripts/train_seg_phantom.sh runs them).
# UNet11 at 1/8 width (8..64 encoder channels, 4 decoder filters), no
# BatchNorm, full phantom resolution (thin jaws vanish at half resolution). One torch thread:
# on a shared 2-core machine two threads were 2-10x slower than one (OpenMP oversubscription).
width_mult: 0.125
input_height: 256
input_width: 320
epochs: 15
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
checkpoint_every: 50
aug_hflip: 0.5
aug_vflip: 0.5
aug_rotate_deg: 15
# Train on 160x128 windows of the 320x256 frame (60% placed on the tip): a step costs a quarter
# of a whole frame; evaluation and deployment run on whole frames (fully convolutional).
crop_height: 128
crop_width: 160
crop_tip_p: 0.6
