# expect: fail
# The gains that hummingbird-certified.yaml held before the offset gate (issue #12): every linear
# check passes and the region is certified, but the load-position loop is almost open (k_p^x 0.02
# N/m), so a 10 % heavier load (9 g) settles dm_L g / k_p^x = 4.41 m below the reference. The default
# requirements.mass_error ({load_fraction: 0.1, max_offset: 0.1}) fails it:
# linear.hover.mass_error_offset. Integral action on the load position would remove the offset; the
# paper's cascade has none, and with the printed split of (37)-(38) no k_p^x >= 0.88 N/m keeps the
# phase margins and separations without a quadrotor-attitude loop near 300 rad/s.
name: fail-mass-error
vehicle:
  quad_mass: 0.5          # m_Q [kg]
  load_mass: 0.09         # m_L [kg]
  cable_length: 1.0       # l [m]
  quad_inertia: 0.0023    # J_Q [kg m^2] (planar)
  gravity: 9.81
  thrust_max: 15.0        # [N]
gains:
  quad_attitude: {kp: 3600.0, kd: 84.0}  # k_p^Q, k_d^Q, eq. (25)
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
simulation: {samples: 2000, horizon: 20.0, seed: 0}
