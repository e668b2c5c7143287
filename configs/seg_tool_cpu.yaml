# Whole-instrument (shaft + tip) segmenter for the cylinder baseline's tool mask (the
# baseline fits the shaft's two contour lines from the tool mask's edges; on recorded video there
# is no ground-truth mask, so a segmenter supplies it). Same network and loss as the tip segmenter's
# CPU profile (configs/seg_cpu.yaml), one stage on 160x128 crops. Data:
#   synth_phantom segmentation --out DIR --seed 1 --mask tool
width_mult: 0.125
input_height: 256
input_width: 320
epochs: 8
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
crop_height: 128
crop_width: 160
crop_tip_p: 0.6
