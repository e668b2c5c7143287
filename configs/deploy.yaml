# deploy, the README's main job (scripts/run_main.sh): closed loop on the simulator.
# SI units (m, rad, s); flags override these values. `deploy --help` lists every key
# (key = long flag without the dashes, '-' or '_'; docs/formats.md).
source: sim            # rendered phantom seen from the robot's current camera pose
backend: sim           # UR5 kinematics, scope through a fixed trocar
perception: models     # segmenter + RoboDepth (run_main.sh falls back to gt without weights)
seg_model: ../weights/seg_phantom.pt          # paths are relative to this file's folder
depth_model: ../weights/robodepth_phantom.pt
threads: 1       # one core for inference, one for rendering + control (2-core machine)
motion: relocate       # the tool jumps every relocate_period (static | relocate | spiral)
relocate_period: 8.0   # [s]
relocate_step: 0.02    # [m] on the phantom
duration: 24.0         # simulated seconds (3 relocations)
rate: 125              # control rate [Hz] (UR CB3); 500 for e-series
camera_rate: 15        # [Hz]
time_scale: 1.0        # simulated seconds per wall second
seed: 3
image_width: 320
image_height: 256
hfov_deg: 70.0
start_depth: 0.13      # [m]: the start view is too far and off-centre
target_depth: 0.10     # [m], band [depth_lo, depth_hi]
depth_lo: 0.08
depth_hi: 0.12
orientation: mrc
# paper gains (§III-A)
ks: [0.003, 1.0, 1.0, 1.0]
kr: [0.5, 0.5]
k_theta: 1.0
k_d: 0.1
# safety (SPEC §9 defaults; stale_after covers CPU perception latency of ~0.1-0.3 s)
max_linear_speed: 0.05
max_angular_speed: 0.35
max_linear_accel: 0.25
max_rcm_error: 0.003
stale_after: 0.5
