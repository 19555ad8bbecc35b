# expect: pass
# Hummingbird-like vehicle (paper Sec. V: 1 m cable, 90 g load) with gains tuned for verification:
# a 60 rad/s attitude loop (its rate term acts on the measured rate, so its command response is
# slower than a PD on the error), time-scale separation of at least 3 between tiers, phase margins of at least 45 deg on every loop,
# and a region of attraction certified for the (small) required region below. The horizontal loop
# of the printed law acts on the load mass only (erratum P3-5), so k_d^x is sized for the vertical
# loop's damping (mass m_Q + m_L) and k_p^x kept low for the horizontal loop's phase margin.
name: hummingbird-certified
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
