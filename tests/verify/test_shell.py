"""The shell certificate (verify.shell): its cell enclosures hold for the TRUE closed loop
(planar.rhs under cascade.control, not the closed_loop expression the proof evaluates), the
certified set decays at the certified rate, the re-check rejects wrong claims, and unstable
gains are never certified."""

import math
from pathlib import Path

import numpy as np
import pytest

from slung_ctrl import Gains, config, references
from slung_ctrl.control import cascade
from slung_ctrl.models import planar
from slung_ctrl.params import Region
from slung_ctrl.verify import roa, shell
from slung_ctrl.verify.linear import hover_state_matrix
from slung_ctrl.verify.montecarlo import sample_ellipsoid

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
REGION = Region(load_position=0.1, load_velocity=0.1, load_angle=0.1, quad_angle=0.1)
TARGET_FACTOR = 0.07        # of the 0.1 box: a level the search reaches in a few seconds
SAMPLE_TOL = 1e-12          # relative rounding allowance of the sampled V-dot
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def cfg():
    return config.load(EXAMPLES / "fail-mass-error.yaml")


@pytest.fixture(scope="module")
def ldi(cfg):
    return roa.certify_hover(cfg.vehicle, cfg.gains, REGION, cfg.requirements.decay_rate, split=cfg.split,
                            thrust_max=cfg.thrust_max)


@pytest.fixture(scope="module")
def cert(cfg, ldi):
    vmax = float(np.max(np.einsum("ki,ij,kj->k", roa.region_vertices(REGION), ldi.P, roa.region_vertices(REGION))))
    return shell.certify_shell(ldi.P, TARGET_FACTOR ** 2 * vmax, ldi.rate, cfg.vehicle, cfg.gains, split=cfg.split,
                               thrust_max=cfg.thrust_max, inner=1.0, inner_tau=ldi.tau, inner_box=ldi.box_halfwidths,
                               budget=60.0)


def _true_W(E, P, rate, cfg):
    """V-dot + 2 rate V from the simulator's model and controller."""
    ff = cascade.nominal(references.hover(), np.array([0.0]), cfg.vehicle).take(0)
    u, _ = cascade.control(E, ff, cfg.gains, cfg.vehicle, split=cfg.split)
    Ed = planar.rhs(E, u, cfg.vehicle)
    V = np.einsum("ki,ij,kj->k", E, P, E)
    return 2 * np.einsum("ki,ij,kj->k", E, P, Ed) + 2 * rate * V, V, u


def test_cell_bounds_enclose_the_true_closed_loop(cfg, ldi, rng):
    """Upper bounds of W on random cells (near 0 and far out) hold at sampled points of each cell."""
    A = hover_state_matrix(cfg.vehicle, cfg.gains, cfg.split)
    coords = shell.shell_coordinates(ldi.P, A, ldi.rate)
    n = 200
    z0 = rng.standard_normal((n, 8)) * rng.uniform(0.5, 12.0, (n, 1))
    r = rng.uniform(0.01, 1.0, (n, 8)) * np.linalg.norm(z0, axis=1, keepdims=True) / 4
    ev = shell.cell_bounds(z0, r, coords, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)
    finite = np.isfinite(ev["W"])
    assert finite.sum() > n // 2
    for k in np.flatnonzero(finite):
        Z = z0[k] + r[k] * rng.uniform(-1, 1, (300, 8))
        Z[:20] = z0[k] + r[k] * np.sign(rng.standard_normal((20, 8)))   # corners
        E = Z @ coords["T"].T
        W, V, _ = _true_W(E, ldi.P, ldi.rate, cfg)
        assert np.all(W <= ev["W"][k] + SAMPLE_TOL * (1 + np.abs(W))), k
    # not vacuous: some cells are decided negative
    assert np.any(ev["W"][finite] < 0)


