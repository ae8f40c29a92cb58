"""Turning gaits, the gait library, gait switching and the offline swim to a goal (no ROS).

Independent facts checked: the curvature constraint against the exact simulator's rotation per
cycle (SwimmerSim, not the optimizer's own reconstruction); the constraint's gradient against
central differences; the mirror symmetry against an independent optimization at -kappa; the
library's smoothness in kappa; the driven angles' continuity across a switch on the simulator's
own drive; goals reached in the exact simulation.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from passive_swimmer_ros.navigation.library import GaitLibrary, mirror_drives, shipped_library
from passive_swimmer_ros.optimize.problem import PassiveProblem
from passive_swimmer_ros.optimize.turning import optimize_turning, passive_figures, turning_constraint
from passive_swimmer_ros.physics import evaluate_chain
from passive_swimmer_ros.physics.gait_input import Drive
from passive_swimmer_ros.physics.reconstruction import se2_between
from passive_swimmer_ros.physics.simulation import SwimmerSim


@pytest.fixture(scope='module', params=['purcell', 'tlink'])
def lib(request):
    lib = shipped_library(request.param)
    assert lib is not None, f'no shipped library for {request.param}'
    return lib


def _start(entry):
    return np.stack([entry.drives[j] for j in sorted(entry.drives)]), entry.period


def test_library_round_trip(lib, tmp_path):
    p = lib.save(tmp_path / 'lib.json')
    back = GaitLibrary.load(p)
    assert np.allclose(back.kappas, lib.kappas)
    assert back.swimmer().describe() == lib.swimmer().describe()
    with pytest.raises(ValueError, match='not a gait library'):
        (tmp_path / 'bad.json').write_text('{"format": "x"}')
        GaitLibrary.load(tmp_path / 'bad.json')


def test_library_entries_are_what_they_say(lib):
    """Every entry's stored figures are the exact evaluation of its gait (curvature met to 1e-5),
    at the library's power budget, and the straight entry has zero net rotation.
    """
    sw = lib.swimmer()
    for e in lib.entries[::4]:
        ev = evaluate_chain(sw, e.drives, e.period, frame=lib.frame, waypoints=128)
        g = ev.displacement
        assert np.allclose(g, e.g, atol=1e-10)
        # (the straight entry is the straight optimizer's: |g_theta| <= 1e-6 + 1e-3 |g_x|)
        assert g[2] == pytest.approx(e.kappa * math.hypot(g[0], g[1]), abs=1e-5 * (1 + abs(e.kappa)) * abs(g[0]) + 2e-6)
        assert ev.average_power <= lib.power_budget * (1 + 1e-5)
    assert abs(lib.straight.g[2]) < 2e-6


def test_turning_rotation_predicted_vs_simulated(lib):
    """The exact simulator (started on the limit cycle) turns by the predicted g_theta per cycle."""
    sw = lib.swimmer()
    from passive_swimmer_ros.navigation.swim import gait_of
    for e in (lib.entries[-1], lib.entries[len(lib.entries) // 2 + 2]):
        sim = SwimmerSim(sw, passive=e.passive_start, tolerance=1e-10)
        sim.start(Drive(gait_of(sw, e.drives, e.period), 0.0), 0.0)
        L = sim.layout
        y = sim.state([0.0, e.period, 2 * e.period])
        for c in range(2):
            measured = se2_between(y[c, L.pose], y[c + 1, L.pose])
            assert measured[2] == pytest.approx(e.g_base[2], abs=1e-7)
            assert np.allclose(measured[:2], e.g_base[:2], atol=1e-7)
        assert abs(e.g_base[2]) > 1e-3          # it does turn


def test_turning_gradient_exact():
    """dh/dx of the curvature equality (and the speed / power gradients) against central differences."""
    lib = shipped_library('purcell')
    sw = lib.swimmer()
    e = lib.entries[-3]
    prob = PassiveProblem(sw, 'efficiency', fourier_order=lib.fourier_order, waypoints=100, zero_net_rotation=False)
    x = prob.pack(*_start(e))
    o = prob.evaluate(x)
    h, dh = turning_constraint(o, kappa=1.3)
    s, ds, p, dp = passive_figures(o)
    rng = np.random.default_rng(1)
    for _ in range(3):
        v = rng.normal(size=x.size)
        eps = 1e-6
        op, om = prob.evaluate(x + eps * v), prob.evaluate(x - eps * v)
        fd = (turning_constraint(op, kappa=1.3)[0] - turning_constraint(om, kappa=1.3)[0]) / (2 * eps)
        assert dh @ v == pytest.approx(fd, rel=1e-5, abs=1e-10)
        fds = (passive_figures(op)[0] - passive_figures(om)[0]) / (2 * eps)
        fdp = (passive_figures(op)[2] - passive_figures(om)[2]) / (2 * eps)
        assert ds @ v == pytest.approx(fds, rel=1e-5, abs=1e-10)
        assert dp @ v == pytest.approx(fdp, rel=1e-5, abs=1e-10)
    assert h == pytest.approx(o['g'][2] - 1.3 * math.hypot(*o['g'][:2]))
    assert s > 0 and p > 0


def test_optimize_turning_meets_constraint_and_mirror():
    """A new curvature between two entries, optimized from the library's interpolation: the constraint
    holds in the exact evaluation; optimized independently at -kappa (from the straight gait) it gives
    the same speed and the mirrored gait.
    """
    lib = shipped_library('purcell')
    sw = lib.swimmer()
    k = 0.5 * (lib.entries[-2].kappa + lib.entries[-3].kappa)
    d, T = lib.gait_at(k)
    start = (np.stack([d[j] for j in sorted(d)]), T)
    g = optimize_turning(sw, kappa=k, start=start, power_budget=lib.power_budget)
    assert g.success, g.message
    ev = g.evaluate()
    assert ev.displacement[2] / math.hypot(*ev.displacement[:2]) == pytest.approx(k, rel=1e-5)
    # the interpolated start is already near the optimum: smooth in kappa
    ev0 = evaluate_chain(sw, d, T, frame=lib.frame)
    assert abs(ev0.displacement[2] / math.hypot(*ev0.displacement[:2]) / k - 1) < 0.05
    assert ev0.net_speed == pytest.approx(g.speed, rel=0.03)
    # -kappa from the straight gait (not from the mirror)
    plus, minus = lib.entries[-3], lib.entries[2]
    assert minus.kappa == pytest.approx(-plus.kappa)
    m = optimize_turning(sw, kappa=minus.kappa, start=_start(lib.straight), power_budget=lib.power_budget)
    assert m.success, m.message
    assert m.speed == pytest.approx(minus.speed, rel=1e-4)
    assert m.speed == pytest.approx(plus.speed, rel=0.03)
    assert np.allclose(m.drives[1], minus.drives[1], atol=1e-2)
    assert np.allclose(m.drives[1], mirror_drives(plus.drives)[1], atol=0.1)


def test_library_smooth_and_symmetric(lib):
    k = lib.kappas
    assert np.allclose(k, -k[::-1])
    C = np.array([e.coefficient_matrix().ravel() for e in lib.entries])
    P = np.log([e.period for e in lib.entries])
    speeds = np.array([e.speed for e in lib.entries])
    mid = len(k) // 2
    # mirror: speed even in kappa, rotation odd (to the ~1 % by which the half-period later start of the
    # mirrored gait moves the frame origin on the body)
    assert np.allclose(speeds, speeds[::-1], rtol=0.03)
    rates = np.array([e.turn_rate for e in lib.entries])
    assert np.allclose(rates, -rates[::-1], rtol=0.05, atol=0.02 * np.abs(rates).max())
    curv = np.array([e.g[2] / math.hypot(*e.g[:2]) for e in lib.entries])
    assert np.allclose(curv, k, rtol=1e-5, atol=1e-3)
    purcell = lib.swimmer_definition['kind'] == 'purcell'
    assert np.allclose(np.exp(P), np.exp(P[::-1]), rtol=0.05 if purcell else 0.15)
    # smooth: neighbouring gaits are close (no phase jumps), including across kappa = 0.  Not so the
    # T-link (docs/navigation.md): its straight optimum is not half-wave symmetric, so it has a mirror
    # twin of the same speed, and the faster turning gaits at |kappa| 0.86 continue from the twin
    step = np.abs(np.diff(C, axis=0)).max(axis=1)
    assert step.max() < (0.3 if purcell else 1.5), step
    assert np.abs(np.diff(P)).max() < (0.3 if purcell else 0.5)
    if purcell:
        assert max(step[mid - 1], step[mid]) < 1.5 * np.median(step)
    assert lib.kappa_max == pytest.approx(k[-1])
    # kappa_max is the fastest turn: the turn rate peaks at the end of the family
    rates = np.array([e.turn_rate for e in lib.entries])
    assert np.argmax(rates) >= len(k) - 2


def test_switching_keeps_driven_angles_continuous():
    from passive_swimmer_ros.navigation.swim import SwitchingSwim
    lib = shipped_library('purcell')
    sw = lib.swimmer()
    s = SwitchingSwim(sw, lib, lib.nearest(0.0))
    order = [lib.nearest(0.0), len(lib.entries) - 1, 0] + [lib.nearest(0.0)] * 6
    for i in order:
        tb = s.t
        rec = s.cycle(i)
        out = s.outputs(np.array([max(tb - 1e-7, 0.0), tb + 1e-7]))
        a, ad = out['alpha'][:, 0], out['alpha_dot'][:, 0]
        assert abs(a[1] - a[0]) < 1e-6 + 2e-7 * np.abs(ad).max()
        assert abs(ad[1] - ad[0]) < 1e-4
        assert np.isfinite(rec.transient)
    # a switch from the sharpest left to the sharpest right turn moves the mean of the stroke by ~2 rad:
    # unblended the drive would jump by angle_jump; the transient (measured - predicted displacement per
    # cycle, body centroid) is largest in the blended cycle and decays as the passive joint settles
    tr = [r.transient for r in s.records]
    print('transients (BL per cycle):', ['%.2e' % v for v in tr], 'jumps', [round(r.angle_jump, 3) for r in s.records])
    assert max(r.angle_jump for r in s.records if r.switched) > 1.0
    assert max(tr) < 0.05
    assert tr[-1] < 1e-3 * max(tr) and tr[-1] < tr[-2] < tr[-3]


@pytest.mark.parametrize('name, goal, law', [('purcell', (0.0, 0.3), 'pursuit'), ('purcell', (-0.3, 0.0), 'pursuit'),
                                             ('tlink', (0.0, 0.3), 'lookahead')])
def test_navigate_reaches_goal(name, goal, law):
    from passive_swimmer_ros.navigation.navigate import navigate
    lib = shipped_library(name)
    res = navigate(lib.swimmer(), lib, goal, max_cycles=1500, law=law)
    assert res.reached, res.message
    assert res.final_error <= 0.05
    assert res.time >= 0.5 * res.lower_bound_time


def test_tlink_lookahead_reaches_the_goal_it_orbited():
    """The bench's T-link goal 0.3 BL at 225 deg (bearing from the travel heading at the start), exact model:
    the lookahead used to settle onto an orbit 0.32 BL from it, switching between the sharpest right turn
    and the straight gait every cycle (docs/navigation.md).
    """
    from passive_swimmer_ros.navigation.navigate import navigate
    from passive_swimmer_ros.navigation.pursuit import PurePursuit
    from passive_swimmer_ros.navigation.swim import SwitchingSwim
    lib = shipped_library('tlink')
    p = SwitchingSwim(lib.swimmer(), lib, lib.nearest(0.0)).frame_pose
    h = PurePursuit(lib).travel_heading(p) + math.radians(225)
    goal = (p[0] + 0.3 * math.cos(h), p[1] + 0.3 * math.sin(h))
    res = navigate(lib.swimmer(), lib, goal, max_cycles=400, law='lookahead')
    assert res.reached, res.message
    assert res.switches < 0.2 * res.cycles          # no longer a switch every cycle


def test_switch_offsets_predict_where_a_switch_settles():
    """The pose an entry's polygon starts from after a switch (switch_offsets, from the library's model)
    against the swim of that switch: the T-link's frame turns by ~0.1 rad more in the switch from the
    sharpest right turn to the straight gait than the straight gait's polygon (which turns by 0) says.
    """
    from passive_swimmer_ros.navigation.pursuit import switch_offsets
    from passive_swimmer_ros.navigation.swim import SwitchingSwim
    from passive_swimmer_ros.physics.reconstruction import se2_compose
    lib = shipped_library('tlink')
    running, j = 0, lib.nearest(0.0)
    off = switch_offsets(lib, running)
    assert np.all(off[running] == 0)
    assert 0.08 < off[j][2] < 0.12
    s = SwitchingSwim(lib.swimmer(), lib, running)
    start = s.frame_pose.copy()
    predicted = se2_compose(start, off[j])
    for _ in range(30):
        s.cycle(j)
        predicted = se2_compose(predicted, lib.entries[j].g)
    assert np.abs(s.frame_pose - predicted).max() < 3e-4


def test_settled_rejects_the_tlink_s_cycles_just_after_a_switch():
    """The T-link's passive joint relaxes by only ~0.55x per cycle after a switch: its second and third
    cycles differ by more than the law may take for the entry's own (settled), its 20th and 21st do not.
    """
    from passive_swimmer_ros.navigation.pursuit import settled
    from passive_swimmer_ros.navigation.swim import SwitchingSwim
    lib = shipped_library('tlink')
    s = SwitchingSwim(lib.swimmer(), lib, 0)
    m = [s.cycle(1).measured for _ in range(21)]
    assert not settled(m[1], m[2], lib.kappa_max)
    assert settled(m[19], m[20], lib.kappa_max)
    assert not settled(m[0], m[1] * np.nan, lib.kappa_max)


def test_lookahead_falls_back_on_the_arc_through_a_goal_abeam():
    """A T-link goal 1 BL abeam (no entry's polygon passes within the reach): the lookahead's fallback takes
    the entry nearest the arc through the goal (2 y / d^2 = 2 rad/BL: the 1.7 rad/BL entry), also where an
    entry's own start tangent puts the goal a little behind; pure pursuit's desired curvature is the
    sharpest turn there, and it swims the 0.86 rad/BL entry instead (with the model x0.8, 1242 cycles to
    the 1 BL / 90 deg goal of the bench against 512).
    """
    from passive_swimmer_ros.navigation.pursuit import Lookahead
    lib = shipped_library('tlink')
    law = Lookahead(lib)
    pose = (0.0, 0.0, 0.0)
    h = law.travel_heading(pose) + math.radians(88)
    goal = (math.cos(h), math.sin(h))
    starts = law.start_poses(pose)
    assert law._desired(pose, goal)[1] == 'pursuit'
    assert lib.entries[law._choose(starts, goal, through_goal=True)].kappa == pytest.approx(1.717, abs=1e-3)
    assert lib.entries[law._choose(starts, goal)].kappa == pytest.approx(0.858, abs=1e-3)
    assert law.choose(pose, goal) == law._choose(starts, goal, through_goal=True)


def test_navigation_on_the_cycle_solver_is_the_one_on_the_node_s_integrator():
    """The offline navigator's per-cycle solver against SwimmerSim (the node's integrator) swimming the
    same navigation: the same gaits chosen, the same cycles, the same path and transients.
    """
    from passive_swimmer_ros.navigation.navigate import navigate
    lib = shipped_library('purcell')
    a = navigate(lib.swimmer(), lib, (0.5, 0.5), solver='cycle')
    b = navigate(lib.swimmer(), lib, (0.5, 0.5), solver='simulator')
    assert a.reached and b.reached and a.cycles == b.cycles and a.switches == b.switches > 10
    assert a.chosen == b.chosen
    assert np.abs(a.boundaries - b.boundaries).max() < 1e-6
    assert a.max_transient == pytest.approx(b.max_transient, abs=1e-9)
    assert a.energy == pytest.approx(b.energy, rel=1e-9)


@pytest.mark.parametrize('goal', [(float('nan'), 0.0), (0.0, float('inf')), ('a', 1), (1e9, 0)])
def test_bad_goal_refused(goal):
    from passive_swimmer_ros.navigation.navigate import check_goal
    with pytest.raises(ValueError, match='goal'):
        check_goal(goal)


def test_cli_navigate_bag(tmp_path):
    from passive_swimmer_ros.bag.reader import BagReader
    from passive_swimmer_ros.cli.main import main
    bag = tmp_path / 'nav'
    png = tmp_path / 'nav.png'
    assert main(['navigate', '--swimmer', 'purcell', '--goal=-0.3,0.05', '--bag', str(bag), '--png', str(png),
                 '--json']) == 0
    assert png.stat().st_size > 0
    with BagReader(bag) as reader:
        counts = {t.name: n for t, n in reader.topics}
    assert {'/pose', '/joint_states', '/goal_pose', '/navigator/path', '/clock', '/odom', '/markers'} <= set(counts)
    assert counts['/goal_pose'] == counts['/navigator/path'] == 1
    assert counts['/pose'] == counts['/joint_states'] > 100


@pytest.mark.parametrize('argv', [['--goal', 'nan,0'], ['--goal', '1'], ['--goal', '0,inf'],
                                  ['--goal', '0.3,0', '--tolerance', '-1']])
def test_cli_navigate_bad_input(tmp_path, argv, capsys):
    from passive_swimmer_ros.cli.main import main
    assert main(['navigate', '--swimmer', 'purcell', '--bag', str(tmp_path / 'b')] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'error' in err[0]


@pytest.mark.parametrize('argv', [['--points', '1'], ['--joint-limit', '4'], ['--fourier-order', '0'],
                                  ['--swimmer', 'chain', '--links', '0.5,0.5']])
def test_cli_library_bad_input(tmp_path, argv, capsys):
    from passive_swimmer_ros.cli.main import main
    args = ['library', '--out', str(tmp_path / 'lib.json')] + argv
    if '--swimmer' not in argv:
        args += ['--swimmer', 'purcell']
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'error' in err[0]
    assert not (tmp_path / 'lib.json').exists()


def _first_hits_by_complex_powers(starts, geo, goal, reach):
    """The lookahead's polygons vertex by vertex, z_k = z_0 + e^{i theta_0} t (1 - w^k) / (1 - w)."""
    from passive_swimmer_ros.navigation.pursuit import HORIZON
    theta = 2 * np.arcsin(np.clip(0.5 * geo.curvature * geo.chord, -1, 1))
    t = geo.chord * np.exp(1j * (geo.tangent + 0.5 * theta))
    k = np.arange(1, HORIZON + 1)[:, None]
    w = np.exp(1j * theta)[None, :]
    with np.errstate(invalid='ignore', divide='ignore'):
        geom = np.where(np.abs(theta) > 1e-12, (1 - w ** k) / (1 - w), k + 0j)
    z = (starts[:, 0] + 1j * starts[:, 1])[None, :] + np.exp(1j * starts[:, 2])[None, :] * t[None, :] * geom
    d = np.abs(z - complex(goal[0], goal[1]))
    hit = d <= reach
    return np.where(hit.any(axis=0), hit.argmax(axis=0), HORIZON), d


