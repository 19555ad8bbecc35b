"""Hostile and odd gains files: each is an input error (exit 2) with one line naming the file,
the line and the key; fast and small (the bars of issue 10: < 2 s, < 200 MB, no traceback).

``tests/malformed/*.yaml`` are the cases (written by ``tests/malformed/_generate.py``);
``tests/malformed/expected.tsv`` holds the exact line each must give. Cases that need a big
file (the size limit) are made here in ``tmp_path``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from slung_ctrl import config
from slung_ctrl.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "tests" / "malformed"
EXAMPLE = ROOT / "examples" / "hummingbird-certified.yaml"
TIME_BUDGET_S = 2.0           # CPU time of one `slung-verify BAD.yaml` (interpreter start included)
HANG_GUARD_S = 5 * TIME_BUDGET_S  # wall time: CPU time does not see a wait, this does (load-tolerant)
MEMORY_BUDGET_KB = 200 * 1024  # peak resident set of that process [KiB, as ru_maxrss on Linux]


def _expected() -> dict[str, str]:
    out = {}
    for line in (CASES / "expected.tsv").read_text(encoding="utf-8").splitlines():
        if line and not line.startswith("#"):
            name, msg = line.split("\t", 1)
            out[name] = msg
    return out


EXPECTED = _expected()


def test_every_case_has_an_expected_line():
    assert sorted(EXPECTED) == sorted(p.name for p in CASES.glob("*.yaml"))
    assert len(EXPECTED) >= 30


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_malformed_case_gives_its_line(name):
    path = CASES / name
    with pytest.raises(ConfigError) as exc:
        config.load(path)
    msg = str(exc.value)
    want = EXPECTED[name].replace("{file}", str(path))
    if config._CParser is None and "not valid YAML" in want:   # pure-Python PyYAML words its errors differently
        want = want.split("not valid YAML")[0]
        assert msg.startswith(want + "not valid YAML"), msg
    else:
        assert msg == want
    assert "\n" not in msg and msg.startswith(f"{path}")


def _base():
    return EXAMPLE.read_text()


# documents of about 1 MiB (just under the limit) that a pure-Python parser needs seconds for
BIG = {
    "many keys": (lambda n: "synthesis:\n" + "".join(f"  k{i}: {i}\n" for i in range(n // 8)),
                  "more than 10000 YAML nodes"),
    "long flow list": (lambda n: "synthesis: [" + "1," * (n // 2 - 10) + "1]\n", "more than 10000 YAML nodes"),
    "many anchors": (lambda n: "synthesis:\n" + "".join(f"  k{i}: &a{i} 1\n" for i in range(n // 14)),
                     "more than 10000 YAML nodes"),
    "one long comment": (lambda n: "# " + "x" * (n - 10) + "\n", None),
    "one long scalar": (lambda n: "synthesis: " + "x" * (n - 20) + "\n", None),
    "many comment lines": (lambda n: "#\n" * (n // 2 - 10), None),
    "deep flow": (lambda n: "synthesis: " + "[" * (n // 2 - 10) + "]" * (n // 2 - 10) + "\n",
                  "YAML nested deeper than 32 levels"),
    "deep block": (lambda n: "synthesis:\n" + "".join(" " * (i + 1) + f"k{i}:\n" for i in range(1400)),
                   "YAML nested deeper than 32 levels"),
}


@pytest.mark.parametrize("case", sorted(BIG))
def test_big_documents_are_cheap(case):
    """Near the size limit, every shape of document is accepted or refused in well under the
    CLI's budget (in-process; libyaml scans, the composer stops at its limits)."""
    make, needle = BIG[case]
    base = _base()
    n = config.MAX_BYTES - len(base) - 64
    extra = make(n)
    if len(extra) > n:                       # cut at a line end
        extra = extra[: extra.rindex("\n", 0, n) + 1]
    text = base + extra
    assert config.MAX_BYTES // 2 < len(text.encode()) <= config.MAX_BYTES
    t0 = time.perf_counter()
    try:
        c = config.loads(text, "big.yaml")
        err = None
    except ConfigError as exc:
        err = str(exc)
    dt = time.perf_counter() - t0
    print(f"{case}: {dt:.3f} s: {err}")
    if needle is None:
        assert err is None and c.name == "hummingbird-certified"
    else:
        assert err is not None and err.startswith("big.yaml:") and needle in err
    assert dt < TIME_BUDGET_S / 2


def _run_cli(args, env=None, cwd=None):
    """Run `slung-verify ARGS` in a child: (returncode, stdout, stderr, wall [s])."""
    cmd = [sys.executable, "-c", "import sys; from slung_ctrl.cli import main; sys.exit(main(sys.argv[1:]))", *args]
    full_env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, env=full_env, cwd=cwd, timeout=600)
    return p.returncode, p.stdout.decode(), p.stderr.decode(), time.perf_counter() - t0


