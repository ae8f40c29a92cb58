"""Speed-efficiency Pareto front."""
import subprocess
import sys

import numpy as np
import pytest

from passive_swimmer_ros.optimize.optimizer import optimize_gait
from passive_swimmer_ros.optimize.pareto import pareto_front
from passive_swimmer_ros.physics import evaluate_chain, make_swimmer, resolve_swimmer


@pytest.mark.slow
def test_front_ends_at_the_speed_optimum_and_is_a_tradeoff():
    sw = make_swimmer('tlink')
    speed = optimize_gait(sw, 'speed')
    d = pareto_front(sw, points=3, speed_optimum=speed)
    front = d['front']
    assert len(front) == 3 and not d['failures']
    fastest = front[-1]
    ev = evaluate_chain(sw, fastest['drive_coefficients'], fastest['period'])
    assert fastest['speed'] == pytest.approx(np.hypot(*speed.evaluation.displacement[:2]) / speed.period, rel=1e-9)
    assert fastest['speed'] == pytest.approx(np.hypot(*ev.displacement[:2]) / ev.period, rel=1e-6)
    v = np.array([p['speed'] for p in front])
    e = np.array([p['efficiency'] for p in front])
    assert np.all(np.diff(v) > 0) and np.all(np.diff(e) < 0)      # slower is more efficient
    # every point is a real gait: exact re-evaluation reproduces it
    for p in front:
        ev = evaluate_chain(sw, p['drive_coefficients'], p['period'])
        assert np.hypot(*ev.displacement[:2]) / ev.energy == pytest.approx(p['efficiency'], rel=1e-5)
        # the limit is enforced at the optimizer's 3x oversampled phases (docs/methods.md); this
        # evaluation samples other phases, where an order-4 series can pass the limit by its
        # interpolation error (~ (pi n / 3N)^2 / 2 of the amplitude, 2e-3 here)
        assert ev.max_abs_alpha.max() <= 2.0 * (1 + 2e-3)
    # a passive gait is one particular fully actuated gait: the fully actuated front lies above
    for p, q in zip(front, d['fully_actuated_front']):
        assert q['speed'] == p['speed'] and q['efficiency'] > p['efficiency']


def test_bad_points_refused():
    with pytest.raises(ValueError, match='points'):
        pareto_front(make_swimmer('purcell'), points=1)


def test_cli_refuses_bad_swimmer():
    out = subprocess.run([sys.executable, '-m', 'passive_swimmer_ros.cli', 'pareto', '--swimmer', 'eel'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and 'swimmer' in out.stderr


def test_cli_front_of_a_chain_preset_and_its_refusals():
    import json
    run = [sys.executable, '-m', 'passive_swimmer_ros.cli', 'pareto']
    out = subprocess.run(run + ['--swimmer', 'four_link_j1', '--points', '3', '--fourier-order', '2', '--certify',
                                'off', '--quiet', '--json'], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d['swimmer'] == 'four-link-j1' and d['efficiency_supremum'] is None and not d['failures']
    sw = resolve_swimmer('four_link_j1')
    v = [p['speed'] for p in d['front']]
    assert len(v) == 3 and np.all(np.diff(v) > 0) and np.all(np.diff([p['efficiency'] for p in d['front']]) < 0)
    for p in d['front']:                       # every point is a real gait of the chain
        ev = evaluate_chain(sw, {int(j): c for j, c in p['drive_coefficients'].items()}, p['period'])
        assert np.hypot(*ev.displacement[:2]) / ev.energy == pytest.approx(p['efficiency'], rel=1e-5)
    for argv, words in ((['--swimmer', 'four_link_j1', '--stiffness', '0.02'], 'applies to purcell and tlink'),
                        (['--swimmer', 'tlink', '--points', '1'], 'points')):
        bad = subprocess.run(run + argv, capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and words in bad.stderr and bad.stderr.count('\n') == 1, bad.stderr


@pytest.mark.slow
def test_purcell_front_is_not_beaten_by_gaits_it_was_not_given():
    """No random first + third harmonic drive beats a front point on both speed and efficiency, and no point
    is trapped in the T/2-periodic class (the old front's pure second-harmonic drives).
    """
    from passive_swimmer_ros.optimize.certify import HALF_PERIODIC
    sw = make_swimmer('purcell')
    d = pareto_front(sw, points=4, certify='off')
    front = d['front']
    assert not d['failures'] and all(p.get('symmetry_class') != HALF_PERIODIC for p in front)
    rng = np.random.default_rng(7)
    beaten = []
    for _ in range(40):
        c = np.zeros(9)
        c[1:3] = rng.uniform(-1, 1, 2)
        c[5:7] = rng.uniform(-0.4, 0.4, 2)
        peak = np.abs(evaluate_chain(sw, c, 1.0, waypoints=64).r[:, 0]).max()
        c *= rng.uniform(0.2, 1.0) * 2.0 / peak
        T = float(np.exp(rng.uniform(np.log(0.5), np.log(60.0))))
        ev = evaluate_chain(sw, c, T, waypoints=128)
        if ev.max_abs_alpha.max() > 2.0 or abs(ev.displacement[2]) > 1e-6 + 1e-3 * abs(ev.displacement[0]):
            continue
        v, e = np.hypot(*ev.displacement[:2]) / T, np.hypot(*ev.displacement[:2]) / ev.energy
        beaten += [(p['speed'], v, p['efficiency'], e) for p in front
                   if v >= p['speed'] * (1 + 1e-6) and e >= p['efficiency'] * (1 + 1e-6)]
    assert not beaten, beaten


def test_front_starts_of_two_driven_joints_stay_within_the_joint_limit():
    """The first + third harmonic start of a front point is scaled on every driven joint's peak."""
    from passive_swimmer_ros.optimize.pareto import _starts
    from passive_swimmer_ros.optimize.problem import PassiveProblem
    from passive_swimmer_ros.physics import fourier
    sw = resolve_swimmer('{links: 4, joints: [driven, {passive: {stiffness: 0.01}}, driven]}')
    problem = PassiveProblem(sw, 'efficiency', fourier_order=3, waypoints=32)
    c = np.zeros((2, 7))
    c[0, 2], c[1, 1] = 2.0, 2.0        # rms 2 rad: the unscaled start would peak above 0.9 x the limit
    starts = dict(_starts(problem, problem.pack(c, 2.0), 2.0))
    q, _ = problem.unpack(starts['first + third harmonic'])
    peaks = [np.abs(fourier.sample(row, 256)[0]).max() for row in q]
    assert len(peaks) == 2 and max(peaks) == pytest.approx(0.9 * 2.0, rel=1e-2)