@pytest.mark.parametrize('name', ['purcell', 'tlink'])
def test_lookahead_first_hits_equal_the_polygons_vertex_by_vertex(name):
    from passive_swimmer_ros.navigation.pursuit import HORIZON, EntryGeometry, entry_geometry, first_hits
    geo = entry_geometry(shipped_library(name))
    E = len(geo.chord)
    # and a straight entry, one turning just above the straight threshold, one a full circle in 7 cycles
    geo = EntryGeometry(np.r_[geo.chord, 0.01, 0.01, 0.01], np.r_[geo.tangent, 0.2, -0.1, 0.0],
                        np.r_[geo.curvature, 0.0, 2e-7, 2 * math.sin(math.pi / 7) / 0.01])
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(120):
        starts = np.c_[rng.uniform(-1, 1, (E + 3, 2)), rng.uniform(-math.pi, math.pi, E + 3)]
        goal = rng.uniform(-1.5, 1.5, 2)
        reach = float(rng.choice([0.001, 0.01, 0.04, 0.2]))
        got = first_hits(starts, geo, goal, reach)
        want, d = _first_hits_by_complex_powers(starts, geo, goal, reach)
        for j in np.flatnonzero(got != want):     # only a vertex within round-off of the reach may differ
            k = min(got[j], want[j])
            assert abs(d[k, j] - reach) < 1e-9, (j, got[j], want[j])
        hits += int(np.sum(want < HORIZON))
    assert hits >= 20             # the comparison covered polygons that reach the goal


