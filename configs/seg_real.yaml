# The shipped real-frame segmenter (weights/seg_real.pt, scripts/train_seg_real.sh): the phantom
# tip model fine-tuned on labelled real frames (whole-instrument masks), with rendered phantom
# instruments (synth_phantom segmentation --mask tool) pasted onto half of the training images.
# Of the measures tried on video01 frames 0-11 (docs/results/segmentation.md), this one carried
# over to another video (video3 IoU 58.5 against 25.1 without it; 60 epochs also keep the
# same-video held-out frames at 62.2 against 57.2). Give the rendered instruments with
# --paste-sources DIR: without it the training frames' own instruments are pasted, which is
# another recipe (41 on video3). The validation set only reports: keep_best is off, the last epoch is
# exported. Architecture comes from the init model's card.
init_model: ../weights/seg_phantom.pt   # relative to this file
input_height: 192
input_width: 320
epochs: 60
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
aug_paste_p: 0.5