# A small launcher runs the CLI and reports the peak RSS of its only child: a child forked straight
# from pytest would inherit pytest's own high-water mark (Linux keeps ru_maxrss across exec).
_LAUNCHER = ("import resource, subprocess, sys; rc = subprocess.call(sys.argv[2:], stdout=subprocess.DEVNULL); "
             "r = resource.getrusage(resource.RUSAGE_CHILDREN); "
             "open(sys.argv[1], 'w').write(f'{r.ru_maxrss} {r.ru_utime + r.ru_stime}'); "
             "sys.exit(rc)")


def _run_measured(args, tmp_path, env=None):
    """Run `slung-verify ARGS` in a child: (returncode, stderr, wall [s], peak RSS [KiB], CPU time [s] of the CLI
    process). CPU time is the budget: it does not depend on what else the machine runs."""
    cli = [sys.executable, "-c", "import sys; from slung_ctrl.cli import main; sys.exit(main(sys.argv[1:]))", *args]
    full_env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    rss_file = tmp_path / "maxrss"
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", _LAUNCHER, str(rss_file), *cli], stderr=subprocess.PIPE, env=full_env,
                       timeout=60)
    wall = time.perf_counter() - t0   # includes the launcher's own start (~20 ms): an upper bound
    rss, cpu = rss_file.read_text().split()
    return p.returncode, p.stderr.decode(), wall, int(rss), float(cpu)


# the heaviest cases for the parser and the validation, and one of each kind
MEASURED = ["alias-bomb.yaml", "alias-recursive.yaml", "int-5000-digits.yaml", "deep-nesting.yaml",
            "duplicate-key-vehicle.yaml", "cannot-hover.yaml", "binary-junk.yaml", "huge-samples.yaml",
            "reference-above-thrust-max.yaml", "multi-document.yaml"]


@pytest.mark.parametrize("name", MEASURED)
def test_cli_bad_input_is_one_line_fast_and_small(name, tmp_path):
    path = CASES / name
    code, err, wall, rss_kb, cpu = _run_measured([str(path), "--quick", "--no-progress"], tmp_path)
    print(f"{name}: exit {code}, {wall:.2f} s wall, {cpu:.2f} s CPU, peak RSS {rss_kb / 1024:.1f} MiB")
    assert code == 2, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err and "internal error" not in err
    assert err.strip() == EXPECTED[name].replace("{file}", str(path))
    assert cpu < TIME_BUDGET_S and wall < HANG_GUARD_S
    assert rss_kb < MEMORY_BUDGET_KB


def test_size_limit_is_checked_before_reading(tmp_path):
    """A 300 MB file (sparse: it costs no disk) is refused from its size, at once."""
    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:
        f.truncate(300 * 2**20)
    code, err, wall, rss_kb, cpu = _run_measured([str(big), "--quick", "--no-progress"], tmp_path)
    print(f"300 MB file: exit {code}, {wall:.2f} s wall, {cpu:.2f} s CPU, peak RSS {rss_kb / 1024:.1f} MiB")
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"{big}: the file is larger than the input limit of {config.MAX_BYTES} bytes "
                          f"(got {300 * 2**20} bytes)")
    assert cpu < TIME_BUDGET_S and wall < HANG_GUARD_S and rss_kb < MEMORY_BUDGET_KB


def test_size_limit_bounds_the_read_of_files_without_a_size(tmp_path):
    """A character device says size 0: the read itself stops after the limit."""
    with pytest.raises(ConfigError, match=r"^/dev/zero: the file is larger than the input limit of 1000 bytes "
                                          r"\(got 1001 or more bytes\)"):
        config.load("/dev/zero", max_bytes=1000)


def test_size_limit_is_overridable(tmp_path, monkeypatch):
    text = EXAMPLE.read_text() + "# " + "x" * (2 * 2**20) + "\n"
    p = tmp_path / "padded.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="larger than the input limit"):
        config.load(p)
    assert config.load(p, max_bytes=4 * 2**20).gains.load_attitude == (6.228, 0.7958)  # hummingbird-certified.yaml
    with pytest.raises(ConfigError, match="larger than the input limit"):
        config.loads(text, "padded.yaml")
    monkeypatch.setenv(config.MAX_BYTES_ENV, str(4 * 2**20))
    assert config.load(p).name == "hummingbird-certified"
    monkeypatch.setenv(config.MAX_BYTES_ENV, "lots")
    with pytest.raises(ConfigError, match=r"\$SLUNG_MAX_BYTES must be an integer"):
        config.load(p)
    monkeypatch.delenv(config.MAX_BYTES_ENV)
    code, _, err, _ = _run_cli([str(p), "--quick", "--no-progress", "--max-bytes", "100"])
    assert code == 2 and "input limit of 100 bytes" in err


