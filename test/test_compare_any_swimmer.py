"""`compare` / `figures` of any swimmer with a passive joint: chains keep the exact columns, the
three-link-only figures are null with a reason, and purcell / tlink keep their keys.
"""
import argparse
import json
import math

import numpy as np
import pytest

from passive_swimmer_ros import cli
from passive_swimmer_ros.analysis.comparisons import (Study, StudyOptions, bode_data, frequency_sweep,
                                                      limit_cycle_comparison, run_study, scale_sweep,
                                                      stiffness_frequency)
from passive_swimmer_ros.analysis.report import format_text, markdown
from passive_swimmer_ros.cli import analysis as analysis_cli
from passive_swimmer_ros.physics import TransferMatrix, evaluate_chain, resolve_swimmer

FAST = ['--quick', '--waypoints', '48', '--frequencies', '5', '--scales', '0.5,1.0', '--quiet']
PREDICTIONS = ('speed_ccf_integral', 'speed_constant_ccf', 'efficiency_ccf_integral', 'efficiency_constant_ccf',
               'relative_error_ccf_integral', 'relative_error_constant_ccf', 'area', 'ccf_integral_x',
               'constant_ccf_x', 'g_x_min_perturbation', 'ccf_integral_min_perturbation_x')
TWO_DRIVEN = '{name: four-link-j1-j3, links: 4, joints: [driven, {passive: {stiffness: 0.01}}, driven]}'


def test_compare_a_four_link_chain_reports_exact_columns_and_null_predictions(capsys):
    rc = cli.main(['compare', '--swimmer', 'four_link_j1', '--json'] + FAST)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    data = json.loads(captured.out)
    d = data['swimmers']['four-link-j1']
    assert d['driven_joints'] == [1] and d['passive_joints'] == [2, 3]
    assert d['constant_ccf_value_middle_frame'] is None
    assert 'three links' in d['not_applicable']['constant_ccf_value_middle_frame']
    sw = resolve_swimmer('four_link_j1')
    spd = d['optima']['speed']
    for name, s in d['frequency_sweeps'].items():
        assert all(isinstance(v, float) and math.isfinite(v) for v in s['speed_exact']), name
        for key in PREDICTIONS:
            assert s[key] == [None] * len(s['period']), (name, key)
        assert 'three links' in s['predictions_not_applicable']
        assert {'max_abs_alpha1', 'max_abs_alpha2', 'max_abs_alpha3'} <= set(s)
    # the exact column at the reference period is evaluate_chain's displacement of the same drive
    s = d['frequency_sweeps']['optimal_speed_drive']
    assert s['drive_coefficients'] == spd['drive_coefficients']
    i = s['reference_index']
    ev = evaluate_chain(sw, {int(j): c for j, c in s['drive_coefficients'].items()}, spd['period'], frame='com-mean',
                        waypoints=128, check_period_range=False)
    assert s['period'][i] == pytest.approx(spd['period'], rel=1e-12)
    assert s['g_x'][i] == pytest.approx(ev.displacement[0], rel=1e-9)
    assert s['speed_exact'][i] == pytest.approx(ev.forward_speed, rel=1e-9)
    assert s['speed_exact'][i] == pytest.approx(spd['forward_speed'], rel=1e-6)   # the optimizer's own figure
    assert d['scale_sweeps']['optimal_speed_drive']['speed_exact'][-1] == pytest.approx(ev.forward_speed, rel=1e-9)
    assert d['frequency_sweeps']['unit_sinusoid']['drive_coefficients'] == {'1': [0.0, 0.0, 1.0]}
    # the claims judge the exact columns only
    claims = json.dumps(d['claims'])
    assert 'ccf' not in claims and d['claims']['optimal_speed_drive']['speed_trend_exact'] in (
        'increasing', 'decreasing', 'peaked', 'non-monotonic')
    rows = d['stiffness_frequency']['rows']
    kappa = [r['kappa'] for r in rows]
    assert max(kappa) == pytest.approx(min(kappa), rel=1e-5)     # the passive dynamics depend on k T only
    text = format_text(data)
    assert 'four-link-j1 swimmer' in text and 'not applicable' in text and 'cf. paper' not in text
    assert f"{d['speed_table']['passive_power']:.4g}" in text


