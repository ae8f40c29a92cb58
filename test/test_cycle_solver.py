"""The per-cycle solver (physics/cycle_solver.py) against the node's integrator (SwimmerSim) and DOP853.

Independent facts checked: the library-gait switch sequence straight -> sharpest left -> sharpest
right -> straight swum by SwitchingSwim on CycleSolver and on SwimmerSim (the node's integrator,
chunked collocation with its own error control) gives the same states at every cycle boundary and
the same outputs between them; one switched cycle converges in the node count onto DOP853 at a
tight tolerance; the driven angles are continuous across switches and the passive state is carried
over; a repeated cycle is re-used only from the same start state (1e-10 rad) and is then the cycle
solved again; two passive joints (the dense Newton path) agree with SwimmerSim too.
"""
from __future__ import annotations

import numpy as np
import pytest

from passive_swimmer_ros.navigation.library import shipped_library
from passive_swimmer_ros.navigation.swim import SwitchingSwim, gait_of
from passive_swimmer_ros.physics import fourier, make_chain
from passive_swimmer_ros.physics.cycle_solver import DEFAULT_REUSE, CycleSolver
from passive_swimmer_ros.physics.gait_input import Drive, Gait
from passive_swimmer_ros.physics.simulation import SwimmerSim


@pytest.fixture(scope='module')
def lib():
    return shipped_library('purcell')


def _sequence(lib):
    s0 = lib.nearest(0.0)
    return [s0, len(lib.entries) - 1, 0, s0] + [s0] * 5      # straight, sharpest left, sharpest right, straight


def test_switch_sequence_agrees_with_the_node_s_integrator(lib):
    sw = lib.swimmer()
    order = _sequence(lib)
    a = SwitchingSwim(sw, lib, order[0], solver='cycle')
    b = SwitchingSwim(sw, lib, order[0], solver='simulator')
    for i in order:
        t0 = a.t
        ra, rb = a.cycle(i), b.cycle(i)
        assert ra.t1 == rb.t1 and ra.switched == rb.switched
        yb = b.sim.state([b.t])[0]
        assert np.abs(a._y - yb).max() < 1e-9                                  # r_p, x, y, theta, E at t1
        assert np.abs(ra.frame1 - rb.frame1).max() < 1e-9
        assert ra.transient == pytest.approx(rb.transient, abs=1e-9)
        assert ra.energy == pytest.approx(rb.energy, abs=1e-9)
        t = np.linspace(t0, a.t, 41)                                           # between the boundaries
        oa, ob = a.outputs(t), b.outputs(t)
        for name, tol in (('alpha', 1e-9), ('pose', 1e-9), ('tau', 1e-9), ('energy', 1e-9),
                          ('alpha_dot', 1e-8), ('xi', 1e-8)):
            assert np.abs(oa[name] - ob[name]).max() < tol, name
    tr = [r.transient for r in a.records]
    assert max(tr[1:4]) > 5e-3 and tr[-1] < 1e-6          # the transient after the switches, integrated, decays


def test_driven_angles_continuous_and_passive_state_carried_over(lib):
    sw = lib.swimmer()
    s = SwitchingSwim(sw, lib, lib.nearest(0.0))
    L = s.layout
    for i in _sequence(lib)[:5]:
        tb, y_before = s.t, s._y.copy()
        rec = s.cycle(i)
        sol = s._solutions[-1]
        # the state at the switch is the previous cycle's end, exactly (nothing restarted or reset)
        assert np.array_equal(sol.y0, y_before) and np.array_equal(sol.Yrel[0, 0, L.passive], y_before[L.passive])
        if tb == 0.0:
            continue
        out = s.outputs(np.array([tb - 1e-7, tb + 1e-7]))      # one side in each cycle's solution
        a, ad = out['alpha'], out['alpha_dot']
        assert abs(a[1, 0] - a[0, 0]) < 1e-6 + 2e-7 * np.abs(ad[:, 0]).max()      # driven: blended, continuous
        assert abs(ad[1, 0] - ad[0, 0]) < 1e-4
        assert abs(a[1, 1] - a[0, 1]) < 1e-9 + 2e-7 * np.abs(ad[:, 1]).max()      # passive: carried over
        if rec.switched:
            assert rec.angle_jump > 0.1                         # (what the blend removes)


