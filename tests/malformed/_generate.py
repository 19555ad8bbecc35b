"""Writes the malformed gains files of tests/malformed (run once; the files are committed)."""
from pathlib import Path

HERE = Path(__file__).resolve().parent
BASE = """name: base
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
"""
cases = {}
cases["duplicate-key-vehicle"] = BASE.replace("  load_mass: 0.09\n", "  load_mass: 0.09\n  load_mass: 0.9\n")
cases["duplicate-key-flow"] = BASE.replace("{kp: 4.0, kd: 0.8}", "{kp: 4.0, kd: 0.8, kp: 40.0}")
cases["duplicate-key-top"] = BASE + "gains:\n  quad_attitude: {kp: 1, kd: 1}\n"
cases["duplicate-key-quoted"] = BASE.replace("  cable_length: 1.0\n", "  cable_length: 1.0\n  \"cable_length\": 2.0\n")
bomb = ["synthesis:", "  a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
prev = "a"
for k in "bcdefghij":
    bomb.append(f"  {k}: &{k} [{', '.join(['*' + prev] * 10)}]")
    prev = k
cases["alias-bomb"] = "\n".join(bomb) + "\n" + BASE.replace("{kp: 4.0, kd: 0.8}", "{kp: *j, kd: 0.8}")
cases["alias-recursive"] = BASE + "synthesis: &loop {bounds: *loop}\n"
cases["alias-deep-chain"] = (BASE + "synthesis:\n"
                             + "".join(f"  a{i}: &a{i} {{x: {'*a' + str(i - 1) if i else 1}}}\n" for i in range(60)))
cases["int-5000-digits"] = BASE.replace("kp: 0.02", "kp: " + "9" * 5000)
cases["int-400-digits"] = BASE.replace("quad_mass: 0.5", "quad_mass: 1" + "0" * 399)
cases["cannot-hover"] = BASE.replace("load_mass: 0.09", "load_mass: 50")
cases["thrust-min-above-hover"] = BASE.replace("  thrust_max: 15.0\n", "  thrust_max: 15.0\n  thrust_min: 7.0\n")
cases["thrust-min-zero"] = BASE.replace("  thrust_max: 15.0\n", "  thrust_max: 15.0\n  thrust_min: 0\n")
cases["thrust-min-above-max"] = BASE.replace("  thrust_max: 15.0\n", "  thrust_max: 5.0\n  thrust_min: 6.0\n")
cases["alpha-min-above-alpha"] = BASE + "certificate: {alpha_min: 40.0}\n"
cases["alpha-below-hover"] = BASE.replace("  thrust_max: 15.0\n", "") + "certificate: {alpha: 5.0}\n"
cases["beta-above-one"] = BASE + "certificate: {beta: 1.5}\n"
cases["reference-above-thrust-max"] = BASE + "reference: {kind: sinusoid, amplitude: [0.0, 0.5], frequency_hz: 0.9}\n"
cases["top-level-list"] = "- vehicle\n- gains\n"
cases["top-level-scalar"] = "just some words\n"
cases["empty"] = "# nothing but a comment\n"
cases["nan-gain"] = BASE.replace("kd: 84.0", "kd: .nan")
cases["inf-mass"] = BASE.replace("quad_mass: 0.5", "quad_mass: .inf")
cases["bool-number"] = BASE.replace("kp: 3600.0", "kp: yes")
cases["tab-indent"] = BASE.replace("  quad_mass: 0.5", "\tquad_mass: 0.5")
cases["deep-nesting"] = BASE + "synthesis: " + "[" * 10000 + "]" * 10000 + "\n"
cases["huge-samples"] = BASE + "simulation: {samples: 1000000000}\n"
cases["negative-horizon"] = BASE + "simulation: {horizon: -20.0}\n"
cases["dt-above-horizon"] = BASE + "simulation: {horizon: 0.001, dt: 0.01}\n"
cases["too-many-steps"] = BASE + "simulation: {horizon: 1.0e9}\n"
cases["multi-document"] = BASE + "---\n" + BASE
cases["non-string-key"] = BASE + "1: one\n"
cases["string-gain"] = BASE.replace("kd: 0.8", "kd: fast")
cases["unknown-key"] = BASE.replace("load_attitude:", "load_atitude:")
cases["nul-byte"] = BASE.replace("kd: 0.12", "kd: 0.12\x00")
cases["bad-yaml"] = BASE.replace("{kp: 0.02, kd: 0.12}", "{kp: 0.02, kd: 0.12")
cases["reference-kind-list"] = BASE + "reference: {kind: [hover]}\n"
cases["reference-overflow"] = BASE + "reference: {kind: sinusoid, amplitude: [1.0e300, 1.0e300], frequency_hz: 1.0e300}\n"
cases["python-tag"] = BASE.replace("kp: 3600.0", "kp: !!python/object/apply:os.system [echo]")
cases["int-tag-on-word"] = BASE.replace("kp: 3600.0", "kp: !!int fast")
cases["name-too-long"] = BASE.replace("name: base", "name: " + "n" * 300)
cases["tiny-cable"] = BASE.replace("cable_length: 1.0", "cable_length: 1.0e-320")
for name, text in cases.items():
    (HERE / f"{name}.yaml").write_text(text, encoding="utf-8")
(HERE / "non-utf8.yaml").write_bytes(BASE.replace("name: base", "name: b\xe4se").encode("latin-1"))
import random
rnd = random.Random(0)
(HERE / "binary-junk.yaml").write_bytes(bytes(rnd.randrange(256) for _ in range(4096)))