def test_figures_of_a_chain_skip_the_ccf_map(tmp_path):
    opts = StudyOptions(quick=True, waypoints=48, frequencies=3, scales=(1.0,), transient_cycles=2)
    _, result = run_study([resolve_swimmer('four_link_j1')], opts, sections=('sweeps', 'frequency', 'maps'))
    d = result['swimmers']['four-link-j1']
    assert 'ccf_map' not in d and 'three links' in d['not_applicable']['ccf_map']
    b = d['bode']
    assert b['K_eq'] is None and b['C_eq'] is None and b['insets'] == []
    assert set(b['pairs']) == {'alpha1->alpha2', 'alpha1->alpha3'}
    assert len(b['corner_frequencies_rad_s']) == 2 and b['corner_frequency_rad_s'] == b['corner_frequencies_rad_s'][0]
    from passive_swimmer_ros.analysis.figures import write_figures
    paths = write_figures(result, str(tmp_path), dpi=40)
    names = sorted(p.split('/')[-1] for p in paths)
    assert names == sorted(f'{stem}_four-link-j1.png' for stem in ('power', 'bode', 'limit_cycles', 'fig12',
                                                                    'stiffness_frequency'))
    for p in paths:
        assert open(p, 'rb').read(8) == b'\x89PNG\r\n\x1a\n'
    from passive_swimmer_ros.analysis.comparisons import public
    md = markdown(public(result), paths)
    assert 'Transfer matrix' in md and 'not applicable' in md and 'ccf_gaits' not in md


def test_chain_bode_gains_tend_to_the_high_frequency_limit():
    sw = resolve_swimmer('four_link_j1')
    b = bode_data(sw, points=50, decades=3.0)
    tm = TransferMatrix.of(sw)
    rates = np.sort(np.linalg.eigvals(np.linalg.solve(tm.M_pp, np.diag(tm.K))).real)
    assert b['corner_frequencies_rad_s'] == pytest.approx(rates, rel=1e-12)
    for label, pair in b['pairs'].items():
        # |H(i w)| at 1000 x the fastest relaxation rate is the s -> infinity gain |M_pp^-1 M_pa| within 1e-4 dB
        assert b['_pairs'][label]['magnitude_db'][-1] == pytest.approx(pair['high_frequency_gain_db'], abs=1e-4)


def test_chain_limit_cycle_is_the_end_of_the_transient():
    sw = resolve_swimmer('four_link_j1')
    lc = limit_cycle_comparison(sw, amplitudes=(0.5,), frequency_factors=(1.0,), cycles=8)
    (case,) = lc['cases']
    assert case['passive_joints'] == [2, 3]
    # the ODE transient from rest (solve_ivp) ends on the harmonic-balance limit cycle (Newton): two methods
    assert case['transient_last_cycle_deviation'] < 1e-6
    assert case['relative_passive_error_linear'] < 0.05        # small drive: the linear model is close


def test_three_link_limit_cycles_with_joint_2_driven_are_driven_then_passive():
    sw = resolve_swimmer('{links: 3, joints: [{passive: {stiffness: 0.01}}, driven]}')
    lc = limit_cycle_comparison(sw, amplitudes=(1.0,), frequency_factors=(1.0,), cycles=8)
    (case,) = lc['cases']
    # '_alpha1' is the driven joint (joint 2 here), '_alpha2' the passive one, as the limit cycle's columns
    assert max(np.abs(case['_alpha1'])) == pytest.approx(1.0, abs=1e-6)
    assert np.allclose(case['_alpha1'][:5], np.sin(2 * np.pi * np.asarray(case['_t'][:5]) / case['period']))
    assert case['transient_last_cycle_deviation'] < 1e-6     # the transient of the passive joint ends on its cycle


def test_sweeps_of_two_driven_joints_use_every_drive():
    sw = resolve_swimmer(TWO_DRIVEN)
    c1, c3 = [0.0, 0.3, 0.8, 0.1, 0.0], [0.1, -0.5, 0.2, 0.0, 0.2]
    T = 1.5
    s = scale_sweep(sw, [c1, c3], T, scales=(0.5, 1.0), waypoints=64)
    assert s['drive_coefficients'] == {'1': c1, '3': c3}
    assert 'predictions_not_applicable' in s and np.all(np.isnan(s['ccf_integral_x']))
    for i, a in enumerate((0.5, 1.0)):
        ev = evaluate_chain(sw, {1: a * np.array(c1), 3: a * np.array(c3)}, T, waypoints=64)
        assert s['g_x'][i] == pytest.approx(ev.displacement[0], rel=1e-9)
        assert s['energy'][i] == pytest.approx(ev.energy, rel=1e-9)
    f = frequency_sweep(sw, [c1, c3], T, frequencies=3, span=0.5, waypoints=64)
    assert f['g_x'][f['reference_index']] == pytest.approx(s['g_x'][1], rel=1e-12)