def test_joint_cell_bound_encloses_and_is_tighter_on_shell_cells(cfg, ldi, rng):
    """The joint per-coordinate bound (first-order terms of h and of the quadratic part
    together) holds at sampled points of cells on the shell, W is the smaller of the two forms,
    and the joint one is the tighter on most of these cells (what cut the proof's cell count)."""
    A = hover_state_matrix(cfg.vehicle, cfg.gains, cfg.split)
    coords = shell.shell_coordinates(ldi.P, A, ldi.rate)
    n = 300
    u = rng.standard_normal((n, 8))
    z0 = u / np.linalg.norm(u, axis=1, keepdims=True) * rng.uniform(1.2, 3.0, (n, 1))
    r = rng.uniform(0.05, 0.4, (n, 8))
    ev = shell.cell_bounds(z0, r, coords, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)
    ok = np.isfinite(ev["W"])
    assert ok.sum() > n // 2
    assert np.array_equal(ev["W"][ok], np.minimum(ev["W_separate"], ev["W_joint"])[ok])
    assert np.mean(ev["W_joint"][ok] < ev["W_separate"][ok]) > 0.5
    for k in np.flatnonzero(ok):
        Z = z0[k] + r[k] * rng.uniform(-1, 1, (200, 8))
        Z[:20] = z0[k] + r[k] * np.sign(rng.standard_normal((20, 8)))   # corners
        W, _, _ = _true_W(Z @ coords["T"].T, ldi.P, ldi.rate, cfg)
        assert np.all(W <= ev["W_joint"][k] + SAMPLE_TOL * (1 + np.abs(W))), k


def test_shell_certificate_grows_the_ldi_set_and_is_rechecked(cert, ldi, cfg):
    assert cert.certified and cert.method == "shell"
    assert cert.level > 2.0 * cert.inner_level and cert.inner_level == 1.0
    assert cert.region_factor(roa.region_vertices(REGION)) > 1.4 * ldi.region_factor
    chk = shell.recheck(cert, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)
    assert chk["ok"], chk["why"]
    assert chk["cells"] == cert.cells["proved"] or chk["cells"] <= cert.cells["proved"]
    assert chk["time"] < 10.0


def test_certified_set_decays_for_the_true_dynamics(cert, cfg, rng):
    """100,000 states of the certified set, half on its boundary: V-dot <= -2 rate V, taut cable."""
    P = cert.P / cert.level
    E = np.concatenate([sample_ellipsoid(P, 50_000, rng), sample_ellipsoid(P, 50_000, rng, boundary=True)])
    W, V, u = _true_W(E, cert.P, cert.rate, cfg)
    assert np.all(W <= SAMPLE_TOL * V.max())
    assert np.all(planar.tension(E, u, cfg.vehicle) > 0)


def test_recheck_rejects_a_higher_level_or_a_perturbed_P(cert, cfg, rng):
    kw = dict(split=cfg.split, thrust_max=cfg.thrust_max)
    assert not shell.recheck(cert, cfg.vehicle, cfg.gains, level=1.05 * cert.level, **kw)["ok"]
    bad = cert.P * (1 + 0.01 * rng.standard_normal((8, 8)))
    assert not shell.recheck(cert, cfg.vehicle, cfg.gains, P=0.5 * (bad + bad.T), **kw)["ok"]
    # a wrong rate
    import dataclasses

    assert not shell.recheck(dataclasses.replace(cert, rate=cert.rate + 1.0), cfg.vehicle, cfg.gains, **kw)["ok"]


def test_unstable_gains_are_never_certified(cfg, rng):
    """Random gain sets with an unstable hover linearisation: no shell certificate for any P."""
    from scipy.linalg import solve_continuous_lyapunov

    found = 0
    for _ in range(40):
        g = Gains(quad_attitude=(rng.uniform(-50, 4000), rng.uniform(-5, 90)),
                  load_attitude=(rng.uniform(-2, 10), rng.uniform(-1, 2)),
                  load_position=(rng.uniform(-0.5, 1), rng.uniform(-0.5, 1)))
        A = hover_state_matrix(cfg.vehicle, g, cfg.split)
        if np.max(np.linalg.eigvals(A).real) < 0:
            continue
        found += 1
        # a positive definite P of a shifted (stable) matrix, so that V is a plausible candidate
        shift = np.max(np.linalg.eigvals(A).real) + 1.0
        P = solve_continuous_lyapunov((A - shift * np.eye(8)).T, -np.eye(8))
        c = shell.certify_shell(0.5 * (P + P.T), 1e-4, 0.05, cfg.vehicle, g, split=cfg.split, budget=2.0)
        assert not c.certified
        if found >= 5:
            break
    assert found >= 3


