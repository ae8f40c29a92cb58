"""SLSQP's safeguard against steps onto gaits that do not exist (evaluations that fail).

A synthetic problem with a hidden region where its evaluation fails (as a passive chain's does where
its passive joint has no attracting limit cycle): SLSQP alone ends on a point that does not exist;
the safeguarded run ends on one that does, no worse than its start, honestly marked as not converged
when the best point lies against the hidden wall, and unchanged where the optimum is inside.
"""
import numpy as np
import pytest

from passive_swimmer_ros.optimize.slsqp import ITERATION_LIMIT, _run_slsqp, _slsqp_once

BOUNDS = [(-2.0, 2.0)] * 3


class HiddenWall:
    """Maximise a smooth hill around ``target`` subject to |x| <= 2 and x_1 = x_2^2 / 2 - 0.1; the
    evaluation fails where x_0 > ``wall`` (the problem cannot tell SLSQP so: no constraint there).
    """

    zero_net_rotation = True
    constraint_count = 1

    def __init__(self, wall, target):
        self.wall, self.target = float(wall), np.asarray(target, float)

    def evaluate(self, x):
        x = np.asarray(x, float)
        if x[0] > self.wall:
            return {'ok': False, 'reason': 'no limit cycle here'}
        d = x - self.target
        dg = np.zeros((3, 3))
        dg[1, 2], dg[2, 2] = 1.0, -x[2]
        return {'ok': True, 'f': 10 - d @ d - 0.3 * (d @ d) ** 2, 'df': -2 * d - 1.2 * (d @ d) * d,
                'g': np.array([0.0, 0.0, x[1] - 0.5 * x[2] ** 2 + 0.1]), 'dg': dg,
                'cons': np.array([4 - x @ x]), 'cons_jac': -2 * x[None, :]}


def _run(problem, x0):
    return _run_slsqp(problem, np.array(x0, float), BOUNDS, 200, None, lambda: False, 'test')[0]


@pytest.mark.parametrize('x0', [[-1.5, 0, 0], [-1, 1, 1], [0, -1, 0.5]])
def test_a_run_never_ends_on_a_point_that_does_not_exist(x0):
    problem = HiddenWall(0.6, [1.5, 0.3, 0.2])
    alone = _slsqp_once(problem, np.array(x0, float), BOUNDS, 200, None, lambda: False, 'test', 0, 1e-10)[0]
    assert not problem.evaluate(alone.x)['ok']           # the failure mode: SLSQP accepts the failed step
    res = _run(problem, x0)
    o = problem.evaluate(res.x)
    assert o['ok'] and o['f'] >= problem.evaluate(x0)['f']
    assert res.x[0] > 0.5                                  # it walked up to the hidden wall ...
    assert res.status == ITERATION_LIMIT                   # ... and says it did not converge there


@pytest.mark.parametrize('x0', [[-1, 1, 1], [0, -1, 0.5], [-2, -1, -1]])
def test_an_interior_optimum_is_found_as_without_the_safeguard(x0):
    problem = HiddenWall(0.7, [0.5, 0.3, 0.2])
    alone = _slsqp_once(problem, np.array(x0, float), BOUNDS, 200, None, lambda: False, 'test', 0, 1e-10)[0]
    res = _run(problem, x0)
    assert res.status == 0 and np.allclose(res.x, alone.x, atol=1e-12)
    assert abs(problem.evaluate(res.x)['g'][2]) < 1e-9
