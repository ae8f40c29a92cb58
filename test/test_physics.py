"""Physics core checked against independent facts: the exact values of docs/conventions.md, symmetries,
conservation, convergence, approximations vs the exact solution.
"""
import numpy as np
import pytest

from passive_swimmer_ros.physics import (TransferMatrix, ccf, evaluate_chain, fourier, make_frame, make_swimmer,
                                         net_displacement, passive_cycle_from_drives, simulate_chain_transient)
from passive_swimmer_ros.physics.reconstruction import conjugate, trajectory

PURCELL = make_swimmer('purcell')
TLINK = make_swimmer('tlink')


def grid(n=9, ext=2.0):
    g = np.linspace(-ext, ext, n)
    return np.stack(np.meshgrid(g, g, indexing='ij'), -1).reshape(-1, 2)


# ---------------------------------------------------------------- exact values (docs/conventions.md)
def test_exact_values_at_origin():
    A = PURCELL.connection(np.zeros(2))
    np.testing.assert_allclose(-A, [[0, 0], [-1 / 18, -1 / 18], [7 / 27, -7 / 27]], atol=1e-15)
    np.testing.assert_allclose(PURCELL.metric(np.zeros(2)), np.array([[16, 11], [11, 16]]) / 2187, rtol=1e-13)
    assert ccf(PURCELL, np.zeros(2), 'middle')[0] == pytest.approx(-5 / 243, rel=1e-12)


def test_bad_definitions_raise_clear_errors():
    for kw, word in [(dict(kind='eel'), 'swimmer'), (dict(link_lengths=(1, -1, 1)), 'link_lengths'),
                     (dict(drag_ratio=0), 'drag_ratio'), (dict(stiffness=-1), 'stiffness'),
                     (dict(link_lengths=(1, 1)), 'link_lengths')]:
        with pytest.raises(ValueError, match=word):
            make_swimmer(**kw)


def test_pfaffian_nullspace_gives_zero_net_wrench():
    r = grid(5)
    rd = np.random.default_rng(0).normal(size=r.shape)
    for sw in (PURCELL, TLINK):
        xi = sw.body_velocity(r, rd)
        wrench = np.einsum('nij,nj->ni', sw.pfaffian(r), np.concatenate([xi, rd], -1))
        assert np.abs(wrench).max() < 1e-14


def test_metric_symmetric_positive_definite():
    for sw in (PURCELL, TLINK):
        M = sw.metric(grid(15, 3.0))
        np.testing.assert_allclose(M, np.swapaxes(M, -1, -2), atol=1e-16)
        assert np.linalg.eigvalsh(M).min() > 0


def test_power_equals_sum_of_link_dissipation():
    """P = r_dot^T M r_dot equals the drag power summed over links (independent computation)."""
    rng = np.random.default_rng(1)
    for sw in (PURCELL, TLINK):
        r = rng.uniform(-1.5, 1.5, (20, 2))
        rd = rng.normal(size=(20, 2))
        P_metric = np.einsum('ni,nij,nj->n', rd, sw.metric(r), rd)
        xi = sw.body_velocity(r, rd)
        h = 1e-6
        q0, q1 = sw.link_poses(r - h * rd), sw.link_poses(r + h * rd)
        dq = (q1 - q0) / (2 * h)          # link pose rates in the body frame
        q = sw.link_poses(r)
        P_links = np.zeros(len(r))
        for i, length in enumerate(sw.link_lengths):
            x, y, th = q[:, i, 0], q[:, i, 1], q[:, i, 2]
            vx = xi[:, 0] - xi[:, 2] * y + dq[:, i, 0]
            vy = xi[:, 1] + xi[:, 2] * x + dq[:, i, 1]
            w = xi[:, 2] + dq[:, i, 2]
            vt = np.cos(th) * vx + np.sin(th) * vy
            vn = -np.sin(th) * vx + np.cos(th) * vy
            c, k = sw.drag_coefficient, sw.drag_ratio
            P_links += c * length * (vt ** 2 + k * vn ** 2 + k * length ** 2 / 12 * w ** 2)
        np.testing.assert_allclose(P_metric, P_links, rtol=1e-7)


