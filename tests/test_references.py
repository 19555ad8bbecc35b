"""References: exact derivatives (against sympy), chirp phase law, planned moves, input checks."""

import numpy as np
import pytest
import sympy as sp

from slung_ctrl import ConfigError, ShapeError, references as R
from slung_ctrl.control import cascade
from slung_ctrl.flatness.planar import PlanarFlag

DERIV_RTOL = 1e-10   # closed form / jet recursion vs sympy, relative to the derivative's scale
IDENTITY_ATOL = 1e-12


def _sympy_flat(expr_x, expr_z, t_sym, times):
    """Derivatives 0..6 of (x(t), z(t)) by sympy, evaluated at ``times`` -> (T, 7, 2)."""
    out = np.empty((times.size, 7, 2))
    for i, e in enumerate((expr_x, expr_z)):
        for k in range(7):
            f = sp.lambdify(t_sym, sp.diff(e, t_sym, k), "numpy")
            out[:, k, i] = np.broadcast_to(f(times), times.shape)
    return out


def _assert_flat_close(got, want):
    scale = np.max(np.abs(want), axis=0, keepdims=True) + 1e-300
    np.testing.assert_array_less(np.abs(got - want) / scale, DERIV_RTOL)


def test_hover_is_constant():
    ref = R.hover((1.5, -2.0))
    fl = ref.flat(np.linspace(0.0, 3.0, 5))
    assert fl.shape == (5, 7, 2) and ref.max_order == 6 and ref.mode == "load_position"
    np.testing.assert_array_equal(fl[:, 0], np.tile([1.5, -2.0], (5, 1)))
    np.testing.assert_array_equal(fl[:, 1:], 0.0)


def test_sinusoid_derivatives_match_sympy(rng):
    ref = R.sinusoid(amplitude=(0.5, 0.2), frequency_hz=0.45, center=(1.0, 2.0), phase=(0.3, -1.1))
    t = sp.Symbol("t")
    w = 2 * sp.pi * sp.Rational(45, 100)
    ex = 1 + sp.Rational(1, 2) * sp.sin(w * t + sp.Float(0.3))
    ez = 2 + sp.Rational(1, 5) * sp.sin(w * t + sp.Float(-1.1))
    times = rng.uniform(-5.0, 20.0, 9)
    _assert_flat_close(ref.flat(times), _sympy_flat(ex, ez, t, times))


@pytest.mark.parametrize("sweep", ["linear", "exponential"])
def test_chirp_derivatives_match_sympy(rng, sweep):
    f0, f1, D = 0.2, 0.5, 60.0
    ref = R.chirp(amplitude=(0.5, 0.25), f0_hz=f0, f1_hz=f1, duration=D, center=(0.0, 1.0),
                  sweep=sweep, phase=(0.0, 0.7))
    t = sp.Symbol("t")
    if sweep == "linear":
        theta = 2 * sp.pi * (sp.Float(f0) * t + sp.Float(f1 - f0) * t ** 2 / (2 * sp.Float(D)))
    else:
        k = sp.Float(f1 / f0)
        theta = 2 * sp.pi * sp.Float(f0) * sp.Float(D) / sp.log(k) * (k ** (t / sp.Float(D)) - 1)
    ex = sp.Rational(1, 2) * sp.sin(theta)
    ez = 1 + sp.Rational(1, 4) * sp.sin(theta + sp.Float(0.7))
    times = rng.uniform(0.0, D, 7)
    _assert_flat_close(ref.flat(times), _sympy_flat(ex, ez, t, times))


