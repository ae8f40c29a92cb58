"""The CCF predictions of a gait's displacement beside its exact figures.

The Green's-theorem integral of D(-A) and the constant-CCF small-amplitude value; see
comparisons.py for the method.
"""
from __future__ import annotations

import numpy as np

from ..physics import fourier
from ..physics.constraint_curvature import ccf
from ..physics.gait import evaluate_chain
from ..physics.passive import LimitCycleError

_GAUSS = np.polynomial.legendre.leggauss(16)   # exact to ~1e-15 for |alpha| <= 2.6 (checked vs 32)


def one_to_one(swimmer) -> bool:
    """One driven and one passive joint: H(s) = s / (C_eq s + K_eq) is a 1 x 1 high-pass (K_eq, C_eq, corner)."""
    return len(swimmer.driven_joints) == 1 and len(swimmer.passive_joints) == 1


def planar_shape(swimmer) -> bool:
    """A 2-D shape space (three links): the CCF is one function on the (alpha1, alpha2) plane."""
    return swimmer.joint_count == 2


NOT_PLANAR = ('not applicable: the CCF-integral and constant-CCF predictions integrate D(-A)_x over the area a '
              'gait encloses in the (alpha1, alpha2) plane, which needs a 2-D shape space (three links); this '
              'swimmer has {joints} joints (its constraint curvature has one component per pair of joints and a '
              'gait encloses no single area), so the CCF map, the enclosed area and the minimum-perturbation '
              'frame do not exist for it either')


def not_planar_reason(swimmer) -> str:
    return NOT_PLANAR.format(joints=swimmer.joint_count)


def signed_area(r) -> float:
    """Signed area enclosed by a closed gait sampled at equally spaced phases (CCW > 0)."""
    r = np.asarray(r, float)
    return float(np.mean(r[:, 0] * fourier.spectral_derivative(r[:, 1])))


def ccf_integral(swimmer, r, frame='com-mean') -> np.ndarray:
    """iint D(-A) (x, y, theta) over the region enclosed by the sampled closed gait r (n, 2).

    Signed by orientation (counter-clockwise positive), by Green's theorem (module docstring).
    """
    r = np.asarray(r, float)
    a1, a2 = r[:, 0], r[:, 1]
    a2p = fourier.spectral_derivative(a2)
    u, w = _GAUSS
    s = a1[:, None] * (u + 1) / 2
    pts = np.stack([s, np.broadcast_to(a2[:, None], s.shape)], axis=-1)
    D = ccf(swimmer, pts, frame)                                  # (n, m, 3)
    F = np.einsum('nmc,m->nc', D, w) * (a1 / 2)[:, None]          # int_0^a1 D(s, a2) ds
    return np.mean(F * a2p[:, None], axis=0)


def constant_ccf_value(swimmer) -> float:
    """D(-A)_x at r = 0 in the middle-link (link-attached) frame (-5/243 for default Purcell).

    Three links only (a 2-D shape space, where the CCF is one function): ValueError otherwise.
    """
    if not planar_shape(swimmer):
        raise ValueError(f'the constant-CCF value D(-A)_x(0) is defined for three links (a 2-D shape space); '
                         f'swimmer {swimmer.name} has {swimmer.joint_count} joints')
    return float(ccf(swimmer, np.zeros(2), 'middle')[0])


def _min_perturbation_pair(swimmer, ev):
    """Exact x displacement and CCF-integral prediction in the (coupled) minimum-perturbation frame;
    NaN when the gait leaves the frame's grid.
    """
    from ..physics.frames import MinPerturbationFrame
    from ..physics.reconstruction import conjugate
    frame = MinPerturbationFrame(swimmer)
    try:
        g = conjugate(ev.displacement_middle, frame.offset(ev.r[0])[0])
        return float(g[0]), float(ccf_integral(swimmer, ev.r, frame)[0])
    except ValueError:
        return float('nan'), float('nan')


PREDICTION_KEYS = ('area', 'ccf_integral_x', 'constant_ccf_x', 'g_x_min_perturbation',
                   'ccf_integral_min_perturbation_x')
"""gait_point's figures that exist for a 2-D shape space (three links) only: NaN for other swimmers."""


def gait_point(swimmer, drives, period, frame='com-mean', waypoints=128, prescribed=None):
    """Exact figures of one gait (``drives``, ``prescribed`` as evaluate_chain takes them; the period not
    held to PERIOD_RANGE: the sweeps reach 1.5 decades either side of an optimum), ``max_abs_alpha{j}`` per
    joint, and for three links the CCF predictions of its x displacement (signed); the CCF integral also in
    the minimum-perturbation frame, beside that frame's exact displacement.  Swimmers with more joints
    have NaN in PREDICTION_KEYS (no 2-D shape plane to integrate over).
    """
    T = float(period)
    nan = float('nan')
    try:
        ev = evaluate_chain(swimmer, drives, T, prescribed, frame, waypoints, check_period_range=False)
    except (LimitCycleError, ValueError) as exc:   # recorded per point ('failures'), never fatal
        out = {'period': T, 'frequency': 1 / T, 'g_x': nan, 'g_theta': nan, 'energy': nan,
               'average_power': nan, 'path_length': nan, **dict.fromkeys(PREDICTION_KEYS, nan),
               'error': str(exc)}
        out.update({f'max_abs_alpha{j + 1}': nan for j in range(swimmer.joint_count)})
        return out
    out = {'period': T, 'frequency': 1 / T, 'g_x': float(ev.displacement[0]), 'g_theta': float(ev.displacement[2]),
           'energy': ev.energy, 'average_power': ev.average_power, 'path_length': ev.path_length}
    if planar_shape(swimmer):
        area = signed_area(ev.r)
        g_mp, ccf_mp = _min_perturbation_pair(swimmer, ev)
        out.update({'area': area, 'ccf_integral_x': float(ccf_integral(swimmer, ev.r, frame)[0]),
                    'constant_ccf_x': area * constant_ccf_value(swimmer),
                    'g_x_min_perturbation': g_mp, 'ccf_integral_min_perturbation_x': ccf_mp})
    else:
        out.update(dict.fromkeys(PREDICTION_KEYS, nan))
    out.update({f'max_abs_alpha{j + 1}': float(ev.max_abs_alpha[j]) for j in range(swimmer.joint_count)})
    return out