def test_shape_derivatives_match_finite_differences():
    r = np.array([[0.7, -0.4], [-1.2, 0.9]])
    h = 1e-6
    for sw in (PURCELL, TLINK):
        geo = sw.local(r, derivatives=True)
        for m in range(2):
            e = np.zeros(2)
            e[m] = h
            dA = (sw.connection(r + e) - sw.connection(r - e)) / (2 * h)
            dM = (sw.metric(r + e) - sw.metric(r - e)) / (2 * h)
            np.testing.assert_allclose(geo.dA[:, m], dA, atol=1e-9)
            np.testing.assert_allclose(geo.dM[:, m], dM, atol=1e-10)


def test_purcell_symmetries():
    r = grid(7, 1.8)
    A, Am = PURCELL.connection(r), PURCELL.connection(-r)
    # mirror about the body x axis: (alpha1, alpha2) -> -(alpha1, alpha2), (vx, vy, w) -> (vx, -vy, -w)
    np.testing.assert_allclose(Am, -np.diag([1, -1, -1]) @ A, atol=1e-15)
    # front-back mirror (equal links): alpha1 <-> alpha2, (vx, vy, w) -> (-vx, vy, -w)
    P = np.array([[0, 1], [1, 0]])
    np.testing.assert_allclose(PURCELL.connection(r[:, ::-1]), np.diag([-1, 1, -1]) @ A @ P, atol=1e-15)
    np.testing.assert_allclose(PURCELL.metric(r[:, ::-1]), P @ PURCELL.metric(r) @ P, atol=1e-16)
    D, Dm, Ds = (ccf(PURCELL, x, 'middle') for x in (r, -r, r[:, ::-1]))
    np.testing.assert_allclose(Dm[:, 0], D[:, 0], atol=1e-14)      # x-CCF even
    np.testing.assert_allclose(Ds[:, 0], D[:, 0], atol=1e-14)      # and swap-symmetric


def test_tlink_ccf_has_two_peaks_along_alpha1_axis():
    """Paper: the T-link x-CCF is higher toward the edges of the shape space than at the centre."""
    a = np.linspace(-2.5, 2.5, 101)
    for frame in ('com-mean', 'min-perturbation'):
        D = ccf(TLINK, np.stack([a, 0 * a], -1), frame)[:, 0]
        centre = D[50]
        left, right = np.argmax(D[:50]), 51 + np.argmax(D[51:])
        assert D[left] > 2 * centre and D[right] > 2 * centre
        assert a[left] < -1.0 and a[right] > 1.0
        assert D[right] > D[right + 5] and D[left] > D[left - 5]   # real interior peaks


def test_ccf_covariance_in_other_frames():
    """D(-A_f) from the covariance law equals the curvature of A_f by finite differences."""
    r = np.array([0.6, -0.3])
    h = 1e-5
    for sw in (PURCELL, TLINK):
        for name in ('com-mean', 'min-perturbation'):
            f = make_frame(sw, name)
            d1 = (f.connection(r + [h, 0]) - f.connection(r - [h, 0])) / (2 * h)
            d2 = (f.connection(r + [0, h]) - f.connection(r - [0, h])) / (2 * h)
            A = f.connection(r)
            a1, a2 = A[:, 0], A[:, 1]
            fd = -(d1[:, 1] - d2[:, 0]) + np.array([a1[1] * a2[2] - a2[1] * a1[2],
                                                    a2[0] * a1[2] - a1[0] * a2[2], 0])
            np.testing.assert_allclose(ccf(sw, r, f), fd, atol=2e-6)


def test_min_perturbation_frame_reduces_connection_magnitude():
    r = grid(21, 2.0)
    for sw in (PURCELL, TLINK):
        norms = {n: np.mean(make_frame(sw, n).connection(r)[:, 2] ** 2) for n in ('middle', 'min-perturbation')}
        assert norms['min-perturbation'] < 0.2 * norms['middle']


# ---------------------------------------------------------------- reconstruction
def test_reconstruction_matches_matrix_exponential_for_constant_twist():
    from scipy.linalg import expm
    xi = np.tile([0.3, -0.2, 1.1], (16, 1))
    X = np.array([[0, -1.1, 0.3], [1.1, 0, -0.2], [0, 0, 0]])
    np.testing.assert_allclose(net_displacement(xi)[:2], expm(X)[:2, 2], atol=1e-14)


