# the fuzz app's options (fuzz/fuzz_config_yaml.cpp): numbers, text, flag, list, paths, subcommand
epochs: 5
learning_rate: 0.0005
out: runs/x
model: ../weights/seg_phantom.pt
partial: true
limits: [0.05, 0.4]
inputs: [a.h5, b.h5]
train: {batch: 4}
