# Optimal view generator (planning::ViewGeneratorOptions / TargetDepthOptions), read by deploy.
# Reward (paper Eq. r, SPEC §1): r = w1 * DM + w2 * ||p - p_t|| / diag, w2 <= 0 (a moving cost).
heatmap: weights/heatmap_video3.h5   # lapfov.heatmap/1 file (build_heatmap output)
w1: 1.0                  # weight of the heatmap term (DM max 1)
w2: -1.0                 # reward lost per image diagonal moved; must be <= 0
normalise_distance: true # divide the distance by the image diagonal (else w2 is per pixel)
quantile: 0.95           # candidates: r > Q_quantile(r)
region_quantile: 0.95    # preferred region (criterion 1): DM >= Q_region_quantile(DM)
hysteresis_diag: 0.03    # a held tip must leave the region by this much [fraction of diagonal]
arrive_diag: 0.02        # within this of the target the tip has arrived: hold [fraction of diagonal]
min_depth_m: 0.08        # target depth interval [m] (paper [8,12], cm; SPEC §1)
max_depth_m: 0.12