def test_one_switched_cycle_converges_in_nodes_onto_dop853(lib):
    """Straight -> sharpest left from the straight gait's limit cycle: the cycle's end state and 95
    states within it, for 24 to 64 nodes per piece, against DOP853 at rtol 1e-12.
    """
    sw = lib.swimmer()
    s0, left = lib.nearest(0.0), len(lib.entries) - 1
    e0, e1 = lib.entries[s0], lib.entries[left]
    g0, g1 = gait_of(sw, e0.drives, e0.period), gait_of(sw, e1.drives, e1.period)
    d0 = Drive(g0, 0.0)
    drive = Drive(g1, e0.period, previous=d0, transition=0.5 * e1.period)
    ref = SwimmerSim(sw, passive=e0.passive_start, tolerance=1e-12, integrator='dop853')
    ref.start(d0, 0.0)
    y0 = ref.state([e0.period])[0]
    ref.start(drive, e0.period)
    t1 = e0.period + e1.period
    t = np.linspace(e0.period, t1, 97)[1:-1]
    want_end, want = ref.state([t1])[0], ref.state(t)
    for nodes, piece in ((24, 0.125), (32, 0.2), (48, 0.25), (64, 0.5)):
        sol = CycleSolver(sw, nodes=nodes, piece=piece).solve(drive, e0.period, t1, y0)
        assert np.abs(sol.end_state - want_end).max() < 1e-9, nodes
        assert np.abs(sol.state(t) - want).max() < 1e-9, nodes


def test_a_repeated_cycle_is_reused_only_from_the_same_state(lib):
    sw = lib.swimmer()
    e = lib.straight
    drive = Drive(gait_of(sw, e.drives, e.period), 0.0)
    y0 = np.r_[e.passive_start, 0.0, 0.0, 0.0, 0.0]
    solver = CycleSolver(sw)
    first = solver.solve(drive, 0.0, e.period, y0, key='straight')
    assert not first.reused and DEFAULT_REUSE == 1e-10
    near = solver.solve(drive, e.period, 2 * e.period, y0 + np.r_[0.5e-10, 0.3, -0.2, 0.1, 2.0], key='straight')
    assert near.reused and near.calls == 0
    far_y = y0 + np.r_[1e-7, 0, 0, 0, 0]
    far = solver.solve(drive, 0.0, e.period, far_y, key='straight')
    assert not far.reused
    # the re-used cycle is the cycle solved afresh from that state (to the re-use tolerance)
    fresh = CycleSolver(sw, reuse=0.0).solve(drive, e.period, 2 * e.period, y0 + np.r_[0.5e-10, 0.3, -0.2, 0.1, 2.0])
    assert np.abs(near.end_state - fresh.end_state).max() < 2e-10
    t = np.linspace(e.period, 2 * e.period, 23)
    assert np.abs(near.values(t) - fresh.values(t)).max() < 2e-10
    # a swim that stays on one gait ends up re-using its settled cycle, and agrees with solving every cycle
    a = SwitchingSwim(sw, lib, lib.nearest(0.0), start='rest')
    b = SwitchingSwim(sw, lib, lib.nearest(0.0), start='rest', reuse=0.0)
    for _ in range(16):
        a.cycle(lib.nearest(0.0))
        b.cycle(lib.nearest(0.0))
    assert a.solver.stats['reused'] >= 3 and b.solver.stats['reused'] == 0
    assert np.abs(a._y - b._y).max() < 1e-9


def test_two_passive_joints_agree_with_the_node_s_integrator():
    """A four-link chain, joint 1 driven and joints 2, 3 passive (Newton's dense P x P blocks), from rest,
    switching to a second gait with a blend: CycleSolver against SwimmerSim at every boundary.
    """
    sw = make_chain(4, passive=[2, 3], stiffness=0.02)

    def gait(c, period):
        c = np.asarray(c, float)
        times = np.arange(12) / 12 * period
        return Gait(period, times, fourier.evaluate_at(c, times / period)[0], 'fourier', c)
    g0, g1 = gait([0.0, 0.9, 0.0, 0.0, 0.2], 1.3), gait([0.3, 0.7, 0.3, 0.1, 0.0], 1.1)
    d0 = Drive(g0, 0.0)
    d1 = Drive(g1, 2 * g0.period, previous=d0, transition=0.6 * g1.period)
    sim = SwimmerSim(sw, tolerance=1e-10)
    sim.start(d0, 0.0)
    solver = CycleSolver(sw)
    y = sim.y0.copy()
    bounds = [0.0, g0.period, 2 * g0.period, 2 * g0.period + g1.period, 2 * g0.period + 2 * g1.period]
    for k, (t0, t1) in enumerate(zip(bounds[:-1], bounds[1:])):
        drive = d0 if k < 2 else d1
        if k == 2:
            sim.start(d1, t0)
        sol = solver.solve(drive, t0, t1, y)
        y = sol.end_state
        assert np.abs(y - sim.state([t1])[0]).max() < 1e-9
        t = np.linspace(t0, t1, 17)
        assert np.abs(sol.state(t) - sim.state(t)).max() < 1e-8
    assert solver.stats['physics_calls'] > 0 and solver.stats['jacobians'] > 0


def test_bad_arguments_are_refused(lib):
    with pytest.raises(ValueError, match='no passive joint'):
        CycleSolver(lib.swimmer().fully_actuated())
    with pytest.raises(ValueError, match='tolerance'):
        CycleSolver(lib.swimmer(), tolerance=0)
    with pytest.raises(ValueError, match='solver'):
        SwitchingSwim(lib.swimmer(), lib, 0, solver='euler')
