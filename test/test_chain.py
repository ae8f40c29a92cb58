"""General chains (docs/conventions.md) checked against independent facts: the three-link chain is Purcell's
swimmer (its exact values), spring energy balance, agreement with long DOP853 transients,
small-amplitude theory, stiffness-time scaling, the reverse-and-mirror symmetry, refusals.
"""
import numpy as np
import pytest

from passive_swimmer_ros.optimize import optimize_gait
from passive_swimmer_ros.optimize.problem import FullyActuatedProblem, PassiveProblem
from passive_swimmer_ros.parameters import MAX_FOURIER_ORDER, MAX_WAYPOINTS
from passive_swimmer_ros.physics import (TransferMatrix, ccf, evaluate_chain, fourier,
                                         make_chain, make_frame, make_swimmer, passive_cycle_from_drives,
                                         resolve_swimmer, simulate_chain_transient, swimmer_from_definition)

PURCELL = make_swimmer('purcell')
CHAIN3 = make_chain((1 / 3, 1 / 3, 1 / 3), passive=[2], stiffness=0.01)
FOUR = make_chain(4, passive=[2, 3], stiffness=[0.01, 0.02])
FIVE = make_chain(5, passive=[2, 4], stiffness=0.01)


def test_three_link_chain_is_purcell_exactly():
    A = CHAIN3.connection(np.zeros(2))
    np.testing.assert_allclose(-A, [[0, 0], [-1 / 18, -1 / 18], [7 / 27, -7 / 27]], atol=1e-15)
    np.testing.assert_allclose(CHAIN3.metric(np.zeros(2)), np.array([[16, 11], [11, 16]]) / 2187, rtol=1e-13)
    assert ccf(CHAIN3, np.zeros(2), 'middle')[0] == pytest.approx(-5 / 243, rel=1e-12)
    r = np.random.default_rng(3).uniform(-2, 2, (30, 2))
    np.testing.assert_allclose(CHAIN3.local(r, True).dA, PURCELL.local(r, True).dA, atol=1e-15)
    c = [0.1, 0.9, 0.4, 0.2, -0.1]
    a, b = evaluate_chain(CHAIN3, c, 2.5), evaluate_chain(PURCELL, c, 2.5)
    np.testing.assert_allclose(a.displacement, b.displacement, atol=1e-15)
    assert a.energy == pytest.approx(b.energy, rel=1e-13)
    ra, rb = optimize_gait(CHAIN3, 'speed', fourier_order=2), optimize_gait(PURCELL, 'speed', fourier_order=2)
    assert ra.success and rb.success
    assert ra.evaluation.speed == pytest.approx(rb.evaluation.speed, rel=1e-10)
    assert ra.period == pytest.approx(rb.period, rel=1e-8)


def test_transfer_matrix_1x1_is_the_first_order_high_pass():
    s = 1j * np.array([0.01, 0.3, 7.0])
    tp = TransferMatrix.of(PURCELL)
    np.testing.assert_allclose(tp(s)[:, 0, 0], s / (tp.C_eq * s + tp.K_eq), rtol=1e-13)
    assert tp.corner_frequency == pytest.approx(tp.corner_frequencies[0], rel=1e-13)
    tm = TransferMatrix.of(FOUR)
    assert tm(1j)[...].shape == (2, 1)
    # high-frequency limit -M_pp^-1 M_pa, zero frequency 0 (the springs hold the joints)
    np.testing.assert_allclose(tm(1e9j), -np.linalg.solve(tm.M_pp, tm.M_pa), rtol=1e-6)
    assert np.abs(tm(1e-9j)).max() < 1e-6
    assert set(tm.bode([0.1, 1.0])) == {'alpha1->alpha2', 'alpha1->alpha3'}


