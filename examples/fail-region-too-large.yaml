# expect: fail
# The gains of fail-mass-error.yaml (the old certified set) with a softer load-position loop (k_p^x 0.007 instead
# of 0.02): every linear check still passes and the simulated runs converge, but the required region
# (6 cm, 6 cm/s, 60 mrad) is larger than what the region-of-attraction certificate covers for
# these gains: roa.contains_region fails. The LDI certificate covers about 1.8 mm; the shell
# certificate of full mode reached 0.25 x the 0.1 box (2.5 cm) in its default 180 s budget
# (measured on 2 shared cores), well short of the 6 cm asked for. (`slung-verify synth` scores
# with the LDI certificate, capped at millimetres, so it cannot fix this file.)
name: fail-region-too-large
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
  load_position: {kp: 0.007, kd: 0.12}    # k_p^x, k_d^x, eq. (37)
reference: {kind: hover}
requirements:
  phase_margin_deg: 45
  gain_margin_db: 6
  tier_separation: 3
  decay_rate: 0.05
  region:
    load_position: 0.06     # [m]
    load_velocity: 0.06     # [m/s]
    load_angle: 0.06        # [rad]
    quad_angle: 0.06        # [rad]
  # loosened from the default {load_fraction: 0.1, max_offset: 0.1}: this example isolates another
  # failure (the printed split's soft k_p^x leaves metres of offset; fail-mass-error.yaml gates it)
  mass_error: {load_fraction: 0.1, max_offset: 20.0}  # [-], [m]
simulation: {samples: 2000, horizon: 20.0, seed: 0}