def test_auto_law_is_the_one_measured_for_the_body():
    from passive_swimmer_ros.navigation.navigate import Navigation, make_law, resolve_law
    from passive_swimmer_ros.navigation.pursuit import Lookahead
    tlink, purcell = shipped_library('tlink'), shipped_library('purcell')
    assert resolve_law('auto', tlink) == 'lookahead' and resolve_law('auto', purcell) == 'pursuit'
    assert resolve_law('pursuit', tlink) == 'pursuit'
    assert isinstance(make_law('auto', tlink, 0.05), Lookahead)
    assert not isinstance(make_law('auto', purcell, 0.05), Lookahead)
    assert Navigation(tlink.swimmer(), tlink, (0.3, 0.0)).law_name == "lookahead"
    with pytest.raises(ValueError, match='law must be one of auto, pursuit, lookahead'):
        resolve_law('carrot', tlink)


@pytest.mark.parametrize('name', ['purcell', 'tlink'])
def test_shipped_switch_offsets_are_the_ones_swum(name):
    from passive_swimmer_ros.navigation.pursuit import swum_offsets, switch_offsets
    lib = shipped_library(name)
    assert lib.switch_offsets is not None and lib.switch_offsets.shape == (len(lib.entries), len(lib.entries), 3)
    for running in (0, len(lib.entries) // 2 + 1):
        assert np.allclose(switch_offsets(lib, running), swum_offsets(lib, running), rtol=0, atol=1e-9)
    bad = lib.to_dict()
    bad['switch_offsets'] = bad['switch_offsets'][:-1]
    with pytest.raises(ValueError, match='switch_offsets must be'):
        GaitLibrary.from_dict(bad)
