name: base
vehicle:
  quad_mass: 0.5
  load_mass: 0.09
  cable_length: 1.0
  quad_inertia: 0.0023
  thrust_max: 15.0
gains:
  quad_attitude: {kp: 3600.0, kd: 84.0}
  load_attitude: {kp: 4.0, kd: 0.8}
  load_position: {kp: 0.02, kd: 0.12}
synthesis: &loop {bounds: *loop}
