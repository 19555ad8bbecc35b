# expect: pass
# Hummingbird-like vehicle (paper Sec. V: 1 m cable, 90 g load) with gains tuned for verification:
# a 69 rad/s attitude loop (its rate term acts on the measured rate, so its command response is
# slower than a PD on the error), time-scale separation of at least 3 between tiers, phase margins
# of at least 45 deg on every loop, the default offset gate held (k_p^x 0.9671 N/m: 9.1 cm for a
# 10 % heavier load), and a region of attraction certified for the (small) required region below.
# The tier-3 split is the corrected one of erratum P3-5: with the printed split the horizontal loop
# acts on the load mass alone, and no k_p^x >= 0.88 N/m found keeps the margins and separations
# with an attitude loop below ~300 rad/s, nor gets a region certificate (`slung-verify synth`,
# issue #12); the soft printed-split set that passed before the offset gate is fail-mass-error.yaml.
name: hummingbird-certified
vehicle:
  quad_mass: 0.5          # m_Q [kg]
  load_mass: 0.09         # m_L [kg]
  cable_length: 1.0       # l [m]
  quad_inertia: 0.0023    # J_Q [kg m^2] (planar)
  gravity: 9.81
  thrust_max: 15.0        # [N]
gains:
  quad_attitude: {kp: 4801.0, kd: 72.74} # k_p^Q, k_d^Q, eq. (25)
  load_attitude: {kp: 10.95, kd: 1.423} # k_p^L, k_d^L, eq. (29)
  load_position: {kp: 0.9671, kd: 1.052} # k_p^x, k_d^x, eq. (37)
controller: {split: mass_weighted}       # erratum P3-5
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
