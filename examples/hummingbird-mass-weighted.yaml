# expect: pass
# The corrected tier-3 split of erratum P3-5: the load-position feedback is shared between A and B
# in proportion to m_L and m_Q, so both axes behave like (m_Q + m_L) e'' = -k_p^x e - k_d^x e'
# (the printed law puts all of it in A and the horizontal loop acts on the load mass alone). The
# position gains can then be 15x stiffer than in hummingbird-certified.yaml for the same phase
# margins, and the certified region of attraction is 8x larger (8 mm, 8 mm/s, 8 mrad).
name: hummingbird-mass-weighted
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
  load_position: {kp: 0.3, kd: 0.6}      # k_p^x, k_d^x, eq. (37)
controller: {split: mass_weighted}
reference: {kind: hover}
requirements:
  phase_margin_deg: 45
  gain_margin_db: 6
  tier_separation: 3
  decay_rate: 0.05
  region:
    load_position: 0.008  # [m]
    load_velocity: 0.008  # [m/s]
    load_angle: 0.008     # [rad]
    quad_angle: 0.008     # [rad]
simulation: {samples: 2000, horizon: 20.0, seed: 0}
