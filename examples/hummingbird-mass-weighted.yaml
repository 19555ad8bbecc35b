# expect: pass
# The corrected tier-3 split of erratum P3-5: the load-position feedback is shared between A and B
# in proportion to m_L and m_Q, so both axes behave like (m_Q + m_L) e'' = -k_p^x e - k_d^x e'
# (the printed law puts all of it in A and the horizontal loop acts on the load mass alone). The
# position loop can then be stiff enough for the default offset gate (k_p^x 0.9136 N/m: 9.7 cm for
# a 10 % heavier load) with a 71 rad/s attitude loop, every phase margin held, and a region of
# attraction certified for 4 mm, 4 mm/s, 4 mrad (gains from `slung-verify synth`, k_p^x bounded to
# [0.9, 9] N/m, from the previous k_p^x 0.3 set, whose 0.29 m offset fails the gate).
name: hummingbird-mass-weighted
vehicle:
  quad_mass: 0.5          # m_Q [kg]
  load_mass: 0.09         # m_L [kg]
  cable_length: 1.0       # l [m]
  quad_inertia: 0.0023    # J_Q [kg m^2] (planar)
  gravity: 9.81
  thrust_max: 15.0        # [N]
gains:
  quad_attitude: {kp: 5003.0, kd: 68.85} # k_p^Q, k_d^Q, eq. (25)
  load_attitude: {kp: 6.228, kd: 0.7958} # k_p^L, k_d^L, eq. (29)
  load_position: {kp: 0.9136, kd: 1.002} # k_p^x, k_d^x, eq. (37)
controller: {split: mass_weighted}
reference: {kind: hover}
requirements:
  phase_margin_deg: 45
  gain_margin_db: 6
  tier_separation: 3
  decay_rate: 0.05
  region:                # what both modes prove; full mode's shell reach: the note at the end
    load_position: 0.005  # [m]
    load_velocity: 0.005  # [m/s]
    load_angle: 0.005     # [rad]
    quad_angle: 0.005     # [rad]
simulation: {samples: 2000, horizon: 20.0, seed: 0}
# Region (issue 11): 5 mm, which --quick's LDI certificate covers (5.5 mm); full mode's shell
# certificate grows a set beyond that only when the region asks for more.
