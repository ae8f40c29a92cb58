"""Optimal gaits: passive speed / efficiency, and the fully actuated (soap-bubble) comparison.

Method (README "Optimizer"): SLSQP on the exact objective with exact gradients
(problem.py), joint limits |alpha1|, |alpha2| <= joint_limit imposed at every waypoint.
Guarding against poor local optima: several seeds (sinusoids at a spread of periods
around the passive joint's corner period T_c = 2 pi C_eq / K_eq, and for the fully actuated
problem circles/ellipses of several sizes); every seed is run to convergence and the best
feasible result is kept; the winner is then polished once more.  Efficiency of the passive
swimmer keeps growing, ever more slowly, as T -> infinity with the gait shrinking (the paper's
observation); the period is bounded to [T_c / 50, 20 T_c] and the run stops when SLSQP's
relative objective change falls below ftol; the result reports the gain that doubling the
period would still give (`efficiency_gain_at_double_period`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize

from ..parameters import MAX_FOURIER_ORDER
from ..physics import fourier
from ..physics.frames import DEFAULT_FRAME, check_frame
from ..physics.gait import GaitEvaluation, evaluate_gait
from ..physics.passive import LimitCycleError, TransferFunction
from .problem import FullyActuatedProblem, PassiveProblem

OBJECTIVES = ('speed', 'efficiency', 'fully-actuated')


class OptimizationCancelled(Exception):
    pass


@dataclass
class OptimizationResult:
    success: bool
    message: str
    objective: str
    alpha1_coefficients: np.ndarray | None = None
    alpha2_coefficients: np.ndarray | None = None
    period: float | None = None
    evaluation: GaitEvaluation | None = None
    iterations: int = 0
    evaluations: int = 0
    wall_time: float = 0.0
    seeds: int = 0
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = {'success': self.success, 'message': self.message, 'objective': self.objective,
             'iterations': self.iterations, 'evaluations': self.evaluations,
             'wall_time': self.wall_time, 'seeds': self.seeds}
        if self.evaluation is not None:
            d.update(self.evaluation.to_dict())
        d.update(self.extra)
        return d

    def sample(self, n: int = 100):
        """t (n,), r (n, 2), r_dot (n, 2) over one period (exact passive response)."""
        if self.evaluation is None:
            raise ValueError('no gait: the optimization failed')
        T = self.period
        ev = evaluate_gait(self.evaluation.swimmer, self.alpha1_coefficients, T,
                           None if self.evaluation.passive else self.alpha2_coefficients,
                           frame=self.evaluation.frame, waypoints=max(int(n), 16))
        if ev.r.shape[0] != n:  # evaluation may have used more waypoints: resample spectrally
            tau = np.arange(n) / n
            a = []
            for j in range(2):
                cj = fourier.fit(ev.r[:, j], (ev.r.shape[0] - 1) // 2)
                a.append(fourier.evaluate_at(cj, tau))
            r = np.stack([a[0][0], a[1][0]], axis=-1)
            rd = np.stack([a[0][1], a[1][1]], axis=-1) / T
            return tau * T, r, rd
        return ev.tau * T, ev.r, ev.r_dot


def _validate(objective, fourier_order, joint_limit, waypoints, max_iterations):
    if objective not in OBJECTIVES:
        raise ValueError(f"objective must be one of {', '.join(OBJECTIVES)} (got {objective!r})")
    if not (1 <= int(fourier_order) <= MAX_FOURIER_ORDER):
        raise ValueError(f'fourier_order must be in 1..{MAX_FOURIER_ORDER} (got {fourier_order})')
    if not (0 < float(joint_limit) <= np.pi):
        raise ValueError(f'joint_limit must be in (0, pi] rad (got {joint_limit})')
    if not (16 <= int(waypoints) <= 1024):
        raise ValueError(f'waypoints must be in 16..1024 (got {waypoints})')
    if int(waypoints) < 4 * int(fourier_order) + 4:
        raise ValueError(f'waypoints must be >= 4 fourier_order + 4 (got {waypoints})')
    if int(max_iterations) < 1:
        raise ValueError(f'max_iterations must be >= 1 (got {max_iterations})')


def corner_period(swimmer) -> float:
    """2 pi / corner frequency of H(s) (s)."""
    return 2 * np.pi / TransferFunction.of(swimmer).corner_frequency


def _run_slsqp(problem, x0, bounds, max_iterations, progress, should_stop, label, it_offset=0, ftol=1e-10):
    # objective and rotation constraint scaled to O(1) at the start point
    o0 = problem.evaluate(x0)
    f_scale = 1.0 / abs(o0['f']) if o0['ok'] and o0['f'] != 0 else 1.0
    rot_scale = 1.0 / max(abs(o0['g'][0]), 1e-12) if o0['ok'] else 1.0
    history = {'it': 0}

    def fun(x):
        o = problem.evaluate(x)
        if not o['ok']:
            return 1e3
        return -o['f'] * f_scale

    def jac(x):
        o = problem.evaluate(x)
        if not o['ok']:
            return np.zeros_like(x)
        return -o['df'] * f_scale

    def cons(x):
        o = problem.evaluate(x)
        return o['cons'] if o['ok'] else -np.ones(problem.constraint_count)

    def cons_jac(x):
        o = problem.evaluate(x)
        return o['cons_jac'] if o['ok'] else np.zeros((problem.constraint_count, x.size))

    def callback(xk):
        history['it'] += 1
        if should_stop():
            raise OptimizationCancelled()
        o = problem.evaluate(xk)
        if progress is not None and o['ok']:
            progress(it_offset + history['it'], float(o['f']), label)

    def rot(x):
        o = problem.evaluate(x)
        return np.array([o['g'][2] * rot_scale if o['ok'] else 1.0])

    def rot_jac(x):
        o = problem.evaluate(x)
        return o['dg'][:, 2][None, :] * rot_scale if o['ok'] else np.zeros((1, x.size))

    constraints = [{'type': 'ineq', 'fun': cons, 'jac': cons_jac}]
    if problem.zero_net_rotation:
        constraints.append({'type': 'eq', 'fun': rot, 'jac': rot_jac})
    res = minimize(fun, x0, jac=jac, method='SLSQP', bounds=bounds, constraints=constraints,
                   callback=callback, options={'maxiter': int(max_iterations), 'ftol': ftol})
    return res, history['it']


def _feasible(problem, x, tol=1e-6):
    o = problem.evaluate(x)
    ok = o['ok'] and np.min(o['cons']) >= -tol
    if ok and problem.zero_net_rotation:   # heading change negligible next to the progress made
        ok = abs(o['g'][2]) <= 1e-6 + 1e-3 * abs(o['g'][0])
    return ok


def _passive_seeds(swimmer, order, joint_limit, objective):
    """Start drives (coefficients, period) for the passive problem.

    Both swimmers are mirror symmetric ((alpha1, alpha2) -> (-alpha1, -alpha2) maps gaits to
    gaits of the same speed and efficiency), so a drive and its negative are one seed.  A
    half-wave symmetric drive (odd harmonics only, e.g. a sinusoid) is a critical point in every
    symmetry-breaking direction (mean, even harmonics), so besides sinusoids at a spread of
    periods the seeds include biased drives with a second harmonic (one sign suffices); the
    multistart also breaks the symmetry of symmetric results (_symmetry_broken).
    """
    Tc = corner_period(swimmer)
    amp = 0.85 * joint_limit / max(1.0, 1.0 / abs(TransferFunction.of(swimmer).C_eq))
    seeds = []
    factors = (0.5, 1.0, 2.0) if objective == 'speed' else (1.0, 4.0, 12.0)
    for f in factors:
        c = np.zeros(2 * order + 1)
        c[2] = amp
        seeds.append((c, f * Tc))
    if order >= 2:  # a seed with a second harmonic (squarer stroke)
        c = np.zeros(2 * order + 1)
        c[2] = 0.8 * amp
        c[4] = 0.15 * amp
        seeds.append((c, Tc))
        # biased, second-harmonic drives: off the mirror-symmetric subspace
        for f in ((1.0,) if objective == 'speed' else (4.0, 12.0)):
            for k2 in (3, 4):
                c = np.zeros(2 * order + 1)
                c[0] = 0.2 * joint_limit
                c[2] = 0.65 * amp
                c[k2] = 0.2 * amp
                seeds.append((c, f * Tc))
    return seeds


SYMMETRY_TOLERANCE = 1e-3   # relative size of the mean and even harmonics below which a drive is half-wave symmetric


def _symmetry_broken(c, joint_limit):
    """Perturbations of a half-wave symmetric drive along the symmetry-breaking directions
    (mean and second harmonic), scaled to stay inside the joint limit; [] if c is not symmetric."""
    c = np.asarray(c, float)
    order = (c.size - 1) // 2
    even = np.concatenate([[c[0]], *[c[2 * k - 1:2 * k + 1] for k in range(2, order + 1, 2)]])
    if order < 2 or np.linalg.norm(even) > SYMMETRY_TOLERANCE * max(np.linalg.norm(c), 1e-300):
        return []
    out = []
    delta = 0.15 * joint_limit
    for k2 in (3, 4):
        p = c.copy()
        p[0] += delta
        p[k2] += 0.5 * delta
        peak = np.abs(fourier.sample(p, 8 * order + 16)[0]).max()
        if peak > 0.98 * joint_limit:
            p *= 0.98 * joint_limit / peak
        out.append(p)
    return out


def _multistart(problem, seeds, bounds, max_iterations, progress, should_stop, label, iters, ftol=1e-10):
    """Run SLSQP from every seed; restart from symmetry-broken copies of a half-wave symmetric
    result (SLSQP cannot leave the symmetric subspace: the gradient has no component out of it);
    then polish the best feasible result once more."""
    best, best_f, failures = None, -np.inf, []

    def run(x0, name):
        nonlocal best, best_f, iters
        res, it = _run_slsqp(problem, x0, bounds, max_iterations, progress, should_stop, f'{label} {name}',
                             iters, ftol=ftol)
        iters += it
        if _feasible(problem, res.x):
            f = problem.evaluate(res.x)['f']
            if f > best_f:
                best, best_f = res.x, f
            return res.x
        failures.append(f'{name}: {res.message}')
        return None

    for i, (c, T) in enumerate(seeds):
        run(problem.pack(c, np.clip(T, np.exp(bounds[-1][0]), np.exp(bounds[-1][1]))), f'seed {i + 1}/{len(seeds)}')
    if best is not None and isinstance(problem, PassiveProblem):
        c, T = problem.unpack(best)
        for j, p in enumerate(_symmetry_broken(c, problem.joint_limit)):
            run(problem.pack(p, T), f'symmetry-broken restart {j + 1}')
    if best is not None and len(seeds) > 1:
        res, it = _run_slsqp(problem, best, bounds, max_iterations, progress, should_stop,
                             f'{label} polish', iters, ftol=ftol)
        iters += it
        if _feasible(problem, res.x) and problem.evaluate(res.x)['f'] >= best_f:
            best, best_f = res.x, problem.evaluate(res.x)['f']
    return best, best_f, iters, failures


EFFICIENCY_FIRST_CAP = 2.0      # first period cap, in corner periods
EFFICIENCY_FIRST_FLOOR = 0.25   # first floor on the rms drive amplitude, x joint_limit
EFFICIENCY_MAX_CAP = 64.0
EFFICIENCY_FTOL = 1e-4


def optimize_passive(swimmer, objective='speed', fourier_order=4, joint_limit=2.0, frame=DEFAULT_FRAME,
                     waypoints=100, max_iterations=200, progress=None, should_stop=lambda: False,
                     seeds=None, efficiency_tolerance=0.01, zero_net_rotation=True) -> OptimizationResult:
    t0 = time.perf_counter()
    frame = check_frame(frame)
    order = int(fourier_order)
    Tc = corner_period(swimmer)
    seeds = seeds if seeds is not None else _passive_seeds(swimmer, order, joint_limit, objective)
    # the passive swimmer's direction of travel is fixed by its dynamics: take it from a seed
    problem = PassiveProblem(swimmer, objective, fourier_order=order, waypoints=waypoints, frame=frame,
                             joint_limit=joint_limit, zero_net_rotation=zero_net_rotation)
    o = problem.evaluate(problem.pack(*seeds[0]))
    problem.configure(direction=1.0 if (not o['ok'] or o['g'][0] >= 0) else -1.0)
    m = 2 * order + 1
    lower = np.log(Tc / 50)
    best, best_f, iters, failures = None, -np.inf, 0, []
    stages = []
    try:
        if objective == 'speed':
            bounds = [(-joint_limit, joint_limit)] * m + [(lower, np.log(20 * Tc))]
            best, best_f, iters, failures = _multistart(problem, seeds, bounds, max_iterations, progress,
                                                        should_stop, objective, iters)
        else:
            # Efficiency keeps creeping up as the period grows and (Purcell) the gait shrinks: the
            # paper's "vanishing gains".  Continuation: each stage doubles the period cap and halves
            # a floor on the drive's rms amplitude; stop when a stage gains less than
            # `efficiency_tolerance` (relative).  Constraints that stay inactive (T-link: a large
            # gait is best) do not matter.
            cap, floor = EFFICIENCY_FIRST_CAP, EFFICIENCY_FIRST_FLOOR * joint_limit
            while True:
                bounds = [(-joint_limit, joint_limit)] * m + [(lower, np.log(cap * Tc))]
                problem.configure(amplitude_floor=floor)
                if best is None:
                    start = seeds
                else:   # warm start, plus a fresh full-amplitude seed at the new cap
                    fresh = np.zeros(m)
                    fresh[2] = seeds[0][0][2]
                    start = [problem.unpack(best), (fresh, cap * Tc)]
                x, f, iters, fails = _multistart(problem, start, bounds, max_iterations, progress, should_stop,
                                                 f'{objective} (T <= {cap:g} T_c, rms alpha1 >= {floor:.3g})',
                                                 iters, ftol=EFFICIENCY_FTOL)
                failures += fails
                if x is None:
                    break
                gain = f / best_f - 1 if best is not None else np.inf
                stages.append({'period_cap_over_corner_period': cap, 'alpha1_rms_floor': floor, 'efficiency': f,
                               'gain': None if not np.isfinite(gain) else gain})
                if best is None or f > best_f:
                    best, best_f = x, f
                if gain < efficiency_tolerance or cap >= EFFICIENCY_MAX_CAP:
                    break
                cap *= 2
                floor /= 2
            problem.configure(amplitude_floor=None)
    except OptimizationCancelled:
        return OptimizationResult(False, 'cancelled', objective, iterations=iters,
                                  evaluations=problem.evaluations, wall_time=time.perf_counter() - t0)
    if best is None:
        return OptimizationResult(False, 'no feasible gait found (' + '; '.join(failures) + ')', objective,
                                  iterations=iters, evaluations=problem.evaluations,
                                  wall_time=time.perf_counter() - t0, seeds=len(seeds))
    c, T = problem.unpack(best)
    ev = evaluate_gait(swimmer, c, T, frame=frame, waypoints=max(128, waypoints))
    extra = {'corner_period': Tc, 'period_over_corner_period': T / Tc}
    if objective == 'efficiency':
        ev2 = evaluate_gait(swimmer, c, 2 * T, frame=frame, waypoints=max(128, waypoints))
        extra['efficiency_gain_at_double_period'] = ev2.efficiency / ev.efficiency - 1
        extra['continuation'] = stages
        last = stages[-1] if stages else {}
        extra['stopping_criterion'] = (
            f'continuation: period cap doubled from {EFFICIENCY_FIRST_CAP:g} T_c and rms drive floor halved from '
            f'{EFFICIENCY_FIRST_FLOOR * joint_limit:g} rad per stage until a stage raised the optimal efficiency by '
            f'less than {efficiency_tolerance:g} (relative) or the cap reached {EFFICIENCY_MAX_CAP:g} T_c; '
            f'stopped after {len(stages)} stages (last gain {last.get("gain")}); SLSQP ftol {EFFICIENCY_FTOL:g}')
    wall = time.perf_counter() - t0
    figure = ev.speed if objective == 'speed' else ev.efficiency
    unit = 'body lengths/s' if objective == 'speed' else 'per energy unit'
    msg = (f'{swimmer.kind} passive {objective} optimum: {objective} {figure:.6g} {unit}, period {T:.4g} s, '
           f'max |alpha| {ev.max_abs_alpha.max():.3f} rad, {iters} iterations, {wall:.2f} s')
    return OptimizationResult(True, msg, objective, alpha1_coefficients=c, alpha2_coefficients=ev.alpha2_coefficients,
                              period=T, evaluation=ev, iterations=iters, evaluations=problem.evaluations,
                              wall_time=wall, seeds=len(seeds), extra=extra)


def optimize_fully_actuated(swimmer, fourier_order=4, joint_limit=2.0, frame=DEFAULT_FRAME, waypoints=100,
                            max_iterations=200, progress=None, should_stop=lambda: False, power=None,
                            zero_net_rotation=True) -> OptimizationResult:
    """Maximise g_x / s (soap-bubble); executed at constant power `power` (default: 1e-3)."""
    t0 = time.perf_counter()
    frame = check_frame(frame)
    order = int(fourier_order)
    m = 2 * order + 1
    seeds = []
    for radius, ratio in ((0.5, 1.0), (1.0, 1.0), (1.5, 0.6)):
        c1 = np.zeros(m)
        c2 = np.zeros(m)
        c1[1] = radius * joint_limit * 0.5 * ratio
        c2[2] = radius * joint_limit * 0.5
        seeds.append(np.concatenate([c1, c2]))
    problem = FullyActuatedProblem(swimmer, fourier_order=order, waypoints=waypoints, frame=frame,
                                   joint_limit=joint_limit, zero_net_rotation=zero_net_rotation)
    bounds = [(-joint_limit, joint_limit)] * (2 * m)
    bounds[2] = (0.0, 0.0)   # phase gauge: s1 of alpha1 = 0 (a time shift of the loop changes nothing)
    best, best_f, iters = None, -np.inf, 0
    try:
        for i, x0 in enumerate(seeds):
            res, it = _run_slsqp(problem, x0, bounds, max_iterations, progress, should_stop,
                                 f'fully-actuated seed {i + 1}/{len(seeds)}', iters)
            iters += it
            if _feasible(problem, res.x) and problem.evaluate(res.x)['f'] > best_f:
                best, best_f = res.x, problem.evaluate(res.x)['f']
    except OptimizationCancelled:
        return OptimizationResult(False, 'cancelled', 'fully-actuated', iterations=iters,
                                  evaluations=problem.evaluations, wall_time=time.perf_counter() - t0)
    if best is None:
        return OptimizationResult(False, 'no feasible fully actuated gait found', 'fully-actuated',
                                  iterations=iters, evaluations=problem.evaluations,
                                  wall_time=time.perf_counter() - t0, seeds=len(seeds))
    c1, c2 = problem.unpack(best)
    o = problem.evaluate(best)
    P = 1e-3 if power is None else float(power)
    s = o['s']
    T = s / np.sqrt(P)   # constant-power execution: s = sqrt(P) T
    c1r, c2r = constant_power_coefficients(swimmer, c1, c2, order_out=max(order, 32), n=2048)
    ev = evaluate_gait(swimmer, c1r, T, alpha2_coefficients=c2r, frame=frame, waypoints=max(128, waypoints))
    eta2 = float(o['f'])
    extra = {'displacement_per_path_length': eta2, 'g_x': float(np.hypot(o['g'][0], o['g'][1])), 's': float(s),
             'power': P, 'speed_at_power': eta2 * np.sqrt(P),
             'pacing': 'constant power (reparametrised by metric arc length)',
             'image_coefficients_alpha1': c1.tolist(), 'image_coefficients_alpha2': c2.tolist()}
    wall = time.perf_counter() - t0
    msg = (f'{swimmer.kind} fully actuated optimum: g_x/s {eta2:.6g}, g_x {extra["g_x"]:.4g}, s {s:.4g}, '
           f'speed {eta2 * np.sqrt(P):.4g} at power {P:.3g}; {iters} iterations, {wall:.2f} s')
    return OptimizationResult(True, msg, 'fully-actuated', alpha1_coefficients=c1r, alpha2_coefficients=c2r,
                              period=T, evaluation=ev, iterations=iters, evaluations=problem.evaluations,
                              wall_time=wall, seeds=len(seeds), extra=extra)


def constant_power_coefficients(swimmer, c1, c2, order_out=8, n=512):
    """Re-pace a closed shape path to constant power (constant metric speed).

    Samples the path densely, computes metric arc length, and re-samples at equal arc length;
    returns Fourier coefficients (order_out) of the re-paced joint angles.
    """
    tau = np.arange(n) / n
    a1, a1p = fourier.evaluate_at(c1, tau)
    a2, a2p = fourier.evaluate_at(c2, tau)
    r = np.stack([a1, a2], -1)
    rp = np.stack([a1p, a2p], -1)
    M = swimmer.metric(r)
    speed = np.sqrt(np.einsum('ni,nij,nj->n', rp, M, rp))
    # cumulative arc length (spectral antiderivative of the periodic part)
    from ..physics.reconstruction import _antiderivative
    s_tot = speed.mean()
    s = s_tot * tau + _antiderivative(speed - s_tot)
    s_new = s_tot * tau
    sigma = np.interp(s_new, s, tau)      # phase at equal arc length (monotone)
    b1, _ = fourier.evaluate_at(c1, sigma)
    b2, _ = fourier.evaluate_at(c2, sigma)
    return fourier.fit(b1, order_out), fourier.fit(b2, order_out)


def optimize_gait(swimmer, objective='speed', fourier_order=4, joint_limit=2.0, frame=DEFAULT_FRAME,
                  waypoints=100, max_iterations=200, progress=None, should_stop=lambda: False,
                  **kw) -> OptimizationResult:
    """Entry point used by the CLI and the ROS node.  Bad parameters raise ValueError."""
    objective = str(objective).strip().lower().replace('_', '-')
    _validate(objective, fourier_order, joint_limit, waypoints, max_iterations)
    t0 = time.perf_counter()
    try:
        if objective == 'fully-actuated':
            return optimize_fully_actuated(swimmer, fourier_order, joint_limit, frame, waypoints, max_iterations,
                                           progress, should_stop, **kw)
        return optimize_passive(swimmer, objective, fourier_order, joint_limit, frame, waypoints, max_iterations,
                                progress, should_stop, **kw)
    except (LimitCycleError, np.linalg.LinAlgError, FloatingPointError) as exc:
        # a numerical failure is an outcome, not a crash: report it with the reason
        return OptimizationResult(False, f'optimization failed: {exc}', objective,
                                  wall_time=time.perf_counter() - t0)
