"""Text (terminal) and Markdown renderings of the comparison results (no computation here)."""
from __future__ import annotations

import math
import re

NAMES = {'purcell': 'Purcell', 'tlink': 'T-link'}


def file_label(name: str) -> str:
    """A swimmer's name as it appears in figure file names (purcell, tlink, four-link-j1 unchanged)."""
    label = re.sub(r'[^A-Za-z0-9._-]+', '_', str(name)).strip('._')
    return label or 'swimmer'


def _g(v, digits=4):
    if v is None:
        return '—'
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return '—'
        return f'{v:.{digits}g}'
    return str(v)


def _table(headers, rows, markdown=False):
    cells = [[str(h) for h in headers]] + [[_g(c) if not isinstance(c, str) else c for c in r] for r in rows]
    if markdown:
        out = ['| ' + ' | '.join(cells[0]) + ' |', '|' + '|'.join('---' for _ in headers) + '|']
        out += ['| ' + ' | '.join(r) + ' |' for r in cells[1:]]
        return '\n'.join(out)
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    line = lambda r: '  '.join(c.rjust(w) if j else c.ljust(w) for j, (c, w) in enumerate(zip(r, widths)))  # noqa: E731
    return '\n'.join([line(cells[0]), '  '.join('-' * w for w in widths)] + [line(r) for r in cells[1:]])


def _alphas(values) -> str:
    return ', '.join(f'{v:.3g}' for v in values)


def optimum_label(o: dict, objective: str) -> str:
    """'passive speed optimum' for an interior optimum; otherwise what the result is (optimize/classify.py):
    e.g. 'passive efficiency, best gait (limit at the period upper bound)'.
    """
    kind = o.get('classification')
    if kind in (None, 'interior optimum'):
        return f'passive {objective} optimum'
    return f'passive {objective}, best gait ({kind})'


def optima_rows(d):
    rows = []
    for key in ('speed', 'efficiency', 'fully-actuated'):
        o = d['optima'][key]
        label = 'fully actuated optimum (g_x/s)' if key == 'fully-actuated' else optimum_label(o, key)
        rows.append([label, o['period'], o['forward_speed'], o['net_speed'], o['average_power'], o['efficiency'],
                     o['displacement_per_path_length'], _alphas(o['max_abs_alpha']),
                     o['iterations'], o['wall_time']])
    frame = d.get('frame', 'com-mean')
    joints = len(d['optima']['speed']['max_abs_alpha'])
    alphas = '|α1|, |α2|' if joints == 2 else ', '.join(f'|α{j}|' for j in range(1, joints + 1))
    return (['gait', 'T [s]', f'forward speed |g_x|/T ({frame}) [L/s]', 'net speed |g|/T [L/s]', 'mean power',
             'efficiency |g_x|/E', '|g_x|/s', f'max {alphas} [rad]',
             'iterations', 'wall [s]'], rows)


def speed_rows(t):
    rows = []
    for r in t['rows']:
        rows.append([r['power_factor'], r['power'], r.get('passive'), r['fully_actuated_passive_path'],
                     r['fully_actuated_optimal'], r.get('fully_actuated_over_passive'), r.get('passive_note', '')])
    return (['P / P_passive', 'P', 'passive net speed |g|/T', 'fully actuated, passive path', 'fully actuated optimum',
             'FA opt / passive', 'passive note'], rows)


def efficiency_rows(block):
    rows = [[r['swimmer'], r['speed'], r['period'], r['average_power'], r['energy'], r['efficiency'],
             r['lighthill_efficiency']] for r in block['rows']]
    return (['swimmer (at the same speed)', 'net speed |g|/T [L/s]', 'T [s]', 'mean power', 'energy / cycle',
             'efficiency |g_x|/E', 'Lighthill v²/P'], rows)


def _predicted(c, *keys) -> bool:
    return all(k in c for k in keys)