@pytest.mark.parametrize("sweep", ["linear", "exponential"])
def test_chirp_frequency_runs_from_f0_to_f1(sweep):
    ref = R.chirp(f0_hz=0.2, f1_hz=0.5, duration=40.0, sweep=sweep)
    f = ref.frequency(np.array([0.0, 40.0]))
    np.testing.assert_allclose(f, [0.2, 0.5], rtol=1e-13)
    if sweep == "linear":
        # theta(D) = 2 pi D (f0 + f1) / 2: the documented phase law
        np.testing.assert_allclose(ref.phase_jet(np.array([40.0]))[0, 0], 2 * np.pi * 40.0 * 0.35, rtol=1e-14)


def test_step_is_rest_to_rest_and_held():
    ref = R.step((0.0, 0.0), (1.0, 0.5), 3.0)
    assert ref.max_order == 6
    fl = ref.flat(np.array([-1.0, 0.0, 1.5, 3.0, 5.0]))
    np.testing.assert_allclose(fl[0, 0], [0.0, 0.0], atol=IDENTITY_ATOL)
    np.testing.assert_allclose(fl[3, 0], [1.0, 0.5], atol=1e-9)
    np.testing.assert_allclose(fl[4, 0], [1.0, 0.5], atol=1e-9)
    # rest-to-rest with order 6: derivatives 1..5 vanish at both ends, all vanish outside
    np.testing.assert_allclose(fl[[1, 3], 1:6], 0.0, atol=1e-8)
    np.testing.assert_array_equal(fl[[0, 4], 1:], 0.0)
    assert np.all(np.abs(fl[2, 1]) > 0.1)          # moving in the middle


def test_from_trajectory_max_order_follows_degree():
    from slung_ctrl.trajectory import minimum_derivative

    jerk = minimum_derivative(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([2.0]), order=3)
    ref = R.from_trajectory(jerk)
    assert ref.max_order == 5                       # quintic: no 6th derivative
    with pytest.raises(ConfigError, match="reference"):
        cascade.check_reference(ref)
    assert cascade.check_reference(R.from_trajectory(jerk, max_order=6)) is not None


def test_feedforward_is_the_flat_flag(vehicle):
    ref = R.sinusoid((0.3, 0.1), 0.3)
    t = np.linspace(0.0, 2.0, 4)
    fl = ref.feedforward(t, vehicle)
    assert isinstance(fl, PlanarFlag)
    np.testing.assert_array_equal(fl.x_L, ref.flat(t))


def test_attitude_reference_derivatives():
    ref = R.load_attitude(angle=0.1, amplitude=0.2, frequency_hz=0.5, phase=0.3)
    t = np.array([0.0, 0.7, 1.9])
    a = ref.angle(t)
    w = np.pi
    for k in range(5):
        want = 0.2 * w ** k * np.sin(w * t + 0.3 + k * np.pi / 2) + (0.1 if k == 0 else 0.0)
        np.testing.assert_allclose(a[:, k], want, rtol=0, atol=1e-13)
    assert ref.mode == "load_attitude" and R.quad_attitude().mode == "quad_attitude"


@pytest.mark.parametrize("make, arg", [
    (lambda: R.hover((0.0, np.nan)), "position"),
    (lambda: R.hover((0.0, 1.0, 2.0)), "position"),
    (lambda: R.sinusoid(frequency_hz=-1.0), "frequency_hz"),
    (lambda: R.sinusoid(amplitude="big"), "amplitude"),
    (lambda: R.chirp(sweep="log"), "sweep"),
    (lambda: R.chirp(duration=0.0), "duration"),
    (lambda: R.chirp(f0_hz=np.inf), "f0_hz"),
    (lambda: R.hover().flat(np.array([0.0, np.nan])), "t"),
    (lambda: R.from_trajectory(object()), "traj"),
    (lambda: R.quad_attitude(thrust=-1.0), "thrust"),
])
def test_bad_input_names_the_argument(make, arg):
    with pytest.raises(ConfigError, match=f"`{arg}`"):
        make()


def test_times_of_the_wrong_shape_are_a_shape_error():
    with pytest.raises(ShapeError, match="`t`"):
        R.hover().flat(np.zeros((2, 2)))
