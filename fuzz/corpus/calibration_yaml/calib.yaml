# camera intrinsics and hand-eye calibration of one laparoscope
K: [[300.0, 0.0, 160.0], [0.0, 300.0, 128.0], [0.0, 0.0, 1.0]]   # [px]
dist: [-0.12, 0.03, 0.0, 0.0, 0.0]     # OpenCV order k1 k2 p1 p2 [k3 ...]; optional
image_size: [320, 256]                 # [width, height] px K was calibrated at; optional
T_ee_cam: [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.30], [0, 0, 0, 1]]   # camera in flange [m]
residuals: {reprojection_rms_px: 0.21, hand_eye_rms_m: 0.0008}         # optional, not read