def claim_lines(d):
    """The fig. 12 statements as sentences; the CCF predictions' parts only where they exist (three links)."""
    c = d.get('claims')
    if not c:
        return []
    o, s, e = c['optimal_speed_drive'], c['unit_sinusoid'], c['optimal_efficiency_drive']
    line = (f"speed-optimal drive, frequency varied: exact speed {o['speed_trend_exact']} in frequency (peak "
            f"{_g(o['peak_speed'])} L/s at {_g(o['peak_frequency'])} Hz, "
            f"{_g(100 * o['drop_from_peak_at_highest_frequency'], 3)} % lower at the highest frequency)")
    if _predicted(o, 'speed_trend_ccf_integral', 'speed_trend_constant_ccf'):
        line += f"; CCF integral {o['speed_trend_ccf_integral']}, constant CCF {o['speed_trend_constant_ccf']}"
    lines = [line]
    line = (f"unit sinusoid, frequency varied: exact speed monotonically increasing in frequency: "
            f"{_g(s['speed_monotonic_in_frequency'])} (tends to {_g(s['speed_at_highest_frequency'])} L/s)")
    if _predicted(s, 'constant_ccf_speed_monotonic_in_frequency'):
        line += f"; constant CCF increasing: {_g(s['constant_ccf_speed_monotonic_in_frequency'])}"
    lines.append(line)
    line = (f"efficiency-optimal drive, frequency varied: exact efficiency {e['efficiency_trend_exact']} in frequency, "
            f"largest at the lowest frequency: {_g(e['efficiency_max_at_lowest_frequency'])} "
            f"(there: exact {_g(e['efficiency_at_lowest_frequency'])}")
    if _predicted(e, 'ccf_integral_efficiency_at_lowest_frequency', 'constant_ccf_efficiency_at_lowest_frequency'):
        line += (f", CCF integral {_g(e['ccf_integral_efficiency_at_lowest_frequency'])}, constant CCF "
                 f"{_g(e['constant_ccf_efficiency_at_lowest_frequency'])}")
    lines.append(line + ')')
    for name, label in (('scaled_optimal_speed_drive', 'speed-optimal drive'),
                        ('scaled_optimal_efficiency_drive', 'efficiency-optimal drive')):
        x = c.get(name)
        if x and _predicted(x, 'relative_error_ccf_integral_at_scale_1'):
            lines.append(
                f"{label} at scale 1: displacement error CCF integral "
                f"{_g(100 * x['relative_error_ccf_integral_at_scale_1'], 3)} %,"
                f" constant CCF {_g(100 * x['relative_error_constant_ccf_at_scale_1'], 3)} %; "
                "drive scaled 0.2..1.2 - speed "
                f"{x['speed_trend_exact']} (CCF integral: {x['speed_trend_ccf_integral']}, constant CCF: "
                f"{x['speed_trend_constant_ccf']}), efficiency {x['efficiency_trend_exact']} (CCF integral: "
                f"{x['efficiency_trend_ccf_integral']}, constant CCF: {x['efficiency_trend_constant_ccf']})")
        elif x:
            lines.append(f"{label} scaled at fixed period: exact speed {x['speed_trend_exact']}, exact efficiency "
                         f"{x['efficiency_trend_exact']} in the scale (no CCF predictions for this swimmer)")
    return lines


def _joints(d) -> str:
    """'1 driven, 2 passive (k = 0.01), ...' of a chain's report ('' for the paper's three-link layout)."""
    return ', '.join(f"{j['joint']} driven" if j['driven'] else f"{j['joint']} passive (k = {_g(j['stiffness'])})"
                     for j in d.get('joints', ()))


def _header(d, options):
    joints = _joints(d)
    return (f"{NAMES.get(d['swimmer'], d['swimmer'])} swimmer: k = {_g(d['stiffness'])}, frame {d['frame']}, "
            f"Fourier order {options.get('fourier_order')}, joint limit {_g(options.get('joint_limit'))} rad"
            + (' (quick optimizer settings)' if options.get('quick') else '')
            + (f'; {len(d["link_lengths"])} links, joints {joints}' if joints else ''))


def _paper_figure(kind, purcell, tlink) -> str:
    """' (cf. paper Fig. N(c))' for the paper's swimmers, '' for any other."""
    fig = {'purcell': purcell, 'tlink': tlink}.get(kind)
    return f' (cf. paper Fig. {fig}(c))' if fig else ''


def caveat_lines(d) -> list:
    """What a chain's report does not hold and why (three-link-only figures), and an off-axis travel note."""
    by_reason = {}
    for key, why in d.get('not_applicable', {}).items():
        by_reason.setdefault(why, []).append(key)
    lines = [f"{', '.join(keys)}: {why}" for why, keys in by_reason.items()]
    if d.get('forward_travel_note'):
        lines.append(d['forward_travel_note'])
    return lines


