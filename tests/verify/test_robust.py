"""Hover equilibrium of a mismatched plant (verify.robust) against the closed form and a simulation."""

import dataclasses

import numpy as np
import pytest

from slung_ctrl import Gains, Vehicle
from slung_ctrl.references import hover
from slung_ctrl.sim.batch import simulate_batch
from slung_ctrl.verify.checks import mass_error_offset
from slung_ctrl.verify.robust import hover_offset

NOMINAL = Vehicle(quad_mass=0.5, load_mass=0.09, cable_length=1.0, quad_inertia=0.0023)
GAINS = Gains(quad_attitude=(3600.0, 84.0), load_attitude=(4.0, 0.8), load_position=(0.3, 0.6))  # mass-weighted example
GAINS_PAPER = dataclasses.replace(GAINS, load_position=(0.02, 0.12))  # fail-mass-error.yaml
GAINS_OF = {"paper": GAINS_PAPER, "mass_weighted": GAINS}
RTOL_ROOT = 1e-9


@pytest.mark.parametrize("split", ["paper", "mass_weighted"])
@pytest.mark.parametrize("plant_kw,kf", [({"load_mass": 0.099}, 1.0), ({"load_mass": 0.15}, 1.0),
                                         ({"quad_mass": 0.45}, 1.0), ({}, 0.9),
                                         ({"load_mass": 0.05, "cable_length": 1.3}, 1.05)])
def test_offset_matches_the_vertical_closed_form(split, plant_kw, kf):
    plant = dataclasses.replace(NOMINAL, **plant_kw)
    gains = GAINS_OF[split]
    eq = hover_offset(plant, NOMINAL, gains, split=split, thrust_gain=kf)
    m, mp, g, kp = NOMINAL.total_mass, plant.total_mass, NOMINAL.gravity, gains.load_position[0]
    e_z = (m * g - mp * g / kf) / kp
    assert eq.stable
    assert eq.state[1] == pytest.approx(e_z, rel=RTOL_ROOT)
    assert eq.offset == pytest.approx(abs(e_z), rel=RTOL_ROOT)
    assert abs(eq.state[0]) < 1e-12 and abs(eq.state[2]) < 1e-12  # no horizontal offset, cable vertical


def test_ten_percent_heavier_load_is_the_mass_error_check():
    plant = dataclasses.replace(NOMINAL, load_mass=NOMINAL.load_mass * 1.1)
    eq = hover_offset(plant, NOMINAL, GAINS_PAPER, split="paper")
    assert eq.offset == pytest.approx(mass_error_offset(NOMINAL, GAINS_PAPER, 0.1), rel=RTOL_ROOT)


# from the nominal hover (3.6 m from the offset equilibrium) the run needs 60 s at 1 ms (-m slow);
# the default run starts 1 mm / 1 mrad beside the predicted equilibrium and must reach it (the
# slowest mode decays ~10x per 6.5 s: 25 s leave ~3e-8 of a 1e-6 tolerance), at the Monte-Carlo
# step of 2 ms (an RK4 fixed point is an equilibrium of the model whatever the step)
@pytest.mark.parametrize("start,horizon,dt", [
    pytest.param("near", 25.0, 2e-3, id="near"),
    pytest.param("hover", 60.0, 1e-3, id="from_hover", marks=pytest.mark.slow)])
def test_offset_agrees_with_a_mismatched_simulation(start, horizon, dt):
    plant = dataclasses.replace(NOMINAL, load_mass=0.15, quad_mass=0.55)
    eq = hover_offset(plant, NOMINAL, GAINS, split="mass_weighted")
    x0 = np.zeros((1, 8))
    if start == "near":
        x0[0] = eq.state + np.array([1e-3, -1e-3, 1e-3, 0.0, 0.0, 0.0, 0.0, 0.0])
    res = simulate_batch(plant, GAINS, hover(), x0, horizon, dt, controller_vehicle=NOMINAL,
                         split="mass_weighted")
    np.testing.assert_allclose(res.x_final[0, :4], eq.state[:4], atol=1e-6)


def test_unstable_gains_have_no_offset():
    bad = dataclasses.replace(GAINS, load_position=(-1.0, 0.5))
    eq = hover_offset(NOMINAL, NOMINAL, bad, split="paper")
    assert not eq.stable and np.isinf(eq.offset)
