# The paper's gains read literally in SI: v_z of the 4-dof RCM twist in m/s inside the
# pseudo-inverses. Kept for comparison (docs/results/control.md): off-centre the minimum-norm
# J_fov^+ then puts most of the image task on insertion, which K_s = 3e-3 removes, so the image
# error converges several times slower, and the projected depth task is weakened as well.
ks: [0.003, 1.0, 1.0, 1.0]
kr: [0.5, 0.5]
k_theta: 1.0
k_d: 0.1
insertion_unit: 1.0