def format_text(result) -> str:
    """The `compare` command's tables."""
    opts = result.get('options', {})
    out = []
    for kind, d in result['swimmers'].items():
        out.append('=' * 100)
        out.append(_header(d, opts))
        out.append('=' * 100)
        caveats = caveat_lines(d)
        if caveats:
            out += ['Notes:'] + ['  - ' + c for c in caveats] + ['']
        out.append('Optimal gaits')
        out.append(_table(*optima_rows(d)))
        if 'speed_table' in d:
            t = d['speed_table']
            out.append('')
            out.append(f"Speed at power levels{_paper_figure(kind, '8', '9')}; "
                       f"P_passive = {_g(t['passive_power'])}, fully actuated g_x/s = "
                       f"{_g(t['fully_actuated_displacement_per_path_length'])}")
            out.append(_table(*speed_rows(t)))
            out.append('  ' + t['note'])
        if 'efficiency_table' in d:
            out.append('')
            out.append(f"Efficiency at the passive swimmer's speed{_paper_figure(kind, '10', '11')}")
            for block in d['efficiency_table']['rows']:
                out.append(f"  at the speed of the {block['reference']} ({_g(block['speed'])} L/s): fully actuated / "
                           f"passive efficiency = {_g(block['fully_actuated_over_passive'])}")
                out.append(_table(*efficiency_rows(block)))
            out.append('  ' + d['efficiency_table']['note'])
        lines = claim_lines(d)
        if lines:
            out.append('')
            out.append('Frequency and scale sweeps' + (' (cf. paper Fig. 12)' if 'not_applicable' not in d else
                                                      ' (exact displacement only)'))
            out += ['  - ' + s for s in lines]
        out.append('')
    return '\n'.join(out)


