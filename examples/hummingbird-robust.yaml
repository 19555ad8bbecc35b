# expect: pass
# Robust to a load-mass error: the steady load offset that a 10 % heavier load causes,
# dm_L g / k_p^x (no integral action), must stay below 10 cm (requirements.mass_error). The
# certified examples had soft position loops before this became the default gate (k_p^x 0.02-0.3
# N/m: offsets of 4.4 m and 0.29 m); these gains were synthesised (`slung-verify synth`, from hummingbird-mass-weighted.yaml with
# k_p^x bounded to [0.9, 9] N/m) to pass every check with it: offset 9.1 cm, every linear margin
# held, and a region of attraction certified for the (small) required region below.
name: hummingbird-robust
vehicle:
  quad_mass: 0.5          # m_Q [kg]
  load_mass: 0.09         # m_L [kg]
  cable_length: 1.0       # l [m]
  quad_inertia: 0.0023    # J_Q [kg m^2] (planar)
  gravity: 9.81
  thrust_max: 15.0        # [N]
gains:
  quad_attitude: {kp: 4801.0, kd: 72.74}  # k_p^Q, k_d^Q, eq. (25)
  load_attitude: {kp: 10.95, kd: 1.423}   # k_p^L, k_d^L, eq. (29)
  load_position: {kp: 0.9671, kd: 1.052}  # k_p^x, k_d^x, eq. (37)
controller: {split: mass_weighted}        # erratum P3-5
reference: {kind: hover}
requirements:
  phase_margin_deg: 45
  gain_margin_db: 6
  tier_separation: 3
  decay_rate: 0.05
  region:                # what both modes prove; full mode's shell reach: the note at the end
    load_position: 0.0025  # [m]
    load_velocity: 0.0025  # [m/s]
    load_angle: 0.0025     # [rad]
    quad_angle: 0.0025     # [rad]
  mass_error: {load_fraction: 0.1, max_offset: 0.1}  # [-], [m]
simulation: {samples: 2000, horizon: 20.0, seed: 0}
# Region (issue 11): 2.5 mm (--quick's LDI certificate covers 2.8 mm, full mode's 3.9 mm; the shell
# certificate of full mode reaches 0.30 x the 0.1 box, 3 cm, within 180 s on 2 shared cores, with a
# nested proof (0.20 x with the LDI's P alone; bench analysis/bench/bench_roa_shell.py, 2026-12-18),
# which --quick cannot prove).