def test_one_evaluate_for_every_form_of_a_gait():
    """Drives by joint or in driven-joint order, one mapping of every joint for a fully actuated gait."""
    c1, c2 = [0.1, 0.8, 0.2, 0.0, 0.3], [0.0, 0.1, 0.5]
    a = evaluate_chain(PURCELL, {1: c1}, 1.3)
    b = evaluate_chain(PURCELL, c1, 1.3)
    np.testing.assert_array_equal(a.displacement, b.displacement)
    assert a.model == 'exact' and a.driven == (0,) and list(a.drive_coefficients) == ['1']
    assert a.coefficients.shape == (2, 5) and list(a.passive_coefficients) == ['2']
    fa = evaluate_chain(PURCELL, {1: c1}, 1.3, {2: c2})
    assert fa.model == 'prescribed' and not fa.passive and list(fa.drive_coefficients) == ['1', '2']
    for drives, prescribed in (({1: c1, 2: c2}, {}), ({1: c1}, [c2]), (c1, c2)):
        ev = evaluate_chain(PURCELL, drives, 1.3, prescribed)
        np.testing.assert_array_equal(ev.displacement, fa.displacement)
    ev = evaluate_chain(FOUR, {'1': c1, '2': c2, '3': c2}, 1.3, {})
    assert ev.model == 'prescribed' and ev.drive_coefficients['3'][:3] == pytest.approx(c2)
    with pytest.raises(ValueError, match='joint 2 is passive'):
        evaluate_chain(PURCELL, {1: c1, 2: c2}, 1.3)


