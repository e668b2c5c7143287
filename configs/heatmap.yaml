# build_heatmap defaults (flags override; keys are the long flags with underscores).
#   build_heatmap --config configs/heatmap.yaml --model weights/seg_real.pt --inputs ... --out heatmap.h5
every: 1              # use every N-th frame
bins: 256             # tip histogram bins per axis over normalised image coordinates (merge basis)
bandwidth: 0          # KDE kernel std [fraction of width/height]; 0 = normal-reference rule per axis
bandwidth_scale: 1.0
min_bandwidth: 0.01
tip_mode: largest     # largest | whole | distal (whole-instrument masks)
max_jump: 0.1         # [fraction of the image diagonal per frame]; 0 = off
reacquire_after: 3
min_area_frac: 1.0e-5
max_area_frac: 0.2
max_bridge: 10        # frames the CSRT tracker may bridge; 0 = no tracker
box: 0.08             # tracker box side [fraction of the diagonal]
threads: 1
