"""Optimizer checked against physics: exact gradients, stiffness scaling, bounds by simpler
gaits, passive vs fully actuated, constant-power facts.
"""
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from passive_swimmer_ros.optimize import optimize_gait
from passive_swimmer_ros.optimize.optimizer import _run_slsqp, constant_power_coefficients
from passive_swimmer_ros.optimize.problem import FullyActuatedProblem, PassiveProblem
from passive_swimmer_ros.physics import evaluate_chain, make_swimmer

PURCELL = make_swimmer('purcell')
TLINK = make_swimmer('tlink')


@pytest.fixture(scope='module')
def purcell_speed():
    return optimize_gait(PURCELL, 'speed')


@pytest.fixture(scope='module')
def purcell_fa():
    return optimize_gait(PURCELL, 'fully-actuated')


def _fd_check(problem, x, h=1e-6):
    o = problem.evaluate(x)
    fd = np.array([(problem.evaluate(x + h * e)['f'] - problem.evaluate(x - h * e)['f']) / (2 * h)
                   for e in np.eye(x.size)])
    return np.abs(fd - o['df']).max() / np.abs(fd).max()


@pytest.mark.parametrize('sw', [PURCELL, TLINK], ids=['purcell', 'tlink'])
@pytest.mark.parametrize('frame', ['middle', 'com-mean', 'min-perturbation'])
def test_exact_gradients(sw, frame):
    for obj in ('speed', 'efficiency'):
        pr = PassiveProblem(sw, obj, fourier_order=2, waypoints=48, frame=frame)
        assert _fd_check(pr, pr.pack([0.1, 0.3, 1.2, 0.2, -0.3], 4.0)) < 1e-6
    fa = FullyActuatedProblem(sw, fourier_order=2, waypoints=48, frame=frame)
    assert _fd_check(fa, np.array([0.1, 0.3, 1.2, 0.2, -0.3, 0.0, 1.0, 0.1, 0.2, 0.3])) < 1e-6


def test_speed_optimum_is_feasible_and_reported(purcell_speed):
    r = purcell_speed
    assert r.success, r.message
    ev = r.evaluation
    assert ev.max_abs_alpha.max() <= 2.0 + 2e-3          # joint limit along the whole (exact) cycle
    assert abs(ev.displacement[2]) < 1e-3 * abs(ev.displacement[0])   # no net turning
    d = r.to_dict()
    for key in ('drive_coefficients', 'passive_coefficients', 'period', 'speed', 'efficiency', 'iterations',
                'evaluations', 'wall_time'):
        assert key in d
    t, q, qd = r.sample(100)
    assert q.shape == (100, 2) and t[-1] < r.period


def test_speed_optimum_scales_exactly_with_stiffness(purcell_speed):
    """The dynamics depend on k t only: doubling k halves the optimal period, doubles the speed."""
    r2 = optimize_gait(PURCELL.with_stiffness(2 * PURCELL.stiffness), 'speed')
    assert r2.period == pytest.approx(purcell_speed.period / 2, rel=2e-3)
    assert r2.evaluation.speed == pytest.approx(2 * purcell_speed.evaluation.speed, rel=1e-4)


def test_passive_optimum_beats_best_sinusoid(purcell_speed):
    """Best pure sinusoid within the same joint limit (amplitude and period searched)."""
    def neg_speed(logT, amp):
        return -evaluate_chain(PURCELL, [0, 0, amp], np.exp(logT), waypoints=64).speed
    best = 0.0
    for amp in (1.0, 1.5, 2.0):
        res = minimize_scalar(neg_speed, bounds=(np.log(0.02), np.log(50)), args=(amp,), method='bounded')
        ev = evaluate_chain(PURCELL, [0, 0, amp], np.exp(res.x))
        if ev.max_abs_alpha.max() <= 2.0:
            best = max(best, ev.speed)
    assert best > 0
    assert purcell_speed.evaluation.speed >= best


def test_fully_actuated_at_least_as_efficient_at_same_speed(purcell_speed, purcell_fa):
    """At the passive optimum's speed v the fully actuated swimmer at constant power spends
    E = v s^2 / g_x per cycle of length g_x / v, i.e. efficiency (g_x/s)^2 / v.
    """
    eta2 = purcell_fa.extra['displacement_per_path_length']
    for passive in (purcell_speed, optimize_gait(PURCELL, 'efficiency')):
        v = passive.evaluation.speed
        assert eta2 ** 2 / v >= passive.evaluation.efficiency
        # and it can even execute the passive gait's own image at constant power, which is no worse
        ev = passive.evaluation
        assert (ev.forward_displacement / ev.path_length) ** 2 / v >= ev.efficiency * (1 - 1e-9)


