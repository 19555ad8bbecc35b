synthesis:
  a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]
  b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]
  c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]
  d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]
  e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]
  f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]
  g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]
  h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g, *g]
  i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h, *h]
  j: &j [*i, *i, *i, *i, *i, *i, *i, *i, *i, *i]
name: base
vehicle:
  quad_mass: 0.5
  load_mass: 0.09
  cable_length: 1.0
  quad_inertia: 0.0023
  thrust_max: 15.0
gains:
  quad_attitude: {kp: 3600.0, kd: 84.0}
  load_attitude: {kp: *j, kd: 0.8}
  load_position: {kp: 0.02, kd: 0.12}
