K: {rows: 3, cols: 3, data: [300.0, 0.0, 160.0, 0.0, 300.0, 128.0, 0.0, 0.0, 1.0]}
dist: [-0.12, 0.03]
image_size: [320, 256]
residuals:
  camera: {rms_px: 0.2, views: 12}