def test_shapes_and_exact_derivatives_of_a_five_link_chain():
    r = np.random.default_rng(4).uniform(-1.5, 1.5, (7, 4))
    geo = FIVE.local(r, derivatives=True)
    assert geo.A.shape == (7, 3, 4) and geo.M.shape == (7, 4, 4)
    assert np.linalg.eigvalsh(geo.M).min() > 0
    h = 1e-6
    for m in range(4):
        e = np.zeros(4)
        e[m] = h
        np.testing.assert_allclose(geo.dA[:, m], (FIVE.connection(r + e) - FIVE.connection(r - e)) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(geo.dM[:, m], (FIVE.metric(r + e) - FIVE.metric(r - e)) / (2 * h), atol=1e-9)
    # the Pfaffian null space: zero net wrench for xi = -A r_dot
    rd = np.random.default_rng(5).normal(size=r.shape)
    xi = FIVE.body_velocity(r, rd)
    w = np.einsum('nij,nj->ni', FIVE.pfaffian(r), np.concatenate([xi, rd], -1))
    assert np.abs(w).max() < 1e-14


@pytest.mark.parametrize('sw, drives', [(FOUR, {1: [0.1, 0.9, 0.4, 0.2, -0.1]}),
                                        (FIVE, {1: [0, 0.8, 0.0], 3: [0.1, 0.0, 0.7]})], ids=['four', 'five'])
def test_driven_work_equals_dissipation_and_spring_work_vanishes(sw, drives):
    ev = evaluate_chain(sw, drives, 3.0)
    assert ev.energy_driven == pytest.approx(ev.energy, rel=1e-10)
    p = list(sw.passive_joints)
    spring = np.mean(np.sum(-sw.stiffness_vector * ev.r[:, p] * ev.r_dot[:, p], axis=1)) * ev.period
    assert abs(spring) < 1e-12 * ev.energy
    np.testing.assert_allclose(sw.passive_rates(ev.r, ev.r_dot[:, list(sw.driven_joints)]), ev.r_dot[:, p], atol=1e-10)


@pytest.mark.parametrize('sw, drives', [(FOUR, [[0.1, 0.9, 0.4, 0.2, -0.1]]),
                                        (FIVE, [[0, 0.8, 0.0], [0.1, 0.0, 0.7]])], ids=['four', 'five'])
def test_limit_cycle_is_the_attracting_periodic_orbit_of_the_exact_ode(sw, drives):
    """The harmonic-balance cycle is, at every sample, one DOP853 period of the exact passive ODE
    started on it; and it attracts: a 0.2 rad perturbation shrinks every period and the transient
    lands on the cycle (same facts as an 80-cycle transient from rest, at a tenth of the cost).
    """
    T = 3.0
    p = list(sw.passive_joints)
    pc = passive_cycle_from_drives(sw, drives, T, 128)
    y0 = pc.passive[0]
    _, r = simulate_chain_transient(sw, drives, T, cycles=1, passive_0=y0, points_per_cycle=128, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(r[:-1][:, p], pc.passive, atol=1e-10)
    _, r = simulate_chain_transient(sw, drives, T, cycles=8, passive_0=y0 + 0.2, points_per_cycle=1, rtol=1e-11,
                                    atol=1e-13)
    d = np.abs(r[:, p] - y0).max(axis=1)          # distance from the cycle at each period boundary
    assert np.all(np.diff(d) < 0) and d[-1] < 1e-8


def test_linear_prediction_error_falls_like_amplitude_squared_two_passive_joints():
    T = 2 * np.pi / TransferMatrix.of(FOUR).corner_frequencies[0]
    p = list(FOUR.passive_joints)
    rel = []
    for amp in (0.1, 0.2, 0.4):
        exact = evaluate_chain(FOUR, {1: [0, 0, amp]}, T).r[:, p]
        lin = evaluate_chain(FOUR, {1: [0, 0, amp]}, T, linear=True).r[:, p]
        rel.append(np.abs(exact - lin).max() / np.abs(exact).max())
    assert rel[1] / rel[0] == pytest.approx(4, rel=0.1)
    assert rel[2] / rel[1] == pytest.approx(4, rel=0.15)


def test_stiffness_scaling_of_the_speed_optimum():
    """Every stiffness times c: the same gait in k t, so the optimal period / c and speed x c."""
    sw = make_chain(4, passive=[2, 3], stiffness=0.01)
    a = optimize_gait(sw, 'speed', fourier_order=2)
    b = optimize_gait(sw.scaled_stiffness(3.0), 'speed', fourier_order=2)
    assert a.success and b.success
    assert b.period == pytest.approx(a.period / 3, rel=2e-3)
    assert b.evaluation.forward_speed == pytest.approx(3 * a.evaluation.forward_speed, rel=1e-4)


def test_reversed_and_mirrored_chain_moves_as_the_symmetry_says():
    """Reverse the link order and mirror: joint j becomes joint N - j with the same angle, so the same
    drive on the mirrored joint gives the mirrored passive response and the displacement
    (x, y, theta) -> (-x, y, -theta) in com-mean (the heading turns by pi, the mirror flips y).
    """
    lengths, ks = (0.3, 0.2, 0.25, 0.25), (0.01, 0.03)
    sw = make_chain(lengths, passive=[2, 3], stiffness=ks)
    rev = make_chain(lengths[::-1], passive=[2, 1], stiffness=ks)
    c = [0.2, 0.9, 0.3, -0.1, 0.2]
    a = evaluate_chain(sw, {1: c}, 2.0)
    b = evaluate_chain(rev, {3: c}, 2.0)
    np.testing.assert_allclose(b.r, a.r[:, ::-1], atol=1e-12)
    np.testing.assert_allclose(b.displacement, a.displacement * [-1, 1, -1], atol=1e-13)
    assert b.energy == pytest.approx(a.energy, rel=1e-12)


def test_exact_gradients_for_chains():
    h = 1e-6
    for problem, x in ((PassiveProblem(FOUR, 'speed', fourier_order=2, waypoints=48),
                        np.array([0.1, 0.3, 1.2, 0.2, -0.3, np.log(4.0)])),
                       (PassiveProblem(FIVE, 'efficiency', fourier_order=1, waypoints=48, frame='middle'),
                        np.array([0.1, 0.3, 1.2, 0.0, -0.5, 0.4, np.log(3.0)])),
                       (FullyActuatedProblem(FOUR, fourier_order=1, waypoints=48),
                        np.array([0.1, 0.8, 0.0, 0.0, 0.1, 0.7, 0.1, -0.6, 0.2]))):
        o = problem.evaluate(x)
        fd = np.array([(problem.evaluate(x + h * e)['f'] - problem.evaluate(x - h * e)['f']) / (2 * h)
                       for e in np.eye(x.size)])
        assert np.abs(fd - o['df']).max() < 1e-6 * np.abs(fd).max()


def test_optimum_reports_chain_keys_and_respects_per_joint_limits():
    lim = [2.0, 1.0, 1.0]
    r = optimize_gait(FOUR, 'speed', fourier_order=2, joint_limit=lim)
    assert r.success, r.message
    d = r.to_dict()
    assert d['joint_names'] == ['alpha1', 'alpha2', 'alpha3']
    assert set(d['drive_coefficients']) == {'1'} and set(d['passive_coefficients']) == {'2', '3'}
    assert len(d['max_abs_alpha']) == 3 and np.all(np.array(d['max_abs_alpha']) <= np.array(lim) + 2e-3)
    assert d["forward_speed"] * d["period"] == pytest.approx(abs(d["displacement"][0]))
    assert d['net_speed'] == d['speed'] and d['frame'] == 'com-mean'
    fa = optimize_gait(FOUR, 'fully-actuated', fourier_order=2)
    assert fa.success, fa.message
    # every joint free: at least as much progress per metric path length as the passive optimum
    ev = r.evaluation
    assert fa.extra['displacement_per_path_length'] >= ev.forward_displacement / ev.path_length
    assert fa.extra['net_translation'] >= abs(fa.extra['g_x_signed'])


def test_presets_and_definitions():
    assert resolve_swimmer('purcell') == PURCELL
    for name, driven in (('four_link_j1', (0,)), ('four-link-j2', (1,)), ('five_link_j1_j3', (0, 2))):
        assert resolve_swimmer(name).driven_joints == driven
    text = 'links: 4\njoints: [driven, {passive: {stiffness: 0.02}}, driven]\n'
    sw = resolve_swimmer(text)
    assert sw.link_lengths == (0.25,) * 4 and sw.joints == (None, 0.02, None)


@pytest.mark.parametrize('build, word', [
    (lambda: make_chain([1.0]), 'N >= 2'),
    (lambda: make_chain([0.5, -0.5]), 'link_lengths'),
    (lambda: make_chain(3, passive=[1, 2]), 'driven'),
    (lambda: make_chain(3, passive=[2], stiffness=-1), 'stiffness'),
    (lambda: make_chain(3, passive=[4]), 'joint 4'),
    (lambda: swimmer_from_definition({'links': 3, 'joints': ['driven', 'driven'], 'colour': 'red'}), 'unknown key'),
    (lambda: swimmer_from_definition({'links': 3, 'joints': ['driven', {'passive': {'k': 1}}]}), 'stiffness'),
    (lambda: swimmer_from_definition({'links': 3, 'joints': ['driven']}), 'one entry per joint'),
    (lambda: make_frame(FOUR, 'middle'), 'odd number of links'),
    (lambda: make_frame(FOUR, 'min-perturbation'), '2-D shape spaces'),
    (lambda: evaluate_chain(FOUR, {1: [0, 0, 3.5]}, 1.0), 'MAX_JOINT_ANGLE'),
    (lambda: evaluate_chain(FOUR, {1: [0, 0, 1.0]}, 1e-7), 'PERIOD_RANGE'),
    (lambda: evaluate_chain(FOUR, {1: [0, 0, 1.0]}, 1.0, waypoints=MAX_WAYPOINTS + 1), 'MAX_WAYPOINTS'),
    (lambda: evaluate_chain(FOUR, {2: [0, 0, 1.0]}, 1.0), 'passive'),
    (lambda: evaluate_chain(FOUR, {1: [0] * (2 * MAX_FOURIER_ORDER + 3)}, 1.0), 'MAX_FOURIER_ORDER'),
    (lambda: optimize_gait(FOUR, 'speed', fourier_order=MAX_FOURIER_ORDER + 1), 'MAX_FOURIER_ORDER'),
    (lambda: optimize_gait(FOUR.fully_actuated(), 'speed'), 'passive joint'),
    (lambda: optimize_gait(FOUR, 'speed', joint_limit=[1.0, 1.0]), 'joint_limit'),
])
def test_bad_definitions_and_inputs_are_refused(build, word):
    with pytest.raises(ValueError, match=word):
        build()


def test_fourier_order_beyond_eight_allowed():
    c = np.zeros(2 * 12 + 1)
    c[2], c[-1] = 0.8, 0.05
    ev = evaluate_chain(FOUR, {1: c}, 2.0)
    assert ev.coefficients.shape == (3, 25)
    np.testing.assert_allclose(fourier.sample(c, ev.r.shape[0])[0], ev.r[:, 0], atol=1e-14)


def test_middle_driven_symmetric_chain_swims_sideways_only():
    """Reverse + mirror symmetry of the middle-driven four-link chain: g_x = g_theta = 0 for every
    drive; g_y vanishes for a half-wave-symmetric drive only (an even harmonic makes it swim sideways).
    """
    from passive_swimmer_ros.analysis.chains import middle_drive_motion
    rows = middle_drive_motion()
    for rw in rows:
        gx, gy, gt = rw['displacement']
        assert abs(gx) < 1e-12 and abs(gt) < 1e-12
        symmetric = rw['drive'][3] == 0 and rw['drive'][4] == 0
        assert (abs(gy) < 1e-12) if symmetric else (abs(gy) > 1e-5)


def test_fast_large_drive_limit_cycle_by_damping_or_continuation_in_the_drive_size(monkeypatch):
    """A drive plain Newton cannot start from the linear guess (the speed optimum of a short-tailed
    Purcell swimmer at the period bound) is solved by the damped iteration from that guess, on the
    same cycle as the continuation in the drive size, not by ~30 s of shooting; the result maps to
    itself under one DOP853 period of the exact passive ODE.
    """
    from scipy.integrate import solve_ivp

    from passive_swimmer_ros.physics import passive
    from passive_swimmer_ros.physics.passive import DRIVE_CONTINUATION, LimitCycleError, _chain_rhs, _newton
    sw = make_swimmer('purcell', link_lengths=(0.5, 0.35, 0.15))
    c = np.array([0.0733, 0.5897, 1.2373, -0.4275, 0.6075, -0.0946, -0.0049, 0.0908, 0.2652])
    T = 0.01736
    phi, dphi = fourier.basis(4, 128)
    ra, rap, kappa = phi @ c[:, None], dphi @ c[:, None], sw.stiffness_vector * T
    damped = _newton(sw, ra, rap, kappa)
    guess = None
    for s in DRIVE_CONTINUATION:
        guess = _newton(sw, s * ra, s * rap, kappa, guess).passive
    np.testing.assert_allclose(damped.passive, _newton(sw, ra, rap, kappa, guess).passive, atol=1e-12)
    monkeypatch.setattr(passive, 'MAX_STEP', np.inf)       # undamped: full Newton steps
    monkeypatch.setattr(passive, 'LINE_SEARCH_HALVINGS', 0)
    with pytest.raises(LimitCycleError):
        _newton(sw, ra, rap, kappa)
    monkeypatch.undo()
    pc = passive_cycle_from_drives(sw, c, T, 128)
    assert pc.iterations > 0 and pc.residual < 1e-10
    fine = passive_cycle_from_drives(sw, c, T, 256)
    np.testing.assert_allclose(fine.passive[::2], pc.passive, atol=1e-5)    # converging in the phases
    y0 = fine.passive[0]
    sol = solve_ivp(_chain_rhs(sw, np.atleast_2d(c), T), (0, T), y0, method='DOP853', rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(sol.y[:, -1], y0, atol=1e-6)


def test_free_tail_driven_hard_and_fast_reaches_the_attracting_orbit():
    """A six-link chain, joints 1-4 driven near the joint limit at a tenth of the corner period, its
    nearly free tail (k T = 2e-4) has several periodic orbits: Newton's method from the linear
    prediction does not converge, the continuation in the drive size reaches a repelling orbit
    (refused: Floquet multiplier > 1), and passive_cycle returns the attracting one (by the
    pseudo-transient iteration from rest): one DOP853 period of the exact ODE maps it to itself at
    every sample, and a 0.3 rad perturbation shrinks 1000-fold in one period.
    """
    from scipy.integrate import solve_ivp

    from passive_swimmer_ros.physics.passive import (DRIVE_CONTINUATION, SOLVES, LimitCycleError, _chain_rhs,
                                                     _newton, passive_cycle)
    sw = make_chain(6, passive=[5], stiffness=0.01)
    c = np.array([[0, 0.01, 0, -0.08, 0.08, -0.81, -1.82, -0.12, 0], [0, 0, 0, 0.02, -0.02, -1.71, 1.04, -0.03, 0.01],
                  [-0.15, -0.23, -0.19, -0.02, -0.18, -0.81, 1.66, 0.12, -0.03],
                  [0.05, -1.76, -0.63, -0.06, -0.01, 0.21, -0.14, 0.01, -0.02]])
    T, n = 0.0224, 200
    phi, dphi = fourier.basis(4, n)
    ra, rap, kappa = phi @ c.T, dphi @ c.T, sw.stiffness_vector * T
    with pytest.raises(LimitCycleError, match='no convergence|stagnated'):
        _newton(sw, ra, rap, kappa)
    with pytest.raises(LimitCycleError, match='repelling'):     # the branch grown from a small drive loses stability
        guess = None
        for s in DRIVE_CONTINUATION + (1.0,):
            guess = _newton(sw, s * ra, s * rap, kappa, guess).passive
    before = SOLVES['pseudo-transient']
    pc = passive_cycle(sw, ra, rap, kappa)
    assert SOLVES['pseudo-transient'] == before + 1 and pc.multiplier < 1e-2
    rp = pc.passive
    rhs = _chain_rhs(sw, c, T)
    sol = solve_ivp(rhs, (0, T), rp[0], method='DOP853', rtol=1e-10, atol=1e-12, dense_output=True)
    np.testing.assert_allclose(sol.sol(fourier.phases(n) * T)[0], rp[:, 0], atol=2e-6)
    kick = solve_ivp(rhs, (0, T), rp[0] + 0.3, method='DOP853', rtol=1e-10, atol=1e-12)
    assert abs(kick.y[0, -1] - rp[0, 0]) < 3e-4


def test_floquet_multiplier_of_a_limit_cycle_matches_the_exact_period_map():
    """The multiplier from the block Jacobian = the derivative of the DOP853 period map (finite
    difference) for one passive joint, and the spectral radius of its Jacobian for two.
    """
    from scipy.integrate import solve_ivp

    from passive_swimmer_ros.physics.passive import _chain_rhs
    for sw, drives, T in ((CHAIN3, [[0, 0.8, 0.9]], 0.8), (FOUR, [[0.1, 0.9, 0.4, 0.2, -0.1]], 1.0)):
        pc = passive_cycle_from_drives(sw, drives, T, 128)
        rhs = _chain_rhs(sw, np.atleast_2d(drives), T)
        y0, h, P = pc.passive[0], 1e-5, pc.passive.shape[-1]
        cols = []
        for q in range(P):
            e = np.zeros(P)
            e[q] = h
            ends = [solve_ivp(rhs, (0, T), y0 + sgn * e, method='DOP853', rtol=1e-12, atol=1e-14).y[:, -1]
                    for sgn in (1, -1)]
            cols.append((ends[0] - ends[1]) / (2 * h))
        exact = float(np.max(np.abs(np.linalg.eigvals(np.array(cols).T))))
        assert 0 < exact < 1
        np.testing.assert_allclose(pc.multiplier, exact, rtol=1e-3)


def test_derivatives_with_respect_to_some_joints_are_those_of_every_joint():
    """Swimmer.local(r, derivatives=<joints>) (the Newton's passive-joint derivatives) = the rows of
    the full derivatives; a limit cycle's geometry carries every derivative (computed on first use).
    """
    r = np.random.default_rng(5).uniform(-1.5, 1.5, (2, 9, 4))
    full = FIVE.local(r, True)
    for wrt in ([1, 3], [3], (2, 0)):
        part = FIVE.local(r, wrt)
        assert part.wrt == tuple(wrt)
        np.testing.assert_array_equal(part.M, full.M)
        np.testing.assert_allclose(part.dA, full.dA[..., list(wrt), :, :], rtol=0, atol=1e-15)
        np.testing.assert_allclose(part.dM, full.dM[..., list(wrt), :, :], rtol=0, atol=1e-15)
    assert FIVE.local(r, range(4)).wrt is None and FIVE.local(r, []).dM is None
    pc = passive_cycle_from_drives(FIVE, [[0, 0.8, 0.3], [0.1, 0.5, -0.2]], 2.0, 64)
    assert pc.local.wrt == (1, 3)
    geo = pc.geometry
    assert geo.wrt is None
    np.testing.assert_array_equal(geo.dM, FIVE.local(pc.r, True).dM)
    np.testing.assert_array_equal(geo.M, pc.local.M)
