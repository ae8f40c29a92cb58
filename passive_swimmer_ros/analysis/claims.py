"""The paper's fig. 12 statements (trends, interior peaks) evaluated on computed sweeps."""
from __future__ import annotations

import numpy as np


def _finite(a):
    a = np.asarray(a, float)
    return a[np.isfinite(a)]


FLAT_RTOL = 1e-4   # changes below this fraction of the largest value count as flat in the trend checks


def monotonic_increasing(values, rtol=FLAT_RTOL) -> bool:
    v = _finite(values)
    return bool(v.size >= 2 and np.all(np.diff(v) > -rtol * np.max(np.abs(v))))


def trend(values) -> str:
    """'increasing' | 'decreasing' | 'peaked' (one interior maximum) | 'non-monotonic' (FLAT_RTOL tolerance)."""
    v = _finite(values)
    if monotonic_increasing(v):
        return 'increasing'
    if monotonic_increasing(-v):
        return 'decreasing'
    i = int(np.argmax(v))
    if monotonic_increasing(v[:i + 1]) and monotonic_increasing(-v[i:]):
        return 'peaked'
    return 'non-monotonic'


def interior_maximum(values, drop=0.01):
    """(is the maximum interior with both ends at least `drop` (relative) below it, index of max)."""
    v = np.asarray(values, float)
    if not np.all(np.isfinite(v)) or v.size < 3:
        return False, int(np.nanargmax(v)) if np.any(np.isfinite(v)) else -1
    i = int(np.argmax(v))
    ok = 0 < i < v.size - 1 and v[0] < (1 - drop) * v[i] and v[-1] < (1 - drop) * v[i]
    return bool(ok), i


def _predicted(sweep) -> bool:
    """The sweep has CCF predictions (three links; else predictions_not_applicable says why)."""
    return 'predictions_not_applicable' not in sweep


def sweep_claims(sweeps: dict, scale_sweeps: dict) -> dict:
    """The paper's fig. 12 statements, evaluated on the exact (and, where they exist, predicted) sweeps.

    A sweep without CCF predictions (more than three links) is judged on its exact columns only: the
    statements about the predictions are left out, not reported as false.
    """
    out = {}
    s = sweeps['optimal_speed_drive']
    ok, i = interior_maximum(s['speed_exact'])
    v = np.asarray(s['speed_exact'])
    out['optimal_speed_drive'] = {
        'speed_not_monotonic_in_frequency': not monotonic_increasing(v),
        'interior_peak_with_1pct_drop_both_sides': ok,
        'peak_frequency': s['frequency'][i], 'peak_speed': float(v[i]),
        'speed_at_highest_frequency': float(v[-1]), 'speed_at_lowest_frequency': float(v[0]),
        'drop_from_peak_at_highest_frequency': float(1 - v[-1] / v[i]),
    }
    if _predicted(s):
        out['optimal_speed_drive'].update({
            'constant_ccf_speed_monotonic_in_frequency': monotonic_increasing(s['speed_constant_ccf']),
            'ccf_integral_speed_monotonic_in_frequency': monotonic_increasing(s['speed_ccf_integral']),
            'speed_trend_exact': trend(v), 'speed_trend_ccf_integral': trend(s['speed_ccf_integral']),
            'speed_trend_constant_ccf': trend(s['speed_constant_ccf'])})
    else:
        out['optimal_speed_drive']['speed_trend_exact'] = trend(v)
    s = sweeps['unit_sinusoid']
    out['unit_sinusoid'] = {'speed_monotonic_in_frequency': monotonic_increasing(s['speed_exact'])}
    if _predicted(s):
        out['unit_sinusoid']['constant_ccf_speed_monotonic_in_frequency'] = monotonic_increasing(
            s['speed_constant_ccf'])
    out['unit_sinusoid']['speed_at_highest_frequency'] = float(s['speed_exact'][-1])
    s = sweeps['optimal_efficiency_drive']
    e = np.asarray(s['efficiency_exact'])
    c = out['optimal_efficiency_drive'] = {
        'efficiency_max_at_lowest_frequency': bool(e[0] >= (1 - FLAT_RTOL) * np.nanmax(e)),
        'efficiency_monotonic_decreasing_in_frequency': monotonic_increasing(e[::-1]),
        'efficiency_trend_exact': trend(e)}
    if _predicted(s):
        c['efficiency_trend_constant_ccf'] = trend(s['efficiency_constant_ccf'])
    c.update({'relative_drop_from_max_at_lowest_frequency': float(1 - e[0] / np.nanmax(e)),
              'efficiency_at_lowest_frequency': float(e[0])})
    if _predicted(s):
        c.update({'constant_ccf_efficiency_at_lowest_frequency': float(s['efficiency_constant_ccf'][0]),
                  'ccf_integral_efficiency_at_lowest_frequency': float(s['efficiency_ccf_integral'][0])})
    for name, sw in scale_sweeps.items():
        x = out[f'scaled_{name}'] = {}
        if _predicted(sw):
            ref = int(np.argmin(np.abs(np.asarray(sw['scale']) - 1.0)))
            ei = abs(sw['relative_error_ccf_integral'][ref])
            ec = abs(sw['relative_error_constant_ccf'][ref])
            x.update({'relative_error_ccf_integral_at_scale_1': ei, 'relative_error_constant_ccf_at_scale_1': ec,
                      'ccf_integral_closer_than_constant_ccf_at_scale_1': bool(ei < ec)})
        x['exact_speed_monotonic_in_scale'] = monotonic_increasing(sw['speed_exact'])
        if _predicted(sw):
            x['constant_ccf_speed_monotonic_in_scale'] = monotonic_increasing(sw['speed_constant_ccf'])
        for q in ('speed', 'efficiency'):
            for m in (('exact', 'ccf_integral', 'constant_ccf') if _predicted(sw) else ('exact',)):
                x[f'{q}_trend_{m}'] = trend(sw[f'{q}_{m}'])
    return out