def test_reconstruction_agrees_with_ode_integration():
    from scipy.integrate import solve_ivp
    c1, c2 = [0.2, 1.0, 0.3, 0.1, -0.2], [-0.1, 0.2, 1.1, 0.0, 0.3]
    def rhs(t, y):
        a1, d1 = fourier.evaluate_at(c1, t)
        a2, d2 = fourier.evaluate_at(c2, t)
        xi = TLINK.body_velocity(np.array([a1, a2]), np.array([d1, d2]))
        c, s = np.cos(y[2]), np.sin(y[2])
        return [c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2]]
    sol = solve_ivp(rhs, (0, 1), [0, 0, 0], method='DOP853', rtol=1e-12, atol=1e-14)
    ev = evaluate_chain(TLINK, c1, 1.0, c2, frame='middle', waypoints=128)
    np.testing.assert_allclose(ev.displacement_middle, sol.y[:, -1], atol=1e-11)


def test_displacement_converges_with_resolution():
    """Spectral convergence: 32 waypoints agree with 512 to 1e-6 (relative), 64 to 1e-12 (absolute)."""
    c = [0.1, 0.3, 1.5, 0.2, -0.3]
    ref = evaluate_chain(PURCELL, c, 3.0, waypoints=512).displacement
    errs = [np.abs(evaluate_chain(PURCELL, c, 3.0, waypoints=n).displacement - ref).max() for n in (16, 24, 32, 64)]
    assert errs[0] > errs[2]
    assert errs[2] < 1e-6 * np.abs(ref).max()
    assert errs[3] < 1e-12


def test_ccf_integral_over_small_loop_approximates_exact_displacement():
    """Counter-clockwise circle of radius rho about r0: g ~ integral of D(-A) over the disk.

    Absolute error O(rho^3) (next BCH term and the start-point dependence), so the relative
    error halves with rho.
    """
    r0 = np.array([0.4, 0.25])
    for sw in (PURCELL, TLINK):
        errs = []
        for rho in (0.08, 0.04):
            ev = evaluate_chain(sw, [r0[0], rho, 0], 1.0, [r0[1], 0, rho], frame='middle')
            # integrate D over the disk (polar quadrature)
            rr, tt = np.meshgrid(np.linspace(0, rho, 40)[1:] - rho / 78, np.linspace(0, 2 * np.pi, 64, endpoint=False))
            pts = r0 + np.stack([rr * np.cos(tt), rr * np.sin(tt)], -1)
            D = ccf(sw, pts, 'middle')
            integral = (D * rr[..., None]).sum((0, 1)) * (rho / 39) * (2 * np.pi / 64)
            errs.append(np.abs(ev.displacement_middle[:2] - integral[:2]).max() / np.abs(integral[:2]).max())
        assert errs[1] < 0.02
        assert errs[1] < errs[0] / 1.8        # relative error first order in the loop size


