"""Gait sweeps: drive shape fixed, period (frequency), scale or stiffness varied; exact vs CCF predictions."""
from __future__ import annotations

import numpy as np

from ..physics.drives import coefficients_by_joint
from ..physics.gait import evaluate_chain
from .predictions import gait_point, not_planar_reason, planar_shape

SCALES = tuple(float(s) for s in np.round(np.linspace(0.2, 1.2, 11), 4))


def _series(points, direction, variable, joints=2):
    """Columns of a sweep plus forward speeds / efficiencies of exact and predicted displacements
    (the predictions NaN unless the shape space is 2-D: predictions.gait_point).
    """
    keys = (('period', 'frequency', 'g_x', 'energy', 'average_power', 'area', 'ccf_integral_x', 'constant_ccf_x')
            + tuple(f'max_abs_alpha{j}' for j in range(1, joints + 1))
            + ('g_x_min_perturbation', 'ccf_integral_min_perturbation_x'))
    cols = {key: np.array([p[key] for p in points], float) for key in keys}
    out = {'variable': variable, 'direction': int(direction)}
    T, E = cols['period'], cols['energy']
    for name, key in (('exact', 'g_x'), ('ccf_integral', 'ccf_integral_x'), ('constant_ccf', 'constant_ccf_x')):
        g = direction * cols[key]
        out[f'speed_{name}'] = (g / T).tolist()
        out[f'efficiency_{name}'] = (g / E).tolist()
        if name != 'exact':
            with np.errstate(divide='ignore', invalid='ignore'):
                out[f'relative_error_{name}'] = (cols[key] / cols['g_x'] - 1).tolist()
    g_mp = cols['g_x_min_perturbation']
    sgn = np.sign(g_mp * cols['g_x'])          # the min-perturbation frame's x axis is rotated slightly
    pred_mp = direction * sgn * cols['ccf_integral_min_perturbation_x']
    out['speed_ccf_integral_min_perturbation'] = (pred_mp / T).tolist()
    out['efficiency_ccf_integral_min_perturbation'] = (pred_mp / E).tolist()
    with np.errstate(divide='ignore', invalid='ignore'):
        rel = cols['ccf_integral_min_perturbation_x'] / g_mp - 1
        out['relative_error_ccf_integral_min_perturbation'] = rel.tolist()
    for key, v in cols.items():
        out[key] = v.tolist()
    failures = [p['error'] for p in points if 'error' in p]
    if failures:
        out['failures'] = failures
    return out


def _predictions_entry(swimmer):
    """{} for three links; else {'predictions_not_applicable': why} (the prediction columns are null)."""
    return {} if planar_shape(swimmer) else {'predictions_not_applicable': not_planar_reason(swimmer)}


def _direction(points, ref_index):
    g = points[ref_index]['g_x']
    if not np.isfinite(g) or g == 0:
        vals = [p['g_x'] / p['period'] for p in points if np.isfinite(p['g_x'])]
        g = max(vals, key=abs) if vals else 1.0
    return 1 if g >= 0 else -1


def _drives(swimmer, drive) -> np.ndarray:
    """(A, m): one series c0, c1, s1, ... per driven joint (one driven joint: also just its series)."""
    c = np.asarray(drive, float)
    c = c[None] if c.ndim == 1 else c
    if c.ndim != 2 or len(c) != len(swimmer.driven_joints):
        raise ValueError(f'drive: one Fourier series per driven joint ({len(swimmer.driven_joints)}) needed '
                         f'(got shape {np.shape(drive)})')
    return c


def _drive_entry(swimmer, drive):
    """{'drive_coefficients': {"j": series}} of every driven joint's series in ``drive`` (A, m)."""
    return {'drive_coefficients': coefficients_by_joint(swimmer.driven_joints, drive)}