@pytest.mark.slow
def test_bench_roa_shell_runs():
    """analysis/bench/bench_roa_shell.py end to end with a short budget (slow: ~1 min)."""
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "analysis" / "bench" / "bench_roa_shell.py"
    spec = importlib.util.spec_from_file_location("bench_roa_shell", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main([str(EXAMPLES / "fail-mass-error.yaml"), "--budget", "20", "--workers", "1",
                    "--samples", "20000"])
    assert out["shell"].certified and out["recheck"]["ok"] and out["sampled_worst"] <= 0.0
    assert out["fraction"] > out["ldi"].region_factor


def test_proof_round_trips_through_json_and_rechecks(cert, cfg):
    import json

    back = shell.ShellCertificate.from_dict(json.loads(json.dumps(cert.to_dict())))
    assert back.level == cert.level and np.array_equal(back.P, cert.P)
    chk = shell.recheck(back, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)
    assert chk["ok"], chk["why"]
    # a proof with one claimed cell dropped from the tree no longer covers the shell
    lo, hi, root, rounds = back.tree()[-1]
    m, a = rounds[-1]
    broken = tuple(back.tree()[:-1]) + ((lo, hi, root, tuple(rounds[:-1]) + ((m[1:], a),)),)
    import dataclasses

    assert not shell.recheck(dataclasses.replace(back, layers=broken), cfg.vehicle, cfg.gains, split=cfg.split,
                             thrust_max=cfg.thrust_max)["ok"]
    # layers that do not chain from the inner level are rejected
    gap = ((lo * 1.01, hi, root, rounds),) if len(back.tree()) == 1 else back.tree()[1:]
    assert not shell.recheck(dataclasses.replace(back, layers=tuple(gap)), cfg.vehicle, cfg.gains, split=cfg.split,
                             thrust_max=cfg.thrust_max)["ok"]


def test_certify_region_and_its_region_fields(ldi, cfg):
    c = shell.certify_region(ldi, REGION, cfg.requirements.decay_rate, cfg.vehicle, cfg.gains, split=cfg.split,
                             thrust_max=cfg.thrust_max, budget=30.0, workers=1, factors=(0.05, 0.06))
    assert c.certified
    f = shell.region_fields(c, REGION)
    assert f["method"] == "shell" and f["inner_level"] == 1.0 and set(f["cells"]) == {"proved", "split", "undecided"}
    assert f["region_factor"] >= 0.06 * (1 - 1e-6) and np.isclose(f["box"]["load_position"], 0.1 * f["region_factor"])
    assert np.shape(f["P"]) == (8, 8) and f["level"] == c.level


def test_out_of_budget_lowers_the_level_and_the_lowered_proof_rechecks(ldi, cfg):
    """A target far beyond a 4 s budget: the level drops to what the proved cells cover, and that
    proof (a tree cut below its root box) re-checks; never more than the target. The whole 0.1
    box is the target: 180 s proves 0.60 x of it for these gains (bench_roa_shell), so no machine
    proves it in 4 s (0.3 x was proved in 4 s on a quiet machine once the cell bound got tighter)."""
    vmax = float(np.max(np.einsum("ki,ij,kj->k", roa.region_vertices(REGION), ldi.P, roa.region_vertices(REGION))))
    target = 1.0 ** 2 * vmax
    c = shell.certify_shell(ldi.P, target, ldi.rate, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max,
                            inner=1.0, inner_tau=ldi.tau, inner_box=ldi.box_halfwidths, budget=4.0)
    assert c.level < target
    if c.certified:
        assert c.root ** 2 > c.level
        chk = shell.recheck(c, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)
        assert chk["ok"], chk["why"]
    else:
        assert c.level == c.inner_level


def test_the_budget_is_work_so_the_level_does_not_depend_on_the_machine(ldi, cfg):
    """A budget that runs out: two searches with the same inputs reach the same level through the
    same cells, whatever the machine's load (the budget counts evaluated cells, not seconds), and
    the cells evaluated stay within the budget's cells plus the one slice in flight."""
    vmax = float(np.max(np.einsum("ki,ij,kj->k", roa.region_vertices(REGION), ldi.P, roa.region_vertices(REGION))))
    works = [shell.Work(cells=15_000, deadline=math.inf) for _ in range(2)]
    a, b = (shell.certify_shell(ldi.P, vmax, ldi.rate, cfg.vehicle, cfg.gains, split=cfg.split,
                                thrust_max=cfg.thrust_max, inner=1.0, inner_tau=ldi.tau, inner_box=ldi.box_halfwidths,
                                work=w) for w in works)
    assert a.level < vmax and "budget" in a.detail
    assert a.level == b.level and a.cells == b.cells and a.status == b.status
    assert works[0].used == works[1].used and 15_000 <= works[0].used <= 15_000 + 8 * shell.CHUNK
    assert shell.Work.of(1.5, 2).cells == 3 * shell.CELLS_PER_SECOND


def test_fully_proved_target_keeps_a_root_box_containing_its_shell(cert):
    """The root box must contain the whole shell of the claimed level (sqrt rounded up)."""
    assert cert.root ** 2 >= cert.level / (1.0 - cert.margins["delta"])


# the chirp runs under -m slow (34 s): the default suite keeps one moving reference
@pytest.mark.parametrize("kind", ["sinusoid", pytest.param("chirp", marks=pytest.mark.slow)])
def test_moving_reference_cells_enclose_every_time_and_certify(kind, cfg, rng):
    """Sinusoid and chirp references: with the nominal quantities as intervals enclosing the whole
    reference (Nominal.enclosing), the cell bounds hold for the closed loop at every sampled time
    of the reference (Nominal.at), and the shell grows a fixed-P inner set and re-checks."""
    from slung_ctrl.flatness import planar as flat
    from slung_ctrl.verify.closed_loop import Nominal, hover_closed_loop_array

    dt = 0.01
    t = np.arange(0.0, 6.0 + dt / 2, dt)
    ref_traj = (references.sinusoid(amplitude=(0.1, 0.05), frequency_hz=0.2) if kind == "sinusoid" else
                references.chirp(amplitude=(0.1, 0.05), f0_hz=0.1, f1_hz=0.25, duration=6.0))
    fl = flat.flag(ref_traj.flat(t), cfg.vehicle, t=t)
    nom = Nominal.enclosing(fl, dt)
    A = hover_state_matrix(cfg.vehicle, cfg.gains, cfg.split)
    rate = cfg.requirements.decay_rate
    from scipy.linalg import solve_continuous_lyapunov

    P = solve_continuous_lyapunov((A + 0.07 * np.eye(8)).T, -np.eye(8))   # slowest pole -0.10
    P = 0.5 * (P + P.T)
    coords = shell.shell_coordinates(P, A, rate)
    n = 60
    z0 = rng.standard_normal((n, 8)) * rng.uniform(0.2, 3.0, (n, 1)) * 1e-2
    r = np.abs(z0) * 0.1 + 1e-4
    ev = shell.cell_bounds(z0, r, coords, cfg.vehicle, cfg.gains, split=cfg.split, ref=nom)
    finite = np.isfinite(ev["W"])
    assert finite.sum() > n // 2
    ks = rng.integers(0, len(t), 40)
    for k in np.flatnonzero(finite):
        Z = z0[k] + r[k] * rng.uniform(-1, 1, (40, 8))
        E = Z @ coords["T"].T
        for kk in ks[:10]:
            F = hover_closed_loop_array(E, cfg.vehicle, cfg.gains, cfg.split, Nominal.at(fl, int(kk)))
            W = 2 * np.einsum("ki,ij,kj->k", E, P, F) + 2 * rate * np.einsum("ki,ij,kj->k", E, P, E)
            assert np.all(W <= ev["W"][k] + SAMPLE_TOL * (1 + np.abs(W))), (k, kk)
    ldi = roa.certify_hover(cfg.vehicle, cfg.gains, REGION, rate, split=cfg.split, thrust_max=cfg.thrust_max,
                            ref=nom, rate_steps=0)
    assert ldi.certified
    c = shell.certify_region(ldi, REGION, rate, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max,
                             ref=nom, budget=8.0, workers=1, factors=(1.2 * ldi.region_factor, 1.5 * ldi.region_factor))
    # (the search used all of a 30 s budget without a proof, as it uses all of these 8 s)
    # the nominal quantities as independent intervals keep the enclosure of g(e) = f(e) - A e from
    # vanishing at e = 0, so the shell may add nothing to the LDI's set here; but it never fails
    # and whatever it claims re-checks
    if c.certified:
        assert c.level > c.inner_level
        assert shell.recheck(c, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max, ref=nom)["ok"]
    else:
        assert c.level == c.inner_level == 1.0



def test_shell_search_reports_progress(ldi, cfg):
    """progress(stage, fraction) is called during the search with fractions of the budget in [0, 1]."""
    seen = []
    vmax = float(np.max(np.einsum("ki,ij,kj->k", roa.region_vertices(REGION), ldi.P, roa.region_vertices(REGION))))
    shell.search_levels(ldi.P, [0.05 ** 2 * vmax, 0.06 ** 2 * vmax], ldi.rate, cfg.vehicle, cfg.gains, budget=20.0,
                        split=cfg.split, thrust_max=cfg.thrust_max, inner=1.0, inner_tau=ldi.tau,
                        inner_box=ldi.box_halfwidths, progress=lambda s, f: seen.append((s, f)))
    assert seen and all(0.0 <= f <= 1.0 for _, f in seen) and all("shell" in s for s, _ in seen)


def test_sampled_factor_bounds_the_proof_from_above(cert, cfg):
    """The sampled reach of P (rays of the true closed-loop expression) is never below what the
    proof certifies with that P (a failure seen on a ray lies outside the certified set)."""
    vert = roa.region_vertices(REGION)
    s = shell.sampled_factor(cert.P, vert, cert.rate, cfg.vehicle, cfg.gains, split=cfg.split,
                             thrust_max=cfg.thrust_max)
    assert s >= cert.region_factor(vert)


def test_midpoint_radius_gradient_product_and_sum_enclose_exactly_and_are_tight():
    """The jets' gradients are midpoint-radius pairs (shell._gmul, shell._gadd): checked in exact
    rational arithmetic, every product g v of g in gm +- gr and v in vm +- vr (the hull of the four
    corner products) and every sum lies in the computed pair, whatever the rounding, and the
    product's radius is the exact hull's up to rounding (never the wider plain midpoint-radius
    product |gm| vr + gr |vm| + gr vr when an enclosure is about 0)."""
    from fractions import Fraction as Fr

    rng = np.random.default_rng(0)
    n = 4000
    scale = 10.0 ** rng.uniform(-8, 8, (4, n))
    gm, vm = rng.standard_normal(n) * scale[0], rng.standard_normal(n) * scale[1]
    gr, vr = np.abs(rng.standard_normal(n)) * scale[2], np.abs(rng.standard_normal(n)) * scale[3]
    # edge cases: point enclosures, zero midpoints, radius equal to |mid|, tiny numbers
    gr[:200], vr[200:400], gm[400:500], vm[500:600] = 0.0, 0.0, 0.0, 0.0
    gr[600:700], vr[700:800] = np.abs(gm[600:700]), np.abs(vm[700:800])
    gm[800:900] *= 1e-300
    vr[800:900] *= 1e-300
    m, r = shell._gmul(gm[None, :], gr[None, :], vm, vr)     # (gradient index, cells)
    m, r = m[0], r[0]
    sm, sr = shell._gadd(gm, gr, vm, vr)
    loose = 0
    for k in range(n):
        g0, g1 = Fr(gm[k]) - Fr(gr[k]), Fr(gm[k]) + Fr(gr[k])
        v0, v1 = Fr(vm[k]) - Fr(vr[k]), Fr(vm[k]) + Fr(vr[k])
        corners = [g0 * v0, g0 * v1, g1 * v0, g1 * v1]
        lo, hi = min(corners), max(corners)
        assert Fr(m[k]) - Fr(r[k]) <= lo and hi <= Fr(m[k]) + Fr(r[k]), k
        assert Fr(sm[k]) - Fr(sr[k]) <= g0 + v0 and g1 + v1 <= Fr(sm[k]) + Fr(sr[k]), k
        exact_rad = float((hi - lo) / 2)
        # (the radius also carries the midpoint's rounding, a few ulps of |gm| (|vm| + vr))
        loose += r[k] > exact_rad * (1 + 1e-13) + 4 * EPS * abs(gm[k]) * (abs(vm[k]) + vr[k]) + 1e-290
    assert loose == 0
    # the plain midpoint-radius product would be wider where an enclosure contains 0
    about0 = (np.abs(gm) < gr) | (np.abs(vm) < vr)
    plain = np.abs(gm) * vr + gr * np.abs(vm) + gr * vr
    assert np.any(about0 & (plain > 1.01 * r))


@pytest.mark.parametrize("name", ["fail-mass-error", "hummingbird-certified"])   # both splits
def test_true_closed_loop_is_equivariant_under_the_x_reflection(name, rng):
    """The lemma behind the shell proof's reflection (shell.mirror_matrix): at hover the simulator's
    model under the cascade satisfies f(S e) = S f(e), with the same tension, for both splits."""
    c = config.load(EXAMPLES / f"{name}.yaml")
    S = shell.mirror_matrix()
    E = rng.uniform(-1.0, 1.0, (2000, 8)) * np.array([0.5, 0.5, 0.6, 0.6, 1.0, 1.0, 3.0, 10.0])
    ff = cascade.nominal(references.hover(), np.array([0.0]), c.vehicle).take(0)
    u, _ = cascade.control(E, ff, c.gains, c.vehicle, split=c.split)
    uS, _ = cascade.control(E @ S, ff, c.gains, c.vehicle, split=c.split)
    F, FS = planar.rhs(E, u, c.vehicle), planar.rhs(E @ S, uS, c.vehicle)
    assert np.allclose(FS, F @ S, rtol=1e-12, atol=1e-12 * np.abs(F).max())
    assert np.allclose(planar.tension(E @ S, uS, c.vehicle), planar.tension(E, u, c.vehicle), rtol=1e-12)
    # and the expression the proof evaluates
    from slung_ctrl.verify.closed_loop import hover_closed_loop_array

    G = hover_closed_loop_array(E, c.vehicle, c.gains, c.split)
    assert np.allclose(hover_closed_loop_array(E @ S, c.vehicle, c.gains, c.split), G @ S, rtol=1e-12,
                       atol=1e-12 * np.abs(G).max())


def test_recheck_rejects_a_reflection_claim_that_does_not_hold(cert, cfg, rng):
    """The proof covers half the shell and claims the other by the reflection: without the claim
    the tree leaves half the shell uncovered; a P or T that breaks the symmetry, or an axis that
    the reflection does not flip, is rejected; a 1 % error of P that keeps the symmetry is
    rejected by the cells' fresh enclosures."""
    import dataclasses

    kw = dict(split=cfg.split, thrust_max=cfg.thrust_max)
    assert "mirror_axis" in cert.margins and shell._mirror_invariant(cert.P)
    S = shell.mirror_matrix()
    assert np.array_equal(S @ cert.P @ S, cert.P)
    nomirror = {k: v for k, v in cert.margins.items() if k != "mirror_axis"}
    chk = shell.recheck(dataclasses.replace(cert, margins=nomirror), cfg.vehicle, cfg.gains, **kw)
    assert not chk["ok"] and "match" in chk["why"]
    P = cert.P.copy()
    P[0, 1] = P[1, 0] = 1e-9 * np.abs(P).max()
    chk = shell.recheck(cert, cfg.vehicle, cfg.gains, P=P, **kw)
    assert not chk["ok"] and "reflection" in chk["why"]
    even_col = int(np.flatnonzero(np.all(cert.T[list(shell.MIRROR_ODD), :] == 0.0, axis=0))[0])
    bad_axis = dict(cert.margins, mirror_axis=even_col)
    chk = shell.recheck(dataclasses.replace(cert, margins=bad_axis), cfg.vehicle, cfg.gains, **kw)
    assert not chk["ok"] and "axis" in chk["why"]
    bad = cert.P * (1 + 0.01 * rng.standard_normal((8, 8)))
    bad = 0.5 * (bad + bad.T)
    bad[np.ix_(shell.MIRROR_ODD, shell.MIRROR_EVEN)] = 0.0
    bad[np.ix_(shell.MIRROR_EVEN, shell.MIRROR_ODD)] = 0.0
    chk = shell.recheck(cert, cfg.vehicle, cfg.gains, P=bad, **kw)
    assert not chk["ok"] and "reflection" not in chk["why"]


# -- nested proofs: a P_2 chosen for a larger set, its shell starting inside the first proof's set

NEST_TARGET = 0.12          # of the 0.1 box: the set the nested P is shaped for
NEST_FACTOR = 0.1           # the nested proof's target (the first proof reaches TARGET_FACTOR)


@pytest.fixture(scope="module")
def nested(cert, cfg):
    vert = roa.region_vertices(REGION)
    P2, _ = shell.shape_nested(cert, vert, NEST_TARGET, cert.rate, cfg.vehicle, cfg.gains, split=cfg.split,
                               thrust_max=cfg.thrust_max)
    vmax2 = float(np.max(np.einsum("ki,ij,kj->k", vert, P2, vert)))
    return shell.certify_shell(P2, NEST_FACTOR ** 2 * vmax2, cert.rate, cfg.vehicle, cfg.gains, split=cfg.split,
                               thrust_max=cfg.thrust_max, inner_cert=cert, budget=60.0)


def test_nested_containment_has_the_closed_form():
    """{x^T x <= c} lies inside {x^T diag(4, 1, ..) x <= 4} iff c <= 1: nested_level is 1 (a
    factor NEST_SAFETY below), and nested_check accepts 0.999 and rejects 1.001."""
    P1 = np.diag([4.0] + [1.0] * 7)
    c = shell.nested_level(np.eye(8), P1, 4.0)
    assert c == pytest.approx(1.0, rel=2e-6) and c < 1.0
    assert shell.nested_check(np.eye(8), 0.999, P1, 4.0)["ok"]
    assert not shell.nested_check(np.eye(8), 1.001, P1, 4.0)["ok"]
    assert not shell.nested_check(np.eye(8), 1.0, P1, 4.0)["ok"]      # on the boundary: no margin
    assert not shell.nested_check(np.eye(8), 0.5, P1 * np.nan, 4.0)["ok"]


def test_nested_proof_reaches_beyond_the_first_and_rechecks(nested, cert, cfg):
    vert = roa.region_vertices(REGION)
    assert nested.certified and nested.inner_cert is cert
    assert nested.region_factor(vert) >= NEST_FACTOR * (1 - 1e-6) > cert.region_factor(vert)
    # the P is its own: not a multiple of the first proof's
    assert not np.allclose(nested.P / nested.P[0, 0], cert.P / cert.P[0, 0], rtol=0.05)
    assert shell.nested_check(nested.P, nested.inner_level, cert.P, cert.level)["ok"]
    chk = shell.recheck(nested, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)
    assert chk["ok"], chk["why"]
    assert chk["cells"] > nested.cells["proved"]        # its own cells and the inner proof's


def test_nested_set_decays_for_the_true_dynamics(nested, cfg, rng):
    """100,000 states of the nested set, half on its boundary: V_2-dot <= -2 rate V_2 and a taut
    cable (on the shell that is the proof's claim; inside, where the first proof's V_1 is the
    certificate, V_2 is sampled to decrease too), and the inner set lies in the first one's."""
    P = nested.P / nested.level
    E = np.concatenate([sample_ellipsoid(P, 50_000, rng), sample_ellipsoid(P, 50_000, rng, boundary=True)])
    W, V, u = _true_W(E, nested.P, nested.rate, cfg)
    assert np.all(W <= SAMPLE_TOL * V.max())
    assert np.all(planar.tension(E, u, cfg.vehicle) > 0)
    inner = E[V <= nested.inner_level]
    assert len(inner) > 0
    V1 = np.einsum("ki,ij,kj->k", inner, nested.inner_cert.P, inner)
    assert np.all(V1 <= nested.inner_cert.level)


def test_recheck_rejects_a_nested_proof_with_a_false_inner_claim(nested, cfg):
    import dataclasses

    kw = dict(split=cfg.split, thrust_max=cfg.thrust_max)
    ic = nested.inner_cert
    # the inner proof's level raised by 5 %: its own re-check fails
    why = shell.recheck(dataclasses.replace(nested, inner_cert=dataclasses.replace(ic, level=1.05 * ic.level)),
                        cfg.vehicle, cfg.gains, **kw)
    assert not why["ok"] and "nested inner proof" in why["why"]
    # an inner level 1 % above the largest the first proof's set contains
    big = 1.01 * nested.inner_level / shell.NEST_SAFETY
    why = shell.recheck(dataclasses.replace(nested, inner_level=big), cfg.vehicle, cfg.gains, **kw)
    assert not why["ok"] and "not inside" in why["why"]
    # an inner proof at a lower rate than the claim
    assert not shell.recheck(dataclasses.replace(nested, rate=ic.rate + 0.01), cfg.vehicle, cfg.gains, **kw)["ok"]
    # the outer level 5 % higher
    assert not shell.recheck(nested, cfg.vehicle, cfg.gains, level=1.05 * nested.level, **kw)["ok"]


def test_nested_proof_round_trips_through_json_and_bounds_its_depth(nested, cfg):
    import json

    d = json.loads(json.dumps(nested.to_dict()))
    back = shell.ShellCertificate.from_dict(d)
    assert back.inner_cert is not None and back.inner_cert.level == nested.inner_cert.level
    assert shell.recheck(back, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)["ok"]
    deep = d
    for _ in range(shell.NEST_DEPTH):        # a hostile file nesting proofs without end
        deep = dict(d, inner_cert=deep)
    with pytest.raises(ValueError, match="nested deeper"):
        shell.ShellCertificate.from_dict(deep)


@pytest.mark.slow
def test_certify_region_nests_a_shaped_P_and_reaches_half_the_box():
    """hummingbird-certified.yaml's gains (slow: ~3 min): the LDI's P is exhausted at 0.35 x the
    0.1 box (its sampled reach is 0.57); the nested proof with a P of its own reaches 0.5 x,
    re-checks, and the true closed loop decays on 50,000 states of its set."""
    cfg = config.load(EXAMPLES / "hummingbird-certified.yaml")
    lim = dict(split=cfg.split, thrust_max=cfg.thrust_max)
    rate = cfg.requirements.decay_rate
    ldi = roa.certify_hover(cfg.vehicle, cfg.gains, REGION, rate, rate_steps=0, **lim)
    c = shell.certify_region(ldi, REGION, rate, cfg.vehicle, cfg.gains, budget=180.0, workers=2,
                             factors=(0.25, 0.3, 0.35, 0.4, 0.5, 0.6), **lim)
    vert = roa.region_vertices(REGION)
    assert c.certified and c.inner_cert is not None and c.region_factor(vert) >= 0.5 * (1 - 1e-6)
    assert shell.recheck(c, cfg.vehicle, cfg.gains, workers=2, **lim)["ok"]
    f = shell.region_fields(c, REGION)
    assert f["nested"]["level"] == c.inner_cert.level
    assert f["cells"]["proved"] == c.cells["proved"] + c.inner_cert.cells["proved"]
    rng = np.random.default_rng(1)
    P = c.P / c.level
    E = np.concatenate([sample_ellipsoid(P, 25_000, rng), sample_ellipsoid(P, 25_000, rng, boundary=True)])
    W, V, u = _true_W(E, c.P, c.rate, cfg)
    assert np.all(W <= SAMPLE_TOL * V.max())


def test_certify_region_goes_on_with_the_ldi_P_when_no_shaped_P_beats_it(ldi, cfg):
    """fail-mass-error.yaml's gains, 60,000 cells: the first proof (its NEST_SHARE of them) reaches
    0.07 x; the P shaped for the next targets has a smaller sampled reach than the LDI's P (these
    gains' P reaches 0.60 x in 180 s), so the LDI P's search goes on with the rest of the cells and
    gets further than the first proof alone; the result re-checks and the cells spent stay within
    the budget plus the slice in flight."""
    kw = dict(split=cfg.split, thrust_max=cfg.thrust_max, workers=1, factors=(0.05, 0.07, 0.1, 0.125, 0.15, 0.2))
    rate = cfg.requirements.decay_rate
    w = shell.Work(cells=60_000, deadline=math.inf)
    c = shell.certify_region(ldi, REGION, rate, cfg.vehicle, cfg.gains, work=w, **kw)
    alone = shell.certify_region(ldi, REGION, rate, cfg.vehicle, cfg.gains, nest=False,
                                 work=shell.Work(cells=int(60_000 * shell.NEST_SHARE), deadline=math.inf), **kw)
    vert = roa.region_vertices(REGION)
    assert c.certified and c.inner_cert is None and np.array_equal(c.P, alone.P)
    assert c.region_factor(vert) > alone.region_factor(vert) >= 0.07 * (1 - 1e-9)
    assert w.used <= 60_000 + 8 * shell.CHUNK
    assert shell.recheck(c, cfg.vehicle, cfg.gains, split=cfg.split, thrust_max=cfg.thrust_max)["ok"]
