# expect: pass
# Hummingbird-like vehicle (paper Sec. V: 1 m cable, 90 g load) with gains tuned for verification: a 71 rad/s
# attitude loop (rate term on the measured rate), tier separation >= 3, phase margins >= 45 deg, the default
# offset gate held (k_p^x 0.9136 N/m: 9.7 cm for a 10 % heavier load), and a region of attraction certified
# for the (small) required region below. The tier-3 split is the corrected one (erratum P3-5, at the end):
# with the printed split no k_p^x >= 0.88 N/m was found that keeps the margins with an attitude loop below
# ~300 rad/s and a certificate (synthesis, #12); the soft printed-split set of old is fail-mass-error.yaml.
name: hummingbird-certified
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
reference: {kind: hover}
requirements:
  phase_margin_deg: 45
  gain_margin_db: 6
  tier_separation: 3
  decay_rate: 0.05
  region:                # what both modes prove; full mode's shell reach: the note at the end
    load_position: 0.006  # [m]
    load_velocity: 0.006  # [m/s]
    load_angle: 0.006     # [rad]
    quad_angle: 0.006     # [rad]
simulation: {samples: 2000, horizon: 20.0, seed: 0}
controller: {split: mass_weighted}  # erratum P3-5
# Region (issue 11): 6 mm, 6 mm/s, 6 mrad, which --quick's LDI certificate covers (6.4 mm) as well as
# full mode's (6.6 mm). Full mode's shell certificate reaches further: 0.50 x the 0.1 box (5 cm) in
# its 180 s budget, with a nested proof (the LDI's P alone stops at 0.35 x; bench
# analysis/bench/bench_roa_shell.py, 2 shared cores, 2026-12-18), and a 2 cm region
# passes in full mode (shell level 9.27, 241,480 cells, search 62 s; the proof re-checks with
# --certificate in 5.6 CPU-s, 11.7 s wall at load 4.5) but not in --quick, so the region stays at
# what both prove.
