# servo_sim with a perception-like measurement: 30 Hz camera, 50 ms latency, 5% lost frames,
# 1.5 px tip noise and 10% depth noise at 0.1 m (RoboDepth's AbsRel is ~10%, paper Table II).
camera_rate: 30.0
delay: 0.05
dropout: 0.05
noise_px: 1.5
noise_depth: 0.01
