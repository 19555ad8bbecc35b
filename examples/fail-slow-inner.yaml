# expect: fail
# Inner loop too slow for the middle loop: the quadrotor-attitude loop (k_p^Q 400, k_d^Q 40, a
# 20 rad/s double pole) is not 3x faster than the load-attitude loop it serves, so the time-scale
# separation check fails (the cascade argument of Props. 1-2 needs the inner loop much faster).
name: fail-slow-inner
vehicle:
  quad_mass: 0.5          # m_Q [kg]
  load_mass: 0.09         # m_L [kg]
  cable_length: 1.0       # l [m]
  quad_inertia: 0.0023    # J_Q [kg m^2] (planar)
  gravity: 9.81
  thrust_max: 15.0        # [N]
gains:
  quad_attitude: {kp: 400.0, kd: 40.0}   # k_p^Q, k_d^Q, eq. (25)
  load_attitude: {kp: 4.0, kd: 0.8}      # k_p^L, k_d^L, eq. (29)
  load_position: {kp: 0.02, kd: 0.12}    # k_p^x, k_d^x, eq. (37)
reference: {kind: hover}
requirements:
  phase_margin_deg: 45
  gain_margin_db: 6
  tier_separation: 3
  decay_rate: 0.05
  region:
    load_position: 0.001  # [m]
    load_velocity: 0.001  # [m/s]
    load_angle: 0.001     # [rad]
    quad_angle: 0.001     # [rad]
  # loosened from the default {load_fraction: 0.1, max_offset: 0.1}: this example isolates another
  # failure (the printed split's soft k_p^x leaves metres of offset; fail-mass-error.yaml gates it)
  mass_error: {load_fraction: 0.1, max_offset: 20.0}  # [-], [m]
simulation: {samples: 2000, horizon: 20.0, seed: 0}