def frequency_sweep(swimmer, drive, reference_period, frequencies=31, span=1.5, frame='com-mean',
                    waypoints=128):
    """Drive shape fixed (``drive``: every driven joint's series c0, c1, s1, ..., (A, m); one driven joint:
    also just its series), frequency f = 1/T swept log-uniformly over +-span decades of 1/reference_period.

    The reference frequency itself is always one of the points (odd count, centred).
    """
    c = _drives(swimmer, drive)
    n = int(frequencies) | 1
    f0 = 1.0 / float(reference_period)
    f = f0 * 10.0 ** np.linspace(-span, span, n)
    pts = [gait_point(swimmer, c, 1 / fi, frame, waypoints) for fi in f]
    out = _series(pts, _direction(pts, n // 2), 'frequency', swimmer.joint_count)
    out.update({'reference_frequency': f0, 'reference_index': n // 2, **_drive_entry(swimmer, c),
                **_predictions_entry(swimmer)})
    return out


def scale_sweep(swimmer, drive, period, scales=SCALES, frame='com-mean', waypoints=128):
    """Every driven joint's series in ``drive`` multiplied by each scale factor at fixed period (fig. 12 e-h)."""
    c = _drives(swimmer, drive)
    scales = [float(s) for s in scales]
    pts = [gait_point(swimmer, s * c, period, frame, waypoints) for s in scales]
    ref = int(np.argmin(np.abs(np.asarray(scales) - 1.0)))
    out = _series(pts, _direction(pts, ref), 'scale', swimmer.joint_count)
    out.update({'scale': scales, 'period_fixed': float(period), **_drive_entry(swimmer, c),
                **_predictions_entry(swimmer)})
    return out


STIFFNESSES = (0.0025, 0.005, 0.01, 0.02, 0.04)


def stiffness_frequency(swimmer, drive, reference_period, stiffnesses=STIFFNESSES, frame='com-mean',
                        waypoints=128):
    """Speed-optimal drive frequency against stiffness, drive shape fixed (``drive``: every driven joint's
    series, the optimum at the swimmer's own stiffness).

    For each k the period is optimised (bounded scalar search on log T).  The passive dynamics depend
    on k T only, so the optimal frequency is exactly proportional to k: a line through the origin,
    slope 1 / (k T)* -- checked here point by point, not assumed.  k is every passive joint's stiffness;
    where the passive joints' stiffnesses differ, k is the first passive joint's and the others keep
    their ratios to it (``stiffness_note``).
    """
    from scipy.optimize import minimize_scalar
    c = _drives(swimmer, drive)
    common = swimmer.stiffness is not None
    k0 = swimmer.stiffness if common else float(swimmer.stiffness_vector[0])
    rows = []
    for k in stiffnesses:
        sw = swimmer.with_stiffness(float(k)) if common else swimmer.scaled_stiffness(float(k) / k0)
        T0 = float(reference_period) * k0 / float(k)

        def neg_speed(logT):
            ev = evaluate_chain(sw, c, float(np.exp(logT)), frame=frame, waypoints=waypoints, check_period_range=False)
            return -np.hypot(*ev.displacement[:2]) / ev.period

        res = minimize_scalar(neg_speed, bounds=(np.log(T0 / 4), np.log(T0 * 4)), method='bounded',
                              options={'xatol': 1e-6})
        T = float(np.exp(res.x))
        rows.append({'stiffness': float(k), 'optimal_period': T, 'optimal_frequency': 1.0 / T, 'speed': float(-res.fun),
                     'kappa': float(k) * T})
    f = np.array([r['optimal_frequency'] for r in rows])
    ks = np.array([r['stiffness'] for r in rows])
    slope = float(np.sum(f * ks) / np.sum(ks * ks))      # least-squares line through the origin
    out = {'rows': rows, 'slope_frequency_per_stiffness': slope,
           'max_relative_deviation_from_line': float(np.max(np.abs(f / (slope * ks) - 1))),
           **_drive_entry(swimmer, c), 'frame': frame}
    if not common:
        out['stiffness_note'] = (f'the passive joints\' stiffnesses differ: k is joint '
                                 f'{swimmer.passive_joints[0] + 1}\'s, the others scaled in proportion')
    return out
