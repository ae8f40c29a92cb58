"""The passive swimmer's speed and efficiency optima (SLSQP multistart; period-cap continuation for efficiency)."""
from __future__ import annotations

import time

import numpy as np

from ..parameters import PERIOD_RANGE
from ..physics.frames import DEFAULT_FRAME, check_frame
from .certify import (IMPROVEMENT, MODES, certificate, check_mode, global_search, mirror, note, out_of_class,
                      symmetry_class, time_reversed)
from .budget import PowerBudget, fully_actuated_share, seeds_at_power
from .classify import AT_LOWER, AT_UPPER, INTERIOR, NOT_CONVERGED, STILL_RISING, classify, describe, is_interior
from .postprocess import (_drive_dict, _fast_limit, _peaks, _resolution_check, _resolution_note, evaluate,
                          travel_aligned, within_joint_limits)
from .problem import PassiveProblem
from .result import OptimizationCancelled, OptimizationResult
from .seeds import _seeds, corner_period, corner_periods
from .slsqp import ITERATION_LIMIT, _feasible, _multistart, _run_slsqp


EFFICIENCY_FIRST_CAP = 2.0      # first period cap, in corner periods
EFFICIENCY_FIRST_FLOOR = 0.25   # first floor on the rms drive amplitude, x joint_limit
EFFICIENCY_MAX_CAP = 64.0
EFFICIENCY_FTOL = 1e-4


def _three_link(swimmer) -> bool:
    return swimmer.joint_count == 2 and tuple(swimmer.driven_joints) == (0,)


def _certify(problem, mode, objective, seeds, best, best_f, converged, bounds, floor, max_iterations, progress,
             should_stop, iters, ftol=1e-10):
    """Restarts out of the best gait's symmetry class and the independent global search (certify.py).

    Passive efficiency has no finite optimum (it rises towards its T -> infinity supremum as the gait
    slows and shrinks): a better efficiency gait found at the continuation's last bounds does not
    replace the reported one (the gap records it); for speed it does.
    """
    t0 = time.perf_counter()
    adopt = problem.objective != 'efficiency'
    problem.configure(amplitude_floor=floor)
    local_best = float(best_f)
    c_best, T_best = problem.unpack(best)
    limit = problem.joint_limits[list(problem.swimmer.driven_joints)]
    starts = [('time reversed', time_reversed(c_best), T_best)]
    starts += [('out of the T/2-periodic class', p, T_best) for p in out_of_class(c_best, limit)]
    if MODES[mode]['reflections']:
        starts.append(('mirror image', mirror(c_best), T_best))
        for i, (c, T) in enumerate(seeds):
            starts += [(f'seed {i + 1} time reversed', time_reversed(c), T),
                       (f'seed {i + 1} mirror image', mirror(c), T)]
    restarts = []
    lo, hi = np.exp(bounds[-1][0]), np.exp(bounds[-1][1])
    for name, c, T in starts:
        res, it = _run_slsqp(problem, problem.pack(c, float(np.clip(T, lo, hi))), bounds, max_iterations, progress,
                             should_stop, f'{objective} {name} restart', iters, ftol=ftol)
        iters += it
        f = float(problem.evaluate(res.x)['f']) if _feasible(problem, res.x) else None
        restarts.append({'start': name, 'start_class': symmetry_class(c), 'value': f})
        if adopt and f is not None and f > best_f * (1 + IMPROVEMENT):
            best, best_f, converged = res.x, f, res.status != ITERATION_LIMIT
    budget = [c for c in (getattr(problem, 'extra_constraints', None) or ()) if isinstance(c, PowerBudget)]

    def adjust(xs):     # Sobol' samples moved to the period at which they use the power budget
        moved = seeds_at_power(problem, [problem.unpack(x) for x in xs], budget[0].power, bounds)
        return [problem.pack(c, T) for c, T in moved]
    xg, fg, info = global_search(problem, bounds, mode, should_stop, adjust=adjust if budget else None, ftol=ftol)
    iters += info['iterations']
    improved = adopt and xg is not None and fg > best_f * (1 + IMPROVEMENT)
    if improved:    # the search's gait, polished to convergence (its polish had a short iteration budget)
        res, it = _run_slsqp(problem, xg, bounds, max_iterations, progress, should_stop,
                             f'{objective} global-search polish', iters, ftol=ftol)
        iters += it
        best, best_f, converged = xg, fg, False
        if _feasible(problem, res.x) and float(problem.evaluate(res.x)['f']) >= fg:
            best, best_f, converged = res.x, float(problem.evaluate(res.x)['f']), res.status != ITERATION_LIMIT
    problem.configure(amplitude_floor=None)
    cert = certificate(mode, float(best_f), [c for c, _ in seeds], restarts, info, improved, local_best,
                       time.perf_counter() - t0)
    cert['result_class'] = symmetry_class(problem.unpack(best)[0])
    return best, best_f, converged, iters, cert


