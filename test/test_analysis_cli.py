"""`passive-swimmer compare` / `figures` (passive_swimmer_ros.cli), with reduced fast options."""
import argparse
import json
import os

import pytest

from passive_swimmer_ros import cli
from passive_swimmer_ros.cli import analysis as analysis_cli
from passive_swimmer_ros.analysis.report import format_text

FAST = ['--quick', '--waypoints', '48', '--frequencies', '5', '--scales', '0.5,1.0', '--quiet']


def test_figures_writes_pngs_and_reports(tmp_path, capsys):
    out = tmp_path / 'figs'
    rc = cli.main(['figures', '--swimmer', 'purcell', '--out', str(out), '--dpi', '60'] + FAST)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    names = sorted(os.listdir(out))
    stems = ('bode', 'ccf_gaits', 'fig12', 'limit_cycles', 'power', 'stiffness_frequency')
    expected = [f'{stem}_purcell.png' for stem in stems]
    for name in expected:
        assert name in names
        data = (out / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000
    assert 'report.md' in names and 'report.json' in names
    report = json.loads((out / 'report.json').read_text())
    d = report['swimmers']['purcell']
    assert sorted(report['figures']) == expected
    assert {'optima', 'speed_table', 'efficiency_table', 'frequency_sweeps', 'scale_sweeps', 'claims', 'bode',
            'limit_cycles', 'ccf_map'} <= set(d)
    assert not any(k.startswith('_') for k in d['optima']['speed'])          # plot samples stay private
    assert_three_link_keys(d)
    assert d['constant_ccf_value_middle_frame'] == pytest.approx(-5 / 243)
    md = (out / 'report.md').read_text()
    assert 'Speed at power levels' in md and 'ccf_gaits_purcell.png' in md
    assert f"{d['speed_table']['passive_power']:.4g}" in md
    # every limit cycle of the transient converged onto the exact limit cycle, and the linear model is close
    for case in d['limit_cycles']['cases']:
        assert case['transient_last_cycle_deviation'] < 1e-3
        assert case['relative_alpha2_error_linear'] < 0.25
    assert str(out / 'report.md') in captured.out


SWEEP_KEYS = {'variable', 'direction', 'speed_exact', 'efficiency_exact', 'speed_ccf_integral',
              'efficiency_ccf_integral', 'relative_error_ccf_integral', 'speed_constant_ccf', 'efficiency_constant_ccf',
              'relative_error_constant_ccf', 'speed_ccf_integral_min_perturbation',
              'efficiency_ccf_integral_min_perturbation', 'relative_error_ccf_integral_min_perturbation', 'period',
              'frequency', 'g_x', 'energy', 'average_power', 'area', 'ccf_integral_x', 'constant_ccf_x',
              'max_abs_alpha1', 'max_abs_alpha2', 'g_x_min_perturbation', 'ccf_integral_min_perturbation_x',
              'drive_coefficients'}
SCALED_CLAIMS = {'relative_error_ccf_integral_at_scale_1', 'relative_error_constant_ccf_at_scale_1',
                 'ccf_integral_closer_than_constant_ccf_at_scale_1', 'exact_speed_monotonic_in_scale',
                 'constant_ccf_speed_monotonic_in_scale', 'speed_trend_exact', 'speed_trend_ccf_integral',
                 'speed_trend_constant_ccf', 'efficiency_trend_exact', 'efficiency_trend_ccf_integral',
                 'efficiency_trend_constant_ccf'}


def assert_three_link_keys(d):
    """The keys of a purcell / tlink report (any swimmer may be compared; these stay as they were)."""
    top = {'swimmer', 'stiffness', 'link_lengths', 'drag_ratio', 'frame', 'constant_ccf_value_middle_frame', 'optima',
           'speed_table', 'efficiency_table', 'frequency_sweeps', 'scale_sweeps', 'claims', 'stiffness_frequency'}
    assert set(d) - {'bode', 'limit_cycles', 'ccf_map'} == top
    for s in d['frequency_sweeps'].values():
        assert set(s) == SWEEP_KEYS | {'reference_frequency', 'reference_index'}
    for s in d['scale_sweeps'].values():
        assert set(s) == SWEEP_KEYS | {'scale', 'period_fixed'}
    c = d['claims']
    assert set(c['optimal_speed_drive']) == {
        'speed_not_monotonic_in_frequency', 'interior_peak_with_1pct_drop_both_sides', 'peak_frequency', 'peak_speed',
        'speed_at_highest_frequency', 'speed_at_lowest_frequency', 'drop_from_peak_at_highest_frequency',
        'constant_ccf_speed_monotonic_in_frequency', 'ccf_integral_speed_monotonic_in_frequency', 'speed_trend_exact',
        'speed_trend_ccf_integral', 'speed_trend_constant_ccf'}
    assert set(c['unit_sinusoid']) == {'speed_monotonic_in_frequency', 'constant_ccf_speed_monotonic_in_frequency',
                                       'speed_at_highest_frequency'}
    assert set(c['optimal_efficiency_drive']) == {
        'efficiency_max_at_lowest_frequency', 'efficiency_monotonic_decreasing_in_frequency', 'efficiency_trend_exact',
        'efficiency_trend_constant_ccf', 'relative_drop_from_max_at_lowest_frequency', 'efficiency_at_lowest_frequency',
        'constant_ccf_efficiency_at_lowest_frequency', 'ccf_integral_efficiency_at_lowest_frequency'}
    assert set(c['scaled_optimal_speed_drive']) == set(c['scaled_optimal_efficiency_drive']) == SCALED_CLAIMS
    assert set(d['stiffness_frequency']) == {'rows', 'slope_frequency_per_stiffness',
                                             'max_relative_deviation_from_line', 'drive_coefficients', 'frame'}
    assert d['frequency_sweeps']['unit_sinusoid']['drive_coefficients'] == {'1': [0.0, 0.0, 1.0]}
    if 'bode' in d:
        assert set(d['bode']) == {'K_eq', 'C_eq', 'corner_frequency_rad_s', 'corner_frequency_hz', 'corner_period',
                                  'high_frequency_gain', 'high_frequency_gain_db', 'insets'}
        assert set(d['limit_cycles']) == {'amplitudes', 'frequency_factors', 'cycles', 'cases'}
        assert set(d['limit_cycles']['cases'][0]) == {
            'omega_over_corner', 'omega', 'period', 'amplitude', 'alpha2_amplitude_exact', 'alpha2_amplitude_linear',
            'max_abs_alpha2_error_linear', 'relative_alpha2_error_linear', 'area_exact', 'area_linear',
            'transient_last_cycle_deviation'}
        assert set(d['ccf_map']) == {'extent', 'frame', 'max_abs', 'value_at_origin'}


def test_compare_json_and_text(capsys):
    rc = cli.main(['compare', '--swimmer', 'tlink', '--json'] + FAST)
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    data = json.loads(captured.out)
    t = data['swimmers']['tlink']
    assert_three_link_keys(t)
    assert t['speed_table']['rows'][1]['fully_actuated_optimal'] >= t['speed_table']['rows'][1]['passive']
    assert data['options']['quick'] is True
    text = format_text(data)            # what `compare` prints without --json (same dict)
    assert 'Speed at power levels' in text and 'T-link swimmer' in text
    assert f"{t['speed_table']['passive_power']:.4g}" in text


@pytest.mark.parametrize('argv, word', [
    (['compare', '--swimmer', 'eel'], 'swimmer'),
    (['compare', '--stiffness', '-1'], 'stiffness'),
    (['compare', '--frame', 'nowhere'], 'frame'),
    (['compare', '--fourier-order', '0'], 'fourier-order'),
    (['compare', '--joint-limit', '9'], 'joint-limit'),
    (['compare', '--frequencies', '1'], 'frequencies'),
])
def test_bad_parameters_give_one_line_and_exit_2(capsys, argv, word):
    rc = cli.main(argv + ['--quiet'])
    err = capsys.readouterr().err
    assert rc == 2
    assert word in err and 'Traceback' not in err
    assert len(err.strip().splitlines()) == 1


def test_figures_out_is_a_file(tmp_path, capsys):
    f = tmp_path / 'file'
    f.write_text('x')
    rc = cli.main(['figures', '--out', str(f), '--quiet'])
    err = capsys.readouterr().err
    assert rc == 2 and 'not a directory' in err and len(err.strip().splitlines()) == 1


def test_register_adds_subcommands_with_func():
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest='command')
    analysis_cli.register(sub)
    for name in ('compare', 'figures', 'chains'):
        args = parser.parse_args([name] + (['--out', 'x'] if name == 'figures' else []))
        assert callable(args.func)
