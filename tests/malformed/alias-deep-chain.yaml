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
synthesis:
  a0: &a0 {x: 1}
  a1: &a1 {x: *a0}
  a2: &a2 {x: *a1}
  a3: &a3 {x: *a2}
  a4: &a4 {x: *a3}
  a5: &a5 {x: *a4}
  a6: &a6 {x: *a5}
  a7: &a7 {x: *a6}
  a8: &a8 {x: *a7}
  a9: &a9 {x: *a8}
  a10: &a10 {x: *a9}
  a11: &a11 {x: *a10}
  a12: &a12 {x: *a11}
  a13: &a13 {x: *a12}
  a14: &a14 {x: *a13}
  a15: &a15 {x: *a14}
  a16: &a16 {x: *a15}
  a17: &a17 {x: *a16}
  a18: &a18 {x: *a17}
  a19: &a19 {x: *a18}
  a20: &a20 {x: *a19}
  a21: &a21 {x: *a20}
  a22: &a22 {x: *a21}
  a23: &a23 {x: *a22}
  a24: &a24 {x: *a23}
  a25: &a25 {x: *a24}
  a26: &a26 {x: *a25}
  a27: &a27 {x: *a26}
  a28: &a28 {x: *a27}
  a29: &a29 {x: *a28}
  a30: &a30 {x: *a29}
  a31: &a31 {x: *a30}
  a32: &a32 {x: *a31}
  a33: &a33 {x: *a32}
  a34: &a34 {x: *a33}
  a35: &a35 {x: *a34}
  a36: &a36 {x: *a35}
  a37: &a37 {x: *a36}
  a38: &a38 {x: *a37}
  a39: &a39 {x: *a38}
  a40: &a40 {x: *a39}
  a41: &a41 {x: *a40}
  a42: &a42 {x: *a41}
  a43: &a43 {x: *a42}
  a44: &a44 {x: *a43}
  a45: &a45 {x: *a44}
  a46: &a46 {x: *a45}
  a47: &a47 {x: *a46}
  a48: &a48 {x: *a47}
  a49: &a49 {x: *a48}
  a50: &a50 {x: *a49}
  a51: &a51 {x: *a50}
  a52: &a52 {x: *a51}
  a53: &a53 {x: *a52}
  a54: &a54 {x: *a53}
  a55: &a55 {x: *a54}
  a56: &a56 {x: *a55}
  a57: &a57 {x: *a56}
  a58: &a58 {x: *a57}
  a59: &a59 {x: *a58}