def _at_power(swimmer, ev, power, order, joint_limit, frame, waypoints, max_iterations, mode) -> dict:
    """Budget entries of a speed-at-power result and the fully actuated body's speed at the same power."""
    from .fully_actuated import optimize_fully_actuated
    out = {'power_budget': power, 'power_budget_binding': bool(ev.average_power >= power * (1 - 1e-3))}
    fa = optimize_fully_actuated(swimmer, order, joint_limit, frame, waypoints, max_iterations, certify=mode)
    if fa.success:
        out.update(fully_actuated_share(swimmer, ev.net_speed, power, fa))
    return out


def optimize_passive(swimmer, objective='speed', fourier_order=4, joint_limit=2.0, frame=DEFAULT_FRAME,
                     waypoints=100, max_iterations=200, progress=None, should_stop=lambda: False,
                     seeds=None, efficiency_tolerance=0.01, zero_net_rotation=True,
                     certify='default', power=None) -> OptimizationResult:
    """Passive speed, efficiency or speed at the average power budget ``power`` (objective 'speed-at-power')."""
    t0 = time.perf_counter()
    mode = check_mode(certify)
    at_power = objective == 'speed-at-power'
    inner = 'speed' if at_power else objective
    frame = check_frame(frame)
    order = int(fourier_order)
    Tc = corner_period(swimmer)
    seeds = seeds if seeds is not None else _seeds(swimmer, order, joint_limit, inner)
    # the passive swimmer's direction of travel is fixed by its dynamics: take it from a seed
    problem = PassiveProblem(swimmer, inner, fourier_order=order, waypoints=waypoints, frame=frame,
                             joint_limit=joint_limit, zero_net_rotation=zero_net_rotation)
    o = problem.evaluate(problem.pack(*seeds[0]))
    problem.configure(direction=1.0 if (not o['ok'] or o['g'][0] >= 0) else -1.0)
    m = 2 * order + 1
    lower = max(np.log(min(Tc, float(corner_periods(swimmer)[-1])) / 50), np.log(PERIOD_RANGE[0]))
    drive_bounds = [(-problem.joint_limits[j], problem.joint_limits[j])
                    for j in swimmer.driven_joints for _ in range(m)]

    def period_bounds(cap):
        return [(lower, min(np.log(cap * Tc), np.log(PERIOD_RANGE[1])))]
    best, best_f, iters, failures, converged = None, -np.inf, 0, [], True
    stages = []
    try:
        if inner == 'speed':
            bounds = drive_bounds + period_bounds(20)
            if at_power:
                problem.extra_constraints = [PowerBudget(problem, power)]
                seeds = seeds_at_power(problem, seeds, float(power), bounds)
            best, best_f, iters, failures, converged = _multistart(problem, seeds, bounds, max_iterations,
                                                                   progress, should_stop, objective, iters)
            best_bounds, best_floor = bounds[-1], None
        else:
            # Efficiency keeps creeping up as the period grows and (Purcell) the gait shrinks: the
            # paper's "vanishing gains".  Continuation: each stage doubles the period cap and halves
            # a floor on the drive's rms amplitude; stop when a stage gains less than
            # `efficiency_tolerance` (relative).  Constraints that stay inactive (T-link: a large
            # gait is best) do not matter.
            cap, floor = EFFICIENCY_FIRST_CAP, EFFICIENCY_FIRST_FLOOR * joint_limit
            while True:
                bounds = drive_bounds + period_bounds(cap)
                problem.configure(amplitude_floor=floor)
                if best is None:
                    start = seeds
                else:   # warm start, plus a fresh full-amplitude seed at the new cap
                    fresh = np.zeros_like(np.asarray(seeds[0][0], float))
                    fresh[..., 2] = np.asarray(seeds[0][0], float)[..., 2]
                    start = [problem.unpack(best), (fresh, cap * Tc)]
                x, f, iters, fails, ok = _multistart(problem, start, bounds, max_iterations, progress, should_stop,
                                                 f'{objective} (T <= {cap:g} T_c, rms alpha1 >= {floor:.3g})',
                                                 iters, ftol=EFFICIENCY_FTOL)
                failures += fails
                if x is None:
                    break
                gain = f / best_f - 1 if best is not None else np.inf
                stages.append({'period_cap_over_corner_period': cap, 'alpha1_rms_floor': floor, 'efficiency': f,
                               'gain': None if not np.isfinite(gain) else gain})
                if best is None or f > best_f:
                    best, best_f, converged, best_bounds, best_floor = x, f, ok, bounds[-1], floor
                if gain < efficiency_tolerance or cap >= EFFICIENCY_MAX_CAP:
                    break
                cap *= 2
                floor /= 2
            problem.configure(amplitude_floor=None)
        cert = None
        if mode != 'off' and best is not None:
            best, best_f, converged, iters, cert = _certify(problem, mode, objective, seeds, best, best_f, converged,
                                                            drive_bounds + [best_bounds], best_floor, max_iterations,
                                                            progress, should_stop, iters,
                                                            ftol=EFFICIENCY_FTOL if inner == 'efficiency' else 1e-10)
    except OptimizationCancelled:
        return OptimizationResult(False, 'cancelled', objective, iterations=iters,
                                  evaluations=problem.evaluations, wall_time=time.perf_counter() - t0)
    if best is None:
        return OptimizationResult(False, 'no feasible gait found (' + '; '.join(failures) + ')', objective,
                                  iterations=iters, evaluations=problem.evaluations,
                                  wall_time=time.perf_counter() - t0, seeds=len(seeds))
    c, T = problem.unpack(best)
    n_eval = max(128, problem.n)
    drives, scale, ev = within_joint_limits(swimmer, _drive_dict(swimmer, c), T, problem.joint_limits, frame, n_eval)
    drives, ev = travel_aligned(swimmer, drives, T, frame=frame, waypoints=n_eval, evaluation=ev)
    extra = {'corner_period': Tc, 'period_over_corner_period': T / Tc, 'joint_limit_scaling': scale,
             **_resolution_check(swimmer, drives, T, None, frame, n_eval, ev, objective)}

    def at(d, Ti):
        return evaluate(swimmer, d, Ti, frame=frame, waypoints=n_eval)
    limits = problem.joint_limits
    active = bool(np.any(_peaks(ev) >= limits * (1 - 1e-6)))
    floor_active = False
    if inner == 'efficiency' and best_floor is not None:
        osc = np.atleast_2d(np.asarray(c, float))[:, 1:]
        floor_active = bool(np.sqrt(0.5 * np.sum(osc ** 2)) <= best_floor * (1 + 1e-3))
    cls = classify(inner, T, best_bounds, converged, at, drives, joint_limit_active=active,
                   amplitude_floor_active=floor_active)
    law = cls.get('growth_law') or {}
    if cls['classification'] in (AT_UPPER, STILL_RISING) and inner == 'efficiency' and _three_link(swimmer):
        from .efficiency_limit import quasi_static_limit
        try:
            qs = quasi_static_limit(swimmer, drives[1], frame=frame)['efficiency_limit_translation']
            law['supremum_extrapolated'] = law.get('supremum')
            law['supremum'] = cls['supremum'] = float(qs)
            law['kind'] = 'bounded'
            law['supremum_method'] = 'quasi-static limit T -> infinity of this drive (exact, efficiency_limit.py)'
        except ValueError:
            pass
    extra.update(cls)
    peaks = _peaks(ev)              # the true peaks along the cycle (the samples' maximum is up to ~5e-4 low)
    extra['max_abs_alpha'] = peaks.tolist()
    extra['max_abs_alpha_sampled'] = ev.max_abs_alpha.tolist()
    g = ev.displacement
    gxy = float(np.hypot(g[0], g[1]))
    extra.update(net_efficiency=gxy / ev.energy if ev.energy > 0 else 0.0,
                 direction_of_travel_deg=float(np.degrees(np.arctan2(g[1], g[0]))),
                 travel_along_x=bool(abs(g[1]) <= 1e-6 * max(gxy, 1e-300) + 1e-15))
    if cert is not None:
        extra['certificate'] = cert
    if at_power:
        extra.update(_at_power(swimmer, ev, float(power), order, joint_limit, frame, waypoints, max_iterations, mode))
    extra['fourier_order'] = order
    extra['joint_limit'] = problem.joint_limit if np.ndim(problem.joint_limit) == 0 else limits.tolist()
    if inner == 'speed':
        extra.update(_fast_limit(T, lower, law))
    if objective == 'efficiency':
        ev2 = evaluate(swimmer, drives, 2 * T, frame=frame, waypoints=n_eval)

        def reported(e):       # the efficiency the message reports: |g_x|/E, or |g_xy|/E off the x axis
            if extra['travel_along_x']:
                return e.efficiency
            return float(np.hypot(*e.displacement[:2])) / e.energy if e.energy > 0 else 0.0
        eta = reported(ev)
        extra['efficiency_gain_at_double_period'] = reported(ev2) / eta - 1 if eta > 0 else None
        extra['continuation'] = stages
        last = stages[-1] if stages else {}
        extra['stopping_criterion'] = (
            f'continuation: period cap doubled from {EFFICIENCY_FIRST_CAP:g} T_c and rms drive floor halved from '
            f'{EFFICIENCY_FIRST_FLOOR * joint_limit:g} rad per stage until a stage raised the optimal efficiency by '
            f'less than {efficiency_tolerance:g} (relative) or the cap reached {EFFICIENCY_MAX_CAP:g} T_c; '
            f'stopped after {len(stages)} stages (last gain {last.get("gain")}); SLSQP ftol {EFFICIENCY_FTOL:g}')
    wall = time.perf_counter() - t0
    net = extra['net_efficiency']
    figure = ev.speed if inner == 'speed' else (ev.efficiency if extra['travel_along_x'] else net)
    unit = 'body lengths/s' if inner == 'speed' else 'per energy unit'
    what = {INTERIOR: 'optimum',
            NOT_CONVERGED: f'best gait (NOT converged: stopped at max_iterations {max_iterations})',
            AT_LOWER: 'best gait at the shortest allowed period (a limit, not an optimum)',
            AT_UPPER: 'best gait at the continuation\'s last bounds (period cap, drive amplitude floor: a limit, '
                      'not an optimum)',
            STILL_RISING: 'best gait where the continuation stopped (a limit, not an optimum)'}
    what = what[cls['classification']]
    lim = extra['joint_limit']
    lim_txt = f'{lim:g} rad' if np.ndim(lim) == 0 else '(' + ', '.join(f'{v:g}' for v in lim) + ') rad'
    msg = (f'{swimmer.name} passive {objective} {what}: {inner} {figure:.6g} {unit}, period {T:.4g} s, '
           f'max |alpha| {peaks.max():.3f} rad (joint limit {lim_txt}'
           f'{", active" if active else ""}), Fourier order {order}, {iters} iterations, {wall:.2f} s')
    if not extra['travel_along_x']:
        msg += (f"; no start phase puts the travel on the frame's x axis: net speed {ev.net_speed:.6g}, net "
                f"efficiency {extra['net_efficiency']:.6g}, direction {extra['direction_of_travel_deg']:.1f} deg")
    if at_power:
        msg += (f"; average power {ev.average_power:.4g} of the budget {float(power):.4g}"
                + (f", {100 * extra['share_of_fully_actuated']:.3g} % of the fully actuated speed at that power"
                   if extra.get('share_of_fully_actuated') is not None else ''))
    msg += describe(cls, inner) + note(cert)
    msg += _resolution_note(extra)
    if progress is not None:        # the last progress line is the reported figure
        progress(iters, float(figure), f'{objective} reported (joint-limit scaled, travel-aligned)')
    return OptimizationResult(True, msg, objective, period=T, evaluation=ev, iterations=iters,
                              evaluations=problem.evaluations,
                              wall_time=wall, seeds=len(seeds), extra=extra,
                              converged=bool(converged and is_interior(cls)))
