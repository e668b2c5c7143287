# build_heatmap on real cholecystectomy video (e.g. ../shared/data/real/video3.mp4) with the
# segmenter fine-tuned on CholecSeg8k frames. Its training masks cover the whole instrument, so the
# tip is the far end of each instrument, walked along its mask from where it enters the view, not
# the centroid (which lies mid-shaft).
every: 1
bins: 256
bandwidth: 0
bandwidth_scale: 1.0
min_bandwidth: 0.02   # few frames per clip: keep the map smooth
tip_mode: distal
instruments: all      # every instrument's tip in every frame (two or three are usually in view)
max_jump: 0.08        # 25 fps: 8% of the diagonal per frame is already a fast hand
reacquire_after: 3
min_area_frac: 2.0e-4 # specks below ~80 px at 854x480 are noise
max_area_frac: 0.25
max_bridge: 10
box: 0.08
threads: 1
