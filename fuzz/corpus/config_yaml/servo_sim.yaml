# servo_sim defaults (SI units). Flags override these: servo_sim --config configs/servo_sim.yaml --motion relocate
motion: spiral            # static | relocate | spiral
orientation: mrc          # none | ivp | mrc
jacobian: full            # full (exact image Jacobian of the RCM motion) | paper (translation columns only)
rate: 125                 # control rate [Hz]: 125 or 500
# Paper gains (§III-A). v_z in the 4-dof task space is in mm/s (insertion_unit 1e-3 m), see
# docs/control_derivation.md §6; configs/servo_sim_paper_si.yaml is the literal SI reading.
ks: [0.003, 1.0, 1.0, 1.0]
kr: [0.5, 0.5]
k_theta: 1.0
k_d: 0.1
insertion_unit: 0.001
# scene
trocar: [0.40, 0.0, 0.16]  # [m] in base
view_tilt_deg: 25.0
insertion: 0.05            # lens past the trocar [m]
scope_length: 0.30         # flange -> lens [m]
image_width: 640
image_height: 480
hfov_deg: 70.0
target_depth: 0.10         # [m]
depth_lo: 0.08
depth_hi: 0.12
# measurement (ideal by default)
camera_rate: 0.0           # [Hz], 0 = every control tick
noise_px: 0.0
noise_depth: 0.0
delay: 0.0
dropout: 0.0
# motion scripts
spiral_radius: 0.08
spiral_turns: 2.0
spiral_hold: 5.0
relocate_period: 15.0
relocate_step: 0.035
# safety (SPEC §9)
max_linear_speed: 0.05
max_angular_speed: 0.35
max_linear_accel: 0.25
max_angular_accel: 1.75
max_rcm_error: 0.003
stale_after: 0.2
