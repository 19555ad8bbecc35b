# expect: fail
# The issue tracker's example gains for the Hummingbird-like vehicle of the paper's Sec. V (1 m cable,
# 90 g load): stable, but the load-position loops have phase margins below 45 deg and the load
# attitude loop is not 3x faster than the position loop, so the gate fails.
# Region: it keeps the default 0.1 region (0.1 m, 0.1 m/s, 0.1 rad). The LDI certificate covers
# 0.007 x of it (0.7 mm); full mode's shell certificate reaches 0.05 x (5 mm: the LDI's P to 0.03 x,
# then a nested proof with a P of its own, 133,743 cells, search 155 s on 2 shared cores,
# 2026-12-18; its budget is work, so the same level on any machine), so roa.contains_region fails too.
name: hummingbird-nominal
vehicle:
  quad_mass: 0.5          # m_Q [kg]
  load_mass: 0.09         # m_L [kg]
  cable_length: 1.0       # l [m]
  quad_inertia: 0.0023    # J_Q [kg m^2] (planar)
  gravity: 9.81
  thrust_max: 15.0        # [N]
gains:
  quad_attitude: {kp: 900.0, kd: 60.0}   # k_p^Q, k_d^Q, eq. (25)
  load_attitude: {kp: 5.5, kd: 1.25}     # k_p^L, k_d^L, eq. (29)
  load_position: {kp: 0.36, kd: 0.33}    # k_p^x, k_d^x, eq. (37)
reference: {kind: hover}