@pytest.mark.parametrize("literal,value", [("1e9", 1e9), ("1.0e9", 1e9), ("1e-12", 1e-12), ("1.0e-12", 1e-12),
                                           ("-2E+3", -2e3), (".5e1", 5.0), ("+3e0", 3.0), ("1_000e-3", 1.0)])
def test_yaml12_floats_are_numbers(literal, value):
    text = EXAMPLE.read_text().replace("kp: 5003.0", f"kp: {literal}")
    assert config.loads(text, "g.yaml").gains.quad_attitude[0] == value


def test_yaml12_floats_do_not_change_pyyaml():
    """The resolver lives on a private loader: yaml.safe_load keeps YAML 1.1."""
    assert yaml.safe_load("a: 1e9") == {"a": "1e9"}
    text = EXAMPLE.read_text().replace("kp: 5003.0", "kp: 1e9x")
    with pytest.raises(ConfigError, match=r"gains.quad_attitude.kp must be a finite number, got '1e9x'"):
        config.loads(text, "g.yaml")


def test_duplicate_keys_at_every_level():
    base = EXAMPLE.read_text()
    with pytest.raises(ConfigError, match=r"g.yaml:\d+: requirements.region.load_angle: duplicate key"):
        config.loads(base.replace("    load_angle: 0.006     # [rad]\n",
                                  "    load_angle: 0.001\n    load_angle: 0.002\n"), "g.yaml")
    with pytest.raises(ConfigError, match=r"g.yaml:\d+: name: duplicate key"):
        config.loads(base + "name: again\n", "g.yaml")
    # a merge key is not a duplicate (explicit keys override merged ones, as YAML says)
    c = config.loads(base.replace("  load_position: {kp: 0.9136, kd: 1.002}",
                                  "  load_position: {<<: {kp: 1.0, kd: 2.0}, kp: 0.02}"), "g.yaml")
    assert c.gains.load_position == (0.02, 2.0)


def test_aliases_within_budget_load():
    text = EXAMPLE.read_text().replace("load_position: 0.006  # [m]", "load_position: &r 0.002") \
        .replace("load_velocity: 0.006  # [m/s]", "load_velocity: *r")
    assert text.count("*r") == 1
    reg = config.loads(text, "g.yaml").requirements.region
    assert reg.load_position == reg.load_velocity == 0.002


def test_example_files_still_load():
    for p in sorted((ROOT / "examples").glob("*.yaml")):
        assert config.load(p).source == str(p)


from hypothesis import given, settings, strategies as st  # noqa: E402

_YAML_BITS = st.sampled_from(["[", "]", "{", "}", ",", ":", "- ", "&a ", "*a", "! ", "!!str ", "!!int ", "? ", "|",
                              ">", "#", "'", '"', "\t", "\n", "  ", "---\n", "...\n", "<<: ", "1e999", "9" * 40,
                              ".nan", "~", "\x00", "\ufeff", "\u2028", "%YAML 1.2\n"])


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_mutated_example_never_crashes(data):
    """Random YAML-significant edits of a real gains file: it loads or gives one ConfigError line
    naming the file, never another exception."""
    text = _base()
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        text = text[:i] + data.draw(_YAML_BITS) + text[i + data.draw(st.integers(0, 3)):]
    try:
        config.loads(text, "m.yaml")
    except ConfigError as exc:
        msg = str(exc)
        assert msg.startswith("m.yaml") and "\n" not in msg, msg


@pytest.mark.parametrize("value", ["!!int", "!!int ", "!!float ", "!!bool ", "!!timestamp x"])
def test_explicit_tag_on_an_unreadable_scalar_is_a_config_error(value):
    """PyYAML's constructors raise IndexError / KeyError / AttributeError on these (found by
    :func:`test_mutated_example_never_crashes`): one ConfigError line naming file and line."""
    text = _base().replace("  quad_mass: 0.5", "  quad_mass: " + value)
    assert text != _base()
    with pytest.raises(ConfigError) as exc:
        config.loads(text, "m.yaml")
    msg = str(exc.value)
    assert msg.startswith("m.yaml:") and "vehicle.quad_mass" in msg and "cannot read" in msg and "\n" not in msg, msg


def test_long_keys_give_a_short_line():
    """A 900 kB key (explicit `? key` form: libyaml refuses longer simple keys) is named cut short,
    on its own line."""
    text = _base().replace("  quad_mass: 0.5", "  ? " + "q" * 900_000 + "\n  : 0.5")
    with pytest.raises(ConfigError) as exc:
        config.loads(text, "g.yaml")
    msg = str(exc.value)
    assert msg.startswith("g.yaml:10: vehicle.qqq") and "...: unknown key" in msg and len(msg) < 300


def test_named_pipe_is_refused_without_waiting(tmp_path):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"pipe.yaml: not a regular file \(a named pipe or socket\)"):
        config.load(fifo)
    assert time.perf_counter() - t0 < 1.0