def test_fully_actuated_speed_and_efficiency_shapes_coincide(purcell_fa):
    """Speed at power P and efficiency at speed v with the pacing left free are both maximised by
    g_x / sqrt(mean r'^T M r'); optimising that directly finds the g_x/s image (and nearly
    constant-power pacing), started away from it.
    """
    sw = PURCELL
    pr = FullyActuatedProblem(sw, objective='pacing', fourier_order=4, waypoints=64, frame='com-mean')
    x0 = np.zeros(18)
    x0[1], x0[11] = 0.8, 0.8              # a circle of radius 0.8
    res, _ = _run_slsqp(pr, x0, [(-2, 2)] * 18, 400, None, lambda: False, 'pacing')
    path = FullyActuatedProblem(sw, fourier_order=4, waypoints=64, frame='com-mean')
    eta2 = purcell_fa.extra['displacement_per_path_length']
    assert path.evaluate(res.x)['f'] == pytest.approx(eta2, rel=5e-3)
    assert pr.evaluate(res.x)['f'] <= path.evaluate(res.x)['f'] + 1e-12
    assert pr.evaluate(res.x)['f'] >= 0.97 * eta2


def test_lighthill_at_constant_power_equals_eta2_squared(purcell_fa):
    ev = purcell_fa.evaluation
    assert np.std(ev.power) / np.mean(ev.power) < 0.02           # re-paced to constant power
    assert ev.lighthill_efficiency == pytest.approx((ev.forward_displacement / ev.path_length) ** 2, rel=0.01)
    assert ev.lighthill_efficiency_normalized == pytest.approx(
        ev.lighthill_efficiency * PURCELL.rigid_drag()[0, 0], rel=1e-12)


def test_constant_power_repacing_keeps_the_image():
    c1, c2 = np.array([0, 1.0, 0.2, 0.1, 0]), np.array([0, 0.1, 0.9, 0, 0.2])
    r1, r2 = constant_power_coefficients(PURCELL, c1, c2, order_out=16)
    a = evaluate_chain(PURCELL, c1, 1.0, c2, frame='middle')
    b = evaluate_chain(PURCELL, r1, 1.0, r2, frame='middle')
    assert b.path_length == pytest.approx(a.path_length, rel=2e-3)
    assert np.std(b.power) / np.mean(b.power) < 0.02


def test_efficiency_reports_its_stopping_criterion():
    r = optimize_gait(TLINK, 'efficiency')
    assert r.success, r.message
    assert 'stopping_criterion' in r.extra and r.extra['continuation']
    assert r.extra['efficiency_gain_at_double_period'] < 0.05
    # the T-link's efficient gait is large (it exploits the two CCF peaks), unlike Purcell's
    assert r.evaluation.max_abs_alpha[0] > 1.0


def test_efficiency_gain_off_the_x_axis_is_that_of_the_net_efficiency():
    # the symmetric four-link chain driven at its middle joint has g_x = 0 for every drive: its efficiency
    # optimum is one of |g_xy|/E, and the gain at double period is measured in the same figure
    from passive_swimmer_ros.optimize.seeds import _chain_seeds
    from passive_swimmer_ros.physics import resolve_swimmer
    sw = resolve_swimmer('four_link_j2')
    seed = _chain_seeds(sw, 2, 2.0, 'efficiency')[1]
    r = optimize_gait(sw, 'efficiency', fourier_order=2, waypoints=32, seeds=[seed], efficiency_tolerance=0.2,
                      certify='off')
    assert r.success and not r.extra['travel_along_x']

    def net(T):
        ev = evaluate_chain(sw, r.evaluation.drive_coefficients, T, waypoints=128)
        return np.hypot(*ev.displacement[:2]) / ev.energy
    assert r.extra['efficiency_gain_at_double_period'] == pytest.approx(net(2 * r.period) / net(r.period) - 1,
                                                                        rel=1e-9, abs=1e-12)


def test_bad_parameters_raise():
    for kw, word in [(dict(objective='fastest'), 'objective'), (dict(fourier_order=0), 'fourier_order'),
                     (dict(joint_limit=5), 'joint_limit'), (dict(waypoints=8), 'waypoints'),
                     (dict(frame='world'), 'frame')]:
        with pytest.raises(ValueError, match=word):
            optimize_gait(PURCELL, **{'objective': 'speed', **kw})


def test_cancellation_returns_failure():
    r = optimize_gait(PURCELL, 'speed', should_stop=lambda: True)
    assert not r.success and 'cancel' in r.message


def test_numerical_failure_is_reported_not_raised(monkeypatch):
    from passive_swimmer_ros.optimize import postprocess
    from passive_swimmer_ros.physics.passive import LimitCycleError

    def broken(*a, **k):
        raise LimitCycleError('passive joint limit cycle: no convergence (test)')
    monkeypatch.setattr(postprocess, 'evaluate_chain', broken)
    r = optimize_gait(PURCELL, 'speed', fourier_order=1, seeds=None)
    assert not r.success and 'no convergence' in r.message
