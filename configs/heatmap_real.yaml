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
field_stop: 20        # entries measured from the scope's circular field stop, fitted on 20 frames
instruments: all      # every instrument's tip in every frame (two or three are usually in view)
min_edge_distance: 0.02  # an end within 2 % of the diagonal of the view's edge is where an
                         # instrument leaves the view (or a speck at the edge), not a tip
max_jump: 0.08        # 25 fps: 8% of the diagonal per frame is already a fast hand
reacquire_after: 3
min_area_frac: 2.0e-4 # specks below ~80 px at 854x480 are noise
max_area_frac: 0.25
max_bridge: 10
box: 0.08
threads: 1
