"""SLSQP on a GaitProblem: one scaled run, the feasibility test, and the multistart over seeds."""
from __future__ import annotations

import numpy as np

from .problem import PassiveProblem
from .result import OptimizationCancelled
from .seeds import _symmetry_broken

ITERATION_LIMIT = 9    # scipy SLSQP status: 'Iteration limit reached'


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
    constraints += [{'type': 'ineq', 'fun': c.fun, 'jac': c.jac} for c in extra_constraints(problem)]
    from scipy.optimize import minimize   # here, not at import: a cached optimum needs no scipy.optimize
    res = minimize(fun, x0, jac=jac, method='SLSQP', bounds=bounds, constraints=constraints,
                   callback=callback, options={'maxiter': int(max_iterations), 'ftol': ftol})
    return res, history['it']


def _feasible(problem, x, tol=1e-6):
    o = problem.evaluate(x)
    ok = o['ok'] and np.min(o['cons']) >= -tol
    if ok and problem.zero_net_rotation:   # heading change negligible next to the progress made
        ok = abs(o['g'][2]) <= 1e-6 + 1e-3 * abs(o['g'][0])
    return ok and all(float(np.min(c.fun(x))) >= -tol for c in extra_constraints(problem))


def extra_constraints(problem) -> tuple:
    """Inequality constraints (fun(x) >= 0, jac(x)) set on a problem besides its own.

    E.g. the power budget of the speed-at-power objective (budget.py).
    """
    return tuple(getattr(problem, 'extra_constraints', ()) or ())


def _multistart(problem, seeds, bounds, max_iterations, progress, should_stop, label, iters, ftol=1e-10):
    """Run SLSQP from every seed; restart from symmetry-broken copies of a half-wave symmetric
    result (SLSQP cannot leave the symmetric subspace: the gradient has no component out of it);
    then polish the best feasible result once more.

    Returns (best x, best f, iterations, failures, converged); converged is False when the best
    x comes from a run that stopped at the iteration limit (SLSQP status 9).
    """
    best, best_f, failures, converged = None, -np.inf, [], True

    def run(x0, name):
        nonlocal best, best_f, iters, converged
        res, it = _run_slsqp(problem, x0, bounds, max_iterations, progress, should_stop, f'{label} {name}',
                             iters, ftol=ftol)
        iters += it
        if _feasible(problem, res.x):
            f = problem.evaluate(res.x)['f']
            if f > best_f:
                best, best_f, converged = res.x, f, res.status != ITERATION_LIMIT
            return res.x
        failures.append(f'{name}: {res.message}')
        return None

    for i, (c, T) in enumerate(seeds):
        run(problem.pack(c, np.clip(T, np.exp(bounds[-1][0]), np.exp(bounds[-1][1]))), f'seed {i + 1}/{len(seeds)}')
    if best is not None and isinstance(problem, PassiveProblem) and problem.drives == 1:
        c, T = problem.unpack(best)
        limit = float(problem.joint_limits[problem.swimmer.driven_joints[0]])
        for j, p in enumerate(_symmetry_broken(c, limit)):
            run(problem.pack(p, T), f'symmetry-broken restart {j + 1}')
    if best is not None and len(seeds) > 1:
        res, it = _run_slsqp(problem, best, bounds, max_iterations, progress, should_stop,
                             f'{label} polish', iters, ftol=ftol)
        iters += it
        converged = res.status != ITERATION_LIMIT
        if _feasible(problem, res.x) and problem.evaluate(res.x)['f'] >= best_f:
            best, best_f = res.x, problem.evaluate(res.x)['f']
    return best, best_f, iters, failures, converged