def test_trajectory_matches_ode_at_every_sample():
    from scipy.integrate import solve_ivp
    c1, c2 = [0, 1.0, 0], [0, 0, 1.0]
    n = 64
    a1, d1 = fourier.sample(c1, n)
    a2, d2 = fourier.sample(c2, n)
    xi = PURCELL.body_velocity(np.stack([a1, a2], -1), np.stack([d1, d2], -1))
    def rhs(t, y):
        b1, e1 = fourier.evaluate_at(c1, t)
        b2, e2 = fourier.evaluate_at(c2, t)
        v = PURCELL.body_velocity(np.array([b1, b2]), np.array([e1, e2]))
        c, s = np.cos(y[2]), np.sin(y[2])
        return [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    sol = solve_ivp(rhs, (0, 1), [0, 0, 0], method='DOP853', rtol=1e-12, atol=1e-14, t_eval=np.arange(n) / n)
    np.testing.assert_allclose(trajectory(xi), sol.y.T, atol=1e-10)


def test_conjugation_is_frame_change():
    g = np.array([0.1, -0.05, 0.3])
    beta = np.array([0.2, 0.1, -0.4])
    gf = conjugate(g, beta)
    assert gf[2] == pytest.approx(g[2])
    # zero rotation: translation just rotates by -beta_theta
    g0 = np.array([0.1, -0.05, 0.0])
    gf0 = conjugate(g0, beta)
    np.testing.assert_allclose(np.hypot(*gf0[:2]), np.hypot(*g0[:2]))


# ---------------------------------------------------------------- passive joint
def test_limit_cycle_matches_long_transient():
    sw = PURCELL
    c = [0.1, 0.8, 0.5, 0.2, 0.1]
    T = 3.0
    pc = passive_cycle_from_drives(sw, [c], T, 128)
    t, r = simulate_chain_transient(sw, [c], T, cycles=40, points_per_cycle=128)
    np.testing.assert_allclose(r[-129:-1, 1], pc.passive[:, 0], atol=1e-8)


def test_dynamics_depend_on_k_times_t_only():
    c = [0, 0.3, 1.2]
    e1 = evaluate_chain(PURCELL, c, 2.0)
    e2 = evaluate_chain(PURCELL.with_stiffness(2 * PURCELL.stiffness), c, 1.0)
    np.testing.assert_allclose(e1.r, e2.r, atol=1e-12)
    np.testing.assert_allclose(e1.displacement, e2.displacement, atol=1e-14)
    assert e2.speed == pytest.approx(2 * e1.speed)


def test_spring_stores_no_energy_over_a_cycle():
    """Energy through the driven joint = energy dissipated; integral of tau2 alpha2_dot = 0."""
    for sw in (PURCELL, TLINK):
        ev = evaluate_chain(sw, [0.2, 1.2, 0.4, 0.3, -0.2], 1.7)
        assert ev.energy_driven == pytest.approx(ev.energy, rel=1e-10)
        spring_work = np.mean(-sw.stiffness * ev.r[:, 1] * ev.r_dot[:, 1]) * ev.period
        assert abs(spring_work) < 1e-12 * ev.energy
        # and the exact ODE holds at every waypoint
        rate = sw.passive_rates(ev.r, ev.r_dot[:, :1])[:, 0]
        np.testing.assert_allclose(rate, ev.r_dot[:, 1], atol=1e-10)


def test_linear_prediction_error_falls_like_amplitude_squared():
    """Relative error of the transfer-function prediction ~ amplitude^2 (M is even in r)."""
    for sw in (PURCELL, TLINK):
        T = 2 * np.pi / TransferMatrix.of(sw).corner_frequency
        rel = []
        for amp in (0.1, 0.2, 0.4):
            c = [0, 0, amp]
            exact = evaluate_chain(sw, c, T).r[:, 1]
            lin = evaluate_chain(sw, c, T, linear=True).r[:, 1]
            rel.append(np.abs(exact - lin).max() / np.abs(exact).max())
        assert rel[1] / rel[0] == pytest.approx(4, rel=0.1)
        assert rel[2] / rel[1] == pytest.approx(4, rel=0.15)


def test_linear_prediction_small_up_to_1p5_rad():
    """Paper: constant-M assumption stays accurate up to 1.5 rad (figure measured in docs/results.md)."""
    for sw in (PURCELL, TLINK):
        T = 2 * np.pi / TransferMatrix.of(sw).corner_frequency
        exact = evaluate_chain(sw, [0, 0, 1.5], T).r[:, 1]
        lin = evaluate_chain(sw, [0, 0, 1.5], T, linear=True).r[:, 1]
        assert np.abs(exact - lin).max() / np.abs(exact).max() < 0.25


def test_transfer_function_facts():
    tf = TransferMatrix.of(PURCELL)
    assert tf.K_eq == pytest.approx(-0.01 * 2187 / 11)
    assert tf.C_eq == pytest.approx(-16 / 11)
    ((mag, ph, H),) = tf.bode([1e-4, tf.corner_frequency, 1e4]).values()
    assert abs(H[2]) == pytest.approx(11 / 16, rel=1e-6)          # high frequency: 1/|C_eq|
    assert abs(H[1]) == pytest.approx(11 / 16 / np.sqrt(2), rel=1e-9)
    assert abs(ph[2]) == pytest.approx(180, abs=0.1)              # anti-phase at high frequency
    assert abs(H[0]) < 1e-3
    # the paper's A2, A3 for a unit sine agree with the per-harmonic steady state
    w = 1.3
    A1, A2, A3 = tf.sine_response(w)
    (c2,) = tf.steady_state([[0, 0, 1.0]], 2 * np.pi / w)
    # inverse Laplace of (A2 s + A3)/(s^2 + w^2) is A2 cos(wt) + (A3 / w) sin(wt): the paper writes
    # A3 sin(wt), which holds only for w = 1 (see docs/results.md, "Notes on the paper")
    np.testing.assert_allclose(c2[1:], [A2, A3 / w], atol=1e-12)


def test_linear_steady_state_solves_the_linear_ode():
    sw = TLINK
    tf = TransferMatrix.of(sw)
    c1 = [0.1, 0.5, 0.2, -0.3, 0.4]
    T = 2.5
    (c2,) = tf.steady_state([c1], T)
    tau = np.linspace(0, 1, 50)
    a1, d1 = fourier.evaluate_at(c1, tau)
    a2, d2 = fourier.evaluate_at(c2, tau)
    # K_eq a2 + C_eq a2_dot = a1_dot
    np.testing.assert_allclose(tf.K_eq * a2 + tf.C_eq * d2 / T, d1 / T, atol=1e-12)


def test_gait_figures_consistent():
    ev = evaluate_chain(PURCELL, [0, 0.4, 1.3], 1.6)
    assert ev.speed == pytest.approx(np.hypot(*ev.displacement[:2]) / 1.6)
    assert ev.average_power == pytest.approx(ev.energy / 1.6)
    assert ev.path_length <= np.sqrt(ev.energy * ev.period) + 1e-15   # Cauchy-Schwarz: s <= sqrt(E T)
    assert ev.max_abs_alpha[0] == pytest.approx(np.hypot(0.4, 1.3), rel=1e-3)
    d = ev.to_dict()
    for key in ('period', 'frame', 'displacement', 'speed', 'energy', 'average_power', 'efficiency',
                'path_length', 'lighthill_efficiency', 'max_abs_alpha', 'drive_coefficients',
                'passive_coefficients', 'model'):
        assert key in d
    # constant-power gait: Lighthill v^2/P equals (g_x/s)^2
    rho = 0.5
    ev = evaluate_chain(PURCELL, [0, rho, 0], 2.0, [0, 0, rho], frame='middle')
    assert np.ptp(ev.power) > 0   # the circle is not exactly constant-power, so check the identity loosely
    v = ev.speed
    assert v ** 2 / ev.average_power >= (ev.forward_displacement / ev.path_length) ** 2 * 0.95


def test_limit_cycle_for_extreme_drives(monkeypatch):
    """Plain Newton harmonic balance from the linear guess fails for a 10 rad drive; the damped
    iteration converges, on the attractor of the exact ODE (the fixed point of the DOP853 period map).
    """
    from passive_swimmer_ros.physics import passive
    from passive_swimmer_ros.physics.passive import LimitCycleError, chain_shooting_orbit
    c, T = [0, 0, 10.0], 1.0
    monkeypatch.setattr(passive, 'MAX_STEP', np.inf)       # undamped: full Newton steps
    monkeypatch.setattr(passive, 'LINE_SEARCH_HALVINGS', 0)
    with pytest.raises(LimitCycleError):
        passive._newton(PURCELL, *(x[:, None] for x in fourier.sample(c, 128)), np.array([PURCELL.stiffness * T]))
    monkeypatch.undo()
    # such a drive (alpha1 = 10 sin) has harmonics far beyond 64: resolve it with 512 waypoints
    lc = passive_cycle_from_drives(PURCELL, [c], T, 512)
    # independent check: the fixed point of the DOP853 period map (shooting)
    np.testing.assert_allclose(chain_shooting_orbit(PURCELL, [c], T, 512), lc.passive, atol=1e-7)
    # very fast drive: converged at round-off although the mean mode is ill-conditioned
    ev = evaluate_chain(PURCELL, [0, 0, 1.0], 1e-6, check_period_range=False)    # below PERIOD_RANGE
    assert ev.speed == pytest.approx(evaluate_chain(PURCELL, [0, 0, 1.0], 1e-3).speed, rel=1e-3)


def test_frame_connections_match_the_motion_of_the_frames():
    """-A_f r_dot is the body velocity of the frame g beta(r) itself (central differences of the
    world pose of the frame along a short shape motion), for every frame and both swimmers.
    """
    from passive_swimmer_ros.physics.reconstruction import se2_between, se2_compose
    r0 = np.array([0.5, -0.7])
    rd = np.array([0.3, 0.8])
    h = 1e-5
    for sw in (PURCELL, TLINK):
        for name in ('com-mean', 'min-perturbation'):
            f = make_frame(sw, name)
            # middle-link pose after +-h of motion (first order in h is enough for a central difference)
            xi_mid = sw.body_velocity(r0, rd)
            poses = []
            for s in (-h, h):
                g = np.array([xi_mid[0] * s, xi_mid[1] * s, xi_mid[2] * s])
                beta, _ = f.offset(r0 + s * rd)
                poses.append(se2_compose(g, beta))
            beta0, _ = f.offset(r0)
            d = se2_between(poses[0], poses[1]) / (2 * h)
            expected = -f.connection(r0) @ rd
            np.testing.assert_allclose(d, expected, atol=1e-6)


def test_min_perturbation_frame_converges_with_grid_resolution():
    from passive_swimmer_ros.physics.frames import MinPerturbationFrame
    r = np.array([[0.8, -0.5], [-1.5, 1.2]])
    coarse = MinPerturbationFrame(PURCELL, points=41).offset(r)[0]
    fine = MinPerturbationFrame(PURCELL, points=81).offset(r)[0]
    finer = MinPerturbationFrame(PURCELL, points=161).offset(r)[0]
    # first order in the grid spacing (measured: 2.8e-3 rad 41->81, 1.2e-3 rad 81->161)
    assert np.abs(finer - fine).max() < 0.7 * np.abs(fine - coarse).max()
    assert np.abs(finer - fine).max() < 2e-3


def test_physics_imports_nothing_else_of_the_package():
    """physics/ depends on numpy/scipy and the leaf errors.py only (the YAML reader safe_yaml, a leaf
    module too, is imported inside the definition loaders); parameters.py takes its bounds from
    physics/limits.py, not the other way round.
    """
    import ast
    from pathlib import Path

    import passive_swimmer_ros.physics as physics
    found = set()
    for path in Path(physics.__file__).parent.glob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level >= 2:
                found.add((node.module or '') if node.module else ','.join(a.name for a in node.names))
            elif isinstance(node, ast.ImportFrom) and (node.module or '').startswith('passive_swimmer_ros'):
                found.add(node.module.split('.', 1)[1] if '.' in node.module else node.module)
    assert found <= {'errors', 'safe_yaml'}, found
    from passive_swimmer_ros import parameters
    from passive_swimmer_ros.physics import limits
    assert parameters.MAX_JOINT_ANGLE is limits.MAX_JOINT_ANGLE and parameters.drive_error is limits.drive_error


def test_period_samples_are_the_series_and_its_time_derivative():
    from passive_swimmer_ros.physics import fourier
    T, n = 2.5, 16
    t, a, da = fourier.period_samples([[0.1, 0.0, 1.0], [0.0, 0.3, 0.0, 0.0, 0.2]], T, n)
    w = 2 * np.pi / T
    assert t.shape == (n,) and a.shape == (n, 2) and t[-1] == pytest.approx(T * (n - 1) / n)
    assert np.allclose(a[:, 0], 0.1 + np.sin(w * t)) and np.allclose(da[:, 0], w * np.cos(w * t))
    assert np.allclose(a[:, 1], 0.3 * np.cos(w * t) + 0.2 * np.sin(2 * w * t))
    assert np.allclose(da[:, 1], -0.3 * w * np.sin(w * t) + 0.4 * w * np.cos(2 * w * t))
    t1, a1, _ = fourier.period_samples([0.0, 0.0, 1.0], T, n, endpoint=True)
    assert t1.shape == (n + 1,) and t1[-1] == T and a1[-1, 0] == pytest.approx(a1[0, 0], abs=1e-12)
