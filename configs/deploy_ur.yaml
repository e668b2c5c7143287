# deploy against a UR controller (URSim or a real arm) through its real-time interface (port 30003),
# with the camera rendered from the arm's actual pose (the phantom is placed in front of it).
# Set the TCP to zero on the pendant (speedl then moves the flange), start with the scope in its
# trocar, and keep a hand on the e-stop. See docs/deploy.md.
source: sim
backend: urscript
ur_host: 192.168.56.101   # URSim default host-only address; change for your robot
ur_port: 30003
speedl_time: 0.1          # [s] host-silence watchdog of each speedl
rate: 125                 # 500 on e-series
perception: models
motion: static
duration: 60.0
max_linear_speed: 0.03
max_angular_speed: 0.2
stale_after: 0.5
