"""The gains-file loader: strict schema, errors that name file, line and key path."""

from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from slung_ctrl import ConfigError, config

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "hummingbird.yaml"
TEXT = EXAMPLE.read_text()


def test_example_loads():
    c = config.load(EXAMPLE)
    assert c.vehicle.quad_mass == 0.5 and c.vehicle.cable_length == 1.0
    assert c.gains.load_attitude == (5.5, 1.25)
    assert c.thrust_max == 15.0
    assert c.reference.kind == "hover"
    assert c.requirements.region.load_angle == 0.1  # default
    assert len(c.sha256) == 64


def _line_of(text, needle):
    return next(i + 1 for i, line in enumerate(text.splitlines()) if needle in line)


@pytest.mark.parametrize(
    "old,new,key,what",
    [
        ("kd: 1.25", "kd: fast", "gains.load_attitude.kd", "must be a finite number, got 'fast'"),
        ("load_mass: 0.09", "load_mass: -1", "vehicle.load_mass", "must be > 0"),
        ("cable_length: 1.0", "cable_length: .nan", "vehicle.cable_length", "finite"),
        ("quad_inertia: 0.0023", "quad_inertia: 0", "vehicle.quad_inertia", "must be > 0"),
        ("load_attitude:", "load_atitude:", "gains.load_atitude", "unknown key (did you mean 'load_attitude'?)"),
        ("{kind: hover}", "{kind: warp}", "reference.kind", "must be one of"),
        ("thrust_max: 15.0", "thrust_max: 15.0\n  rotor_count: 4", "vehicle.rotor_count", "unknown key"),
    ],
)
def test_errors_name_file_line_and_key(old, new, key, what):
    text = TEXT.replace(old, new)
    assert text != TEXT
    with pytest.raises(ConfigError) as exc:
        config.loads(text, "gains.yaml")
    msg = str(exc.value)
    leaf = key.rsplit(".", 1)[-1]
    line = _line_of(text, next(part for part in new.splitlines() if leaf in part).strip())
    assert msg.startswith(f"gains.yaml:{line}: {key}"), msg
    assert what in msg
    assert "\n" not in msg


def test_nonpositive_gains_load_as_numbers():
    """A gain <= 0 is a failed check later, not malformed input."""
    c = config.loads(TEXT.replace("kp: 0.36", "kp: -0.36"), "g.yaml")
    assert c.gains.load_position[0] == -0.36


def test_missing_required_and_bad_yaml(tmp_path):
    with pytest.raises(ConfigError, match="gains is required"):
        config.loads("vehicle: {quad_mass: 1, load_mass: 1, cable_length: 1, quad_inertia: 1}", "g.yaml")
    with pytest.raises(ConfigError, match="g.yaml:1: not valid YAML"):
        config.loads("a: [1", "g.yaml")
    with pytest.raises(ConfigError, match="cannot read"):
        config.load(tmp_path / "missing.yaml")


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=200))
def test_loader_never_crashes_on_garbage(text):
    try:
        config.loads(text, "g.yaml")
    except ConfigError as exc:
        assert str(exc).startswith("g.yaml")


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(["0.5", "0.09", "1.0", "0.0023", "900.0", "60.0", "5.5", "0.36"]),
       st.one_of(st.just("[]"), st.just("{}"), st.just("null"), st.just("true"), st.just("'x'"),
                 st.just("-1e400"), st.just("1e400"), st.just("[1, 2]")))
def test_loader_rejects_wrong_values_cleanly(target, replacement):
    text = TEXT.replace(f": {target}", f": {replacement}", 1)
    try:
        config.loads(text, "g.yaml")
    except ConfigError as exc:
        assert str(exc).startswith("g.yaml:")


def test_controller_split():
    c = config.loads(TEXT + "controller: {split: mass_weighted}\n", "g.yaml")
    assert c.split == "mass_weighted"
    assert config.loads(TEXT, "g.yaml").split == "paper"
    with pytest.raises(ConfigError, match="controller.split must be"):
        config.loads(TEXT + "controller: {split: half}\n", "g.yaml")