def _sweep_md(s, x_key, x_label, value):
    rows = []
    n = len(s[x_key])
    step = max(1, (n - 1) // 12)
    idx = sorted(set(list(range(0, n, step)) + [n - 1] + ([s['reference_index']] if 'reference_index' in s else [])))
    if 'predictions_not_applicable' in s:      # more than three links: the exact columns only
        joints = sorted((k for k in s if k.startswith('max_abs_alpha')), key=lambda k: int(k[len('max_abs_alpha'):]))
        for i in idx:
            rows.append([s[x_key][i], s[f'{value}_exact'][i], s['g_x'][i], s['energy'][i]]
                        + [s[k][i] for k in joints])
        return _table([x_label, f'{value} exact', 'g_x exact', 'energy E'] + [f"max |α{k[len('max_abs_alpha'):]}| [rad]"
                                                                             for k in joints], rows, markdown=True)
    for i in idx:
        rows.append([s[x_key][i], s[f'{value}_exact'][i], s[f'{value}_ccf_integral'][i], s[f'{value}_constant_ccf'][i],
                     None if s['relative_error_ccf_integral'][i] is None else 100 * s['relative_error_ccf_integral'][i],
                     None if s['relative_error_constant_ccf'][i] is None else 100 * s['relative_error_constant_ccf'][i],
                     _pct(s.get('relative_error_ccf_integral_min_perturbation'), i), s['max_abs_alpha2'][i]])
    return _table([x_label, f'{value} exact', f'{value} CCF integral', f'{value} constant CCF',
                   'CCF-integral error [%]', 'constant-CCF error [%]', 'CCF-integral error, min-perturbation frame [%]',
                   'max |α2| [rad]'],
                  rows, markdown=True)


def _pct(values, i):
    if values is None or values[i] is None:
        return None
    return 100 * values[i]


def markdown(result, figures=(), command=None) -> str:
    """report.md: every number of the run, with the figures it belongs to."""
    import os
    opts = result.get('options', {})
    out = ['# Passive swimmer comparisons (paper figs. 3, 6, 8-12)', '']
    if command:
        out += ['Generated by:', '', '```', command, '```', '']
    out += ['Options: ' + ', '.join(f'{k} = {v}' for k, v in opts.items()), '',
            'Conventions: forward speed = |g_x|/T in body lengths per second (x along the reporting frame at '
            'phase 0; the passive swimmer\'s direction of travel is set by its dynamics), net speed = |g|/T the '
            'net translation per cycle (frame independent at zero net rotation); optimal gaits start at the phase '
            'where the net translation lies along x, so the two agree there; efficiency = |g_x|/E with E the '
            'energy '
            'dissipated per cycle; fully actuated gaits run at constant power, speed (g_x/s) sqrt(P). '
            'CCF predictions are evaluated on the exact limit-cycle gait: "CCF integral" = integral of D(-A)_x '
            f"({opts.get('frame')} frame) over the enclosed area; \"constant CCF\" = signed area x D(-A)_x(0) in the "
            'middle-link frame (Passov et al.).', '']
    figs = {os.path.basename(p) for p in figures}
    for kind, d in result['swimmers'].items():
        name = NAMES.get(kind, kind)
        out += [f'## {name} swimmer', '', _header(d, opts) + '.', '']
        if d['constant_ccf_value_middle_frame'] is not None or 'not_applicable' not in d:
            out += [f"D(-A)_x(0), middle-link frame: {_g(d['constant_ccf_value_middle_frame'], 6)}", '']
        caveats = caveat_lines(d)
        if caveats:
            out += ['- ' + c for c in caveats] + ['']
        for stem, title in (('ccf_gaits', 'CCF map with optimal gaits'), ('power', 'power over one cycle'),
                            ('bode', 'Bode plot'), ('limit_cycles', 'limit cycles'), ('fig12', 'Fig. 12 analogue'),
                            ('stiffness_frequency', 'stiffness-frequency relation')):
            f = f'{stem}_{file_label(kind)}.png'
            if f in figs:
                out.append(f'- {title}: ![{f}]({f})')
        out += ['', '### Optimal gaits', '', _table(*optima_rows(d), markdown=True), '']
        driven = [str(j) for j in d.get('driven_joints', (1,))]
        for key in ('speed', 'efficiency', 'fully-actuated'):
            o = d['optima'][key]
            for j in driven:
                coefficients = ', '.join(f'{c:.5g}' for c in o['drive_coefficients'][j])
                out.append(f"- {key}: alpha{j} coefficients (c0,c1,s1,...) = [{coefficients}]")
            if key == 'efficiency' and o.get('efficiency_gain_at_double_period') is not None:
                gain = _g(100 * o['efficiency_gain_at_double_period'], 3)
                out.append(f"  (efficiency gain if the period were doubled: {gain} %;"
                           f" {o.get('stopping_criterion', '')})")
        out.append('')
        if 'speed_table' in d:
            t = d['speed_table']
            out += [f"### Speed at power levels{_paper_figure(kind, '8', '9').replace('paper ', '')}", '',
                    f"P_passive = {_g(t['passive_power'])} (inherent in the passive speed optimum), passive speed "
                    f"{_g(t['passive_speed'])} L/s at T = {_g(t['passive_period'])} s; fully actuated g_x/s = "
                    f"{_g(t['fully_actuated_displacement_per_path_length'])} (g_x = {_g(t['fully_actuated_g_x'])}, "
                    f"s = {_g(t['fully_actuated_s'])}); the passive gait's own path has |g_x|/s = "
                    f"{_g(t['passive_path_displacement_per_path_length'])}.", '',
                    _table(*speed_rows(t), markdown=True), '', t['note'] + '.', '']
        if 'efficiency_table' in d:
            fig = _paper_figure(kind, '10', '11').replace('paper ', '')
            out += [f"### Efficiency at the passive swimmer's speed{fig}", '']
            for block in d['efficiency_table']['rows']:
                out += [f"At the speed of the {block['reference']} ({_g(block['speed'])} L/s): "
                        "fully actuated optimum / "
                        f"passive = {_g(block['fully_actuated_over_passive'])}", '',
                        _table(*efficiency_rows(block), markdown=True), '']
            out += [d['efficiency_table']['note'] + '. The fully actuated efficiency at speed v grows like 1/v; '
                    'a passive efficiency "optimum" has a vanishing speed (efficiency has only a supremum), so the '
                    'comparison is made along the front instead.', '']
        if 'claims' in d:
            title = ('### Fig. 12: frequency and scale sweeps' if 'predictions_not_applicable' not in
                     d['frequency_sweeps']['optimal_speed_drive'] else
                     '### Frequency and scale sweeps (exact displacement; the CCF predictions need three links)')
            out += [title, ''] + ['- ' + s for s in claim_lines(d)] + ['']
            fs, ss = d['frequency_sweeps'], d['scale_sweeps']
            for key, title, value in (('optimal_speed_drive', 'speed-optimal drive shape vs frequency', 'speed'),
                                      ('unit_sinusoid', 'unit sinusoid vs frequency', 'speed'),
                                      ('optimal_efficiency_drive', 'efficiency-optimal drive shape vs frequency',
                                       'efficiency')):
                out += [f"#### {title} (reference frequency {_g(fs[key]['reference_frequency'])} Hz)", '',
                        _sweep_md(fs[key], 'frequency', 'f [Hz]', value), '']
            for key, title, value in (('optimal_speed_drive', 'speed-optimal drive scaled', 'speed'),
                                      ('optimal_efficiency_drive', 'efficiency-optimal drive scaled', 'efficiency')):
                out += [f"#### {title} (T = {_g(ss[key]['period_fixed'])} s)", '',
                        _sweep_md(ss[key], 'scale', 'scale', value), '']
        if 'stiffness_frequency' in d:
            sf = d['stiffness_frequency']
            out += ['### Stiffness-frequency relation', '',
                    f"Speed-optimal drive shape fixed, period optimised for each stiffness ({sf['frame']} frame, speed "
                    f"|g_xy|/T): optimal frequency = {_g(sf['slope_frequency_per_stiffness'], 6)} k, largest deviation "
                    f"from that line through the origin {_g(sf['max_relative_deviation_from_line'], 2)} (the dynamics "
                    'depend on k T only).', '',
                    _table(['k', 'T* [s]', '1/T* [Hz]', 'k T*', 'speed [L/s]'],
                           [[r['stiffness'], r['optimal_period'], r['optimal_frequency'], r['kappa'], r['speed']]
                            for r in sf['rows']], markdown=True), '']
            if sf.get('stiffness_note'):
                out += [sf['stiffness_note'] + '.', '']
        if 'bode' in d and 'pairs' in d['bode']:
            b = d['bode']
            out += ['### Transfer matrix H(s) = -(K + s M_pp(0))^-1 s M_pa(0), pair by pair', '',
                    'Relaxation rates of the passive joints (eigenvalues of M_pp(0)^-1 K): '
                    + ', '.join(_g(w, 5) for w in b['corner_frequencies_rad_s'])
                    + f" rad/s; the slowest, {_g(b['corner_frequency_rad_s'], 5)} rad/s (period "
                      f"{_g(b['corner_period'], 5)} s), sets the reference of the sweeps and limit cycles.", '',
                    'K_eq, C_eq and the Bode insets: ' + b['one_to_one_not_applicable'] + '.', '',
                    _table(['pair (driven -> passive)', 'high-frequency gain |H(i∞)|', '[dB]'],
                           [[k, p['high_frequency_gain'], p['high_frequency_gain_db']] for k, p in b['pairs'].items()],
                           markdown=True), '']
        elif 'bode' in d:
            b = d['bode']
            out += ['### Transfer function H(s) = s / (C_eq s + K_eq)', '',
                    f"K_eq = {_g(b['K_eq'], 6)}, C_eq = {_g(b['C_eq'], 6)}, corner frequency "
                    f"{_g(b['corner_frequency_rad_s'], 5)} rad/s ({_g(b['corner_frequency_hz'], 5)} Hz, period "
                    f"{_g(b['corner_period'], 5)} s), high-frequency gain {_g(b['high_frequency_gain'], 5)} "
                    f"({_g(b['high_frequency_gain_db'], 4)} dB).", '',
                    _table(['ω / ω_c', 'ω [rad/s]', 'gain [dB]', 'phase [deg]', 'enclosed area (unit sinusoid) [rad²]'],
                           [[i['omega_over_corner'], i['omega'], i['gain_db'], i['phase_deg'], i['area']]
                            for i in b['insets']], markdown=True), '']
        if 'limit_cycles' in d and 'drive' in d['limit_cycles']:
            lc = d['limit_cycles']
            out += [f"### Exact limit cycles vs the frequency-domain prediction ({lc['drive']})", '',
                    _table(['ω / ω_c', 'T [s]', 'A [rad]', 'passive joints', 'max |α_p| exact', 'max |α_p| linear',
                            'max |Δα_p| [rad]', 'relative', 'transient vs limit cycle, last cycle'],
                           [[c['omega_over_corner'], c['period'], c['amplitude'],
                             ', '.join(map(str, c['passive_joints'])), _alphas(c['passive_amplitude_exact']),
                             _alphas(c['passive_amplitude_linear']), c['max_abs_passive_error_linear'],
                             c['relative_passive_error_linear'], c['transient_last_cycle_deviation']]
                            for c in lc['cases']], markdown=True), '']
        elif 'limit_cycles' in d:
            lc = d['limit_cycles']
            out += ['### Exact limit cycles vs the frequency-domain prediction (α1 = A sin ωt)', '',
                    _table(['ω / ω_c', 'T [s]', 'A [rad]', 'max |α2| exact', 'max |α2| linear', 'max |Δα2| [rad]',
                            'relative', 'area exact', 'area linear', 'transient vs limit cycle, last cycle'],
                           [[c['omega_over_corner'], c['period'], c['amplitude'], c['alpha2_amplitude_exact'],
                             c['alpha2_amplitude_linear'], c['max_abs_alpha2_error_linear'],
                             c['relative_alpha2_error_linear'], c['area_exact'], c['area_linear'],
                             c['transient_last_cycle_deviation']] for c in lc['cases']], markdown=True), '']
    return '\n'.join(out) + '\n'
