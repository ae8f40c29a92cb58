"""Speed-efficiency Pareto front: maximum efficiency subject to speed >= v.

Passive swimmer: for speeds v from a small fraction of the speed optimum v* up to v*, maximise
|g_xy| / E over (drive coefficients, log T) subject to |g_xy| / T >= v, the joint limits and
zero net rotation (the optimizer's constraints), by SLSQP on PassiveProblem's exact value and
gradient.  The continuation starts at the speed optimum (where the constraint leaves only that
gait) and walks down in v, each point warm-started from the previous one; the fastest point is
the speed optimum itself.  Passive efficiency has no finite optimum: as v -> 0 the front rises
towards the quasi-static supremum (efficiency_limit.efficiency_supremum).

Fully actuated swimmer: for any closed shape path of metric length s giving displacement g,
executed in time T, E >= s^2 / T (Cauchy-Schwarz, equality at constant power), so at speed
v = g / T the efficiency is at most g T / s^2 = (g / s)^2 / v, attained by the soap-bubble
optimum (max g / s) paced at constant power: the fully actuated front is (g/s)*^2 / v, with
period g* / v -- no joint limit depends on the pacing.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from ..parameters import cli_param
from ..physics.frames import DEFAULT_FRAME
from ..physics import fourier
from .certify import out_of_class, symmetry_class, time_reversed
from .optimizer import EFFICIENCY_MAX_CAP, corner_period, optimize_gait, travel_aligned
from .seeds import _symmetry_broken
from .problem import PassiveProblem

DEFAULT_POINTS = cli_param('pareto', 'points').default
MAX_POINTS = cli_param('pareto', 'points').hi
SLOWEST_FRACTION = 0.05   # slowest front point, as a fraction of the speed optimum


def _speed_efficiency(o):
    g, dg, T, E = o['g'], o['dg'], o['T'], o['E']
    gx = np.hypot(g[0], g[1])
    dgx = (g[0] * dg[:, 0] + g[1] * dg[:, 1]) / max(gx, 1e-300)
    v = gx / T
    dv = dgx / T
    dv[-1] -= v
    return v, dv, gx / E


def _max_efficiency_at_speed(problem, x0, v_min, bounds, max_iterations):
    f_scale = 1.0 / max(abs(problem.evaluate(x0)['f']), 1e-300) if problem.evaluate(x0)['ok'] else 1.0

    def ev(x):
        return problem.evaluate(x)

    def fun(x):
        o = ev(x)
        return -o['f'] * f_scale if o['ok'] else 1e3

    def jac(x):
        o = ev(x)
        return -o['df'] * f_scale if o['ok'] else np.zeros_like(x)

    def speed(x):
        o = ev(x)
        return np.array([_speed_efficiency(o)[0] / v_min - 1.0 if o['ok'] else -1.0])

    def speed_jac(x):
        o = ev(x)
        return (_speed_efficiency(o)[1] / v_min)[None, :] if o['ok'] else np.zeros((1, x.size))

    def cons(x):
        o = ev(x)
        return o['cons'] if o['ok'] else -np.ones(problem.constraint_count)

    def cons_jac(x):
        o = ev(x)
        return o['cons_jac'] if o['ok'] else np.zeros((problem.constraint_count, x.size))

    def rot(x):
        o = ev(x)
        return np.array([o['g'][2] / max(abs(o['g'][0]), 1e-12) if o['ok'] else 1.0])

    def rot_jac(x):
        o = ev(x)
        if not o['ok']:
            return np.zeros((1, x.size))
        gx = o['g'][0]
        return ((o['dg'][:, 2] * gx - o['g'][2] * o['dg'][:, 0]) / (gx * abs(gx)))[None, :]

    constraints = [{'type': 'ineq', 'fun': cons, 'jac': cons_jac}, {'type': 'ineq', 'fun': speed, 'jac': speed_jac},
                   {'type': 'eq', 'fun': rot, 'jac': rot_jac}]
    res = minimize(fun, x0, jac=jac, method='SLSQP', bounds=bounds, constraints=constraints,
                   options={'maxiter': int(max_iterations), 'ftol': 1e-10})
    x = res.x
    o = ev(x)
    ok = (o['ok'] and np.min(o['cons']) >= -1e-6 and speed(x)[0] >= -1e-6
          and abs(o['g'][2]) <= 1e-6 + 1e-3 * abs(o['g'][0]))
    return x, ok, res


def _starts(problem, x, joint_limit):
    """Starts of one front point: the previous point, copies of it out of its symmetry class and its time
    reversal (certify.py: SLSQP cannot leave a half-wave or T/2-periodic class), and a first + third
    harmonic drive at its period.
    """
    c, T = problem.unpack(x)
    out = [('previous point', c)]
    out += [('out of the T/2-periodic class', p) for p in out_of_class(c, joint_limit)]
    out += [('out of the half-wave class', p) for p in _symmetry_broken(c, joint_limit)]
    out.append(('time reversed', time_reversed(c)))
    if problem.order >= 3:
        amp = max(float(np.sqrt(0.5 * np.sum(np.asarray(c)[..., 1:] ** 2))), 0.05 * joint_limit)
        q = np.zeros_like(np.asarray(c, float))
        q[..., 1], q[..., 5] = amp, -0.3 * amp
        peak = max(np.abs(fourier.sample(row, 64)[0]).max() for row in np.atleast_2d(q))   # every driven joint
        out.append(('first + third harmonic', q * min(1.0, 0.9 * joint_limit / peak)))
    return [(name, problem.pack(ci, T)) for name, ci in out]


def _best_at_speed(problem, x, v, bounds, max_iterations, joint_limit):
    """(best feasible x or None, record of every start) of max efficiency subject to speed >= v."""
    best, best_f, tried = None, -np.inf, []
    for name, x0 in _starts(problem, x, joint_limit):
        xn, ok, res = _max_efficiency_at_speed(problem, x0, v, bounds, max_iterations)
        f = float(problem.evaluate(xn)['f']) if ok else None
        tried.append({'start': name, 'start_class': symmetry_class(problem.unpack(x0)[0]), 'efficiency': f,
                      'message': str(res.message)})
        if ok and f > best_f:
            best, best_f = xn, f
    return best, tried


def pareto_front(swimmer, points=DEFAULT_POINTS, fourier_order=4, joint_limit=2.0, frame=DEFAULT_FRAME,
                 waypoints=100, max_iterations=200, speed_optimum=None, fully_actuated=None, progress=None,
                 certify='default') -> dict:
    """The passive and fully actuated fronts, from the slowest point to the passive speed optimum.

    speed_optimum / fully_actuated: optional OptimizationResults already computed (saves time).
    """
    n = int(points)
    if not (2 <= n <= MAX_POINTS):
        raise ValueError(f'points must be in 2..{MAX_POINTS} (got {points})')
    res_v = speed_optimum or optimize_gait(swimmer, 'speed', fourier_order=fourier_order, joint_limit=joint_limit,
                                           frame=frame, waypoints=waypoints, max_iterations=max_iterations,
                                           certify=certify)
    if not res_v.success:
        raise RuntimeError(f'speed optimum failed: {res_v.message}')
    res_fa = fully_actuated or optimize_gait(swimmer, 'fully-actuated', fourier_order=fourier_order,
                                             joint_limit=joint_limit, frame=frame, waypoints=waypoints,
                                             max_iterations=max_iterations, certify=certify)
    if not res_fa.success:
        raise RuntimeError(f'fully actuated optimum failed: {res_fa.message}')
    problem = PassiveProblem(swimmer, 'efficiency', fourier_order=fourier_order, waypoints=waypoints, frame=frame,
                             joint_limit=joint_limit)
    Tc = corner_period(swimmer)
    m = 2 * int(fourier_order) + 1
    driven = [j + 1 for j in swimmer.driven_joints]
    bounds = [(-joint_limit, joint_limit)] * (m * len(driven)) + [(np.log(Tc / 50), np.log(EFFICIENCY_MAX_CAP * Tc))]
    x = problem.pack(res_v.evaluation.coefficients[list(swimmer.driven_joints)], res_v.period)
    o = problem.evaluate(x)
    v_star, _, eta_star = _speed_efficiency(o)
    speeds = v_star * np.geomspace(SLOWEST_FRACTION, 1.0, n)[::-1]
    front = [{'speed': float(v_star), 'efficiency': float(eta_star), 'period': float(res_v.period),
              'drive_coefficients': res_v.evaluation.drive_coefficients, 'speed_optimum': True}]
    failures = []
    for v in speeds[1:]:
        x_new, tried = _best_at_speed(problem, x, v, bounds, max_iterations, joint_limit)
        if x_new is None:
            failures.append(f'v = {v:.4g}: ' + '; '.join(t['message'] for t in tried))
            continue
        x = x_new
        c, T = problem.unpack(x)
        vv, _, eta = _speed_efficiency(problem.evaluate(x))
        aligned, _ = travel_aligned(swimmer, dict(zip(driven, np.atleast_2d(np.asarray(c, float)))), T, frame=frame)
        front.append({'speed': float(vv), 'efficiency': float(eta), 'period': float(T),
                      'drive_coefficients': {str(j): np.asarray(s, float).tolist() for j, s in aligned.items()},
                      'speed_optimum': False,
                      'symmetry_class': symmetry_class(c),
                      'starts': [{k: t[k] for k in ('start', 'start_class', 'efficiency')} for t in tried]})
        if progress is not None:
            progress(f'{swimmer.name}: v >= {v:.4g}: efficiency {eta:.5g} at T = {T:.4g} s')
    front.reverse()
    ev_fa = res_fa.evaluation      # constant-power execution of the soap-bubble optimum
    g_star = float(np.hypot(*ev_fa.displacement[:2]))
    g_fa = g_star / ev_fa.path_length
    fa_front = [{'speed': p['speed'], 'efficiency': g_fa ** 2 / p['speed'], 'period': g_star / p['speed'],
                 'drive_coefficients': ev_fa.drive_coefficients} for p in front]
    return {'swimmer': swimmer.name, 'stiffness': swimmer.stiffness, 'frame': problem.frame.name,
            'fourier_order': int(fourier_order), 'joint_limit': float(joint_limit),
            'speed_definition': '|g_xy| / T (net translation per cycle over the period; zero net rotation, so the '
                                'same in every body frame; each point\'s coefficients start at the phase where it '
                                'equals the forward speed g_x / T in the frame)',
            'efficiency_definition': '|g_xy| / E (translation per cycle over energy per cycle; zero net rotation)',
            'front': front, 'fully_actuated_front': fa_front, 'fully_actuated_g_over_s': g_fa,
            'speed_optimum': {'speed': float(v_star), 'efficiency': float(eta_star), 'period': float(res_v.period)},
            'failures': failures}


def plot_fronts(results, path, dpi=130):
    """PNG: efficiency against speed, passive (line + points) vs fully actuated, one panel per swimmer."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from ..figure_file import save_figure
    names = {'purcell': 'Purcell', 'tlink': 'T-link'}
    fig, axes = plt.subplots(1, len(results), figsize=(5.2 * len(results), 4.2), squeeze=False)
    for ax, d in zip(axes[0], results):
        v = np.array([p['speed'] for p in d['front']])
        e = np.array([p['efficiency'] for p in d['front']])
        vf = np.array([p['speed'] for p in d['fully_actuated_front']])
        ef = np.array([p['efficiency'] for p in d['fully_actuated_front']])
        ax.loglog(vf, ef, 'k--', label='fully actuated, (g/s)$^2$/v')
        ax.loglog(v, e, 'o-', color='#d62728', label='passive (max efficiency at speed $\\geq$ v)')
        ax.loglog([v[-1]], [e[-1]], '*', ms=14, color='#d62728', label='passive speed optimum')
        sup = d.get('efficiency_supremum')
        if sup:
            ax.axhline(sup, color='#d62728', lw=0.8, ls=':', label=f'passive supremum (v $\\to$ 0) {sup:.4g}')
        ax.set_xlabel('speed |g$_{xy}$|/T [body lengths/s]')
        ax.set_ylabel('efficiency |g$_{xy}$|/E')
        ax.set_title(f"{names.get(d['swimmer'], d['swimmer'])} (k = {d['stiffness']:g}, order {d['fourier_order']})")
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path, dpi=dpi)