def test_stiffness_frequency_of_unequal_springs_keeps_their_ratio():
    sw = resolve_swimmer('{links: 4, joints: [driven, {passive: {stiffness: 0.01}}, {passive: {stiffness: 0.03}}]}')
    assert sw.stiffness is None
    r = stiffness_frequency(sw, [0.0, 0.0, 1.5], 0.5, stiffnesses=(0.005, 0.02), waypoints=48)
    assert 'joint 2' in r['stiffness_note']
    kappa = [row['kappa'] for row in r['rows']]
    assert kappa[0] == pytest.approx(kappa[1], rel=1e-5)
    assert r['max_relative_deviation_from_line'] < 1e-5


def test_a_symmetric_middle_driven_chain_gets_a_travel_note():
    # driving joint 2 of the symmetric four-link chain cannot give g_x (chains.md): the forward figures are
    # round-off, and the report says so
    from passive_swimmer_ros.analysis.comparisons import _forward_travel_note
    sw = resolve_swimmer('four_link_j2')
    ev = evaluate_chain(sw, {2: [0.3, 0.2, 1.0, 0.3, 0.2]}, 0.5, waypoints=64)
    assert abs(ev.displacement[0]) < 1e-12 * np.hypot(*ev.displacement[:2]) + 1e-15
    assert 'not its progress' in _forward_travel_note(ev)
    assert _forward_travel_note(evaluate_chain(resolve_swimmer('purcell'), [0, 0, 1.0], 1.0, waypoints=64)) is None


@pytest.mark.parametrize('argv, word', [
    (['compare', '--swimmer', '{links: 3, joints: [driven, driven]}'], 'every joint is driven'),
    (['figures', '--out', 'unused', '--swimmer', '{links: 4, joints: [driven, driven, driven]}'],
     'every joint is driven'),
    (['compare', '--swimmer', 'four_link_j1', '--stiffness', '0.02'], 'stiffness'),
    (['compare', '--swimmer', 'four_link_j1', '--frame', 'middle'], 'odd number of links'),
    (['compare', '--swimmer', 'five_link_j1_j3', '--frame', 'min-perturbation'], '2-D shape spaces'),
])
def test_refused_swimmers_exit_2_in_one_line(capsys, tmp_path, argv, word):
    rc = cli.main([a if a != 'unused' else str(tmp_path / 'out') for a in argv] + ['--quiet'])
    err = capsys.readouterr().err
    assert rc == 2 and word in err and 'Traceback' not in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())


def test_both_is_purcell_and_tlink_at_the_given_stiffness():
    parser = argparse.ArgumentParser()
    analysis_cli.register(parser.add_subparsers(dest='command'))
    args = parser.parse_args(['compare', '--swimmer', 'both', '--stiffness', '0.02'])
    swimmers = analysis_cli._swimmers(args, analysis_cli._options(args))
    assert [s.name for s in swimmers] == ['purcell', 'tlink'] and {s.stiffness for s in swimmers} == {0.02}
    study = Study(analysis_cli._options(args))
    assert [study.add(s) for s in swimmers] == ['purcell', 'tlink']
    assert study.swimmer('purcell') == swimmers[0]       # the same swimmer the kind would build


def test_options_stiffness_is_null_unless_every_swimmer_has_it():
    from passive_swimmer_ros.analysis.comparisons import run_study
    soft = resolve_swimmer('purcell').scaled_stiffness(2.0)
    sections = ('tables',)
    opts = StudyOptions(fourier_order=2, frequencies=3, scales=(1.0,), quick=True)
    _, d = run_study([soft], opts, sections=sections)
    assert d['options']['stiffness'] is None and d['swimmers'][soft.name]['stiffness'] == pytest.approx(0.02)
    _, d = run_study([resolve_swimmer('purcell')], opts, sections=sections)
    assert d['options']['stiffness'] == 0.01
