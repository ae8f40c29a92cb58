"""The paper's comparisons (figs. 8-12) as numbers: plain dicts, no plotting, no ROS.

Everything here is computed from the physics core and the optimizer:

* ``ccf_integral``: the integral of D(-A) over the region enclosed by a sampled closed gait,
  by Green's theorem, signed by orientation (counter-clockwise positive; winding numbers of
  self-intersecting loops are handled automatically):

      iint D dalpha1 dalpha2 = oint F(alpha1, alpha2) dalpha2,
      F(alpha1, alpha2) = int_0^alpha1 D(s, alpha2) ds = alpha1 int_0^1 D(u alpha1, alpha2) du,

  the inner integral by Gauss-Legendre quadrature at every sample, the outer one spectrally
  (the gait is smooth and periodic).  No grid, no interpolation.
* ``constant_ccf``: the small-amplitude (Passov et al.) prediction, signed enclosed area times
  D(-A)_x(0) in the middle-link (link-attached) frame (-5/243 for the default Purcell swimmer).
* gait sweeps (sweeps.py: drive shape fixed, period varied; drive scaled at fixed period) comparing the
  exact displacement (evaluate_chain, exact limit cycle) with both predictions.  The predictions
  are evaluated on the exact limit-cycle gait, so only the CCF approximation is compared.
* the speed / efficiency tables of figs. 8-11(c): passive optimum vs fully actuated swimmer.

Sign convention: the passive swimmer's direction of travel is set by its dynamics (Purcell
swims toward -x with the signs of docs/conventions.md).  Sweeps report *forward* quantities: the signed value
times the direction of the exact displacement at the reference gait, so a prediction with the
wrong sign shows up negative.  Tables use magnitudes |g_x|.
"""
from __future__ import annotations

import numpy as np

from ..optimize.seeds import corner_period
from ..physics.constraint_curvature import ccf_grid
from .claims import FLAT_RTOL, interior_maximum, monotonic_increasing, sweep_claims, trend
from .frequency_domain import (BODE_INSET_FACTORS, LIMIT_CYCLE_AMPLITUDES, LIMIT_CYCLE_FREQUENCY_FACTORS, bode_data,
                               limit_cycle_comparison, not_one_to_one_reason)
from .predictions import (ccf_integral, constant_ccf_value, gait_point, not_planar_reason, one_to_one, planar_shape,
                          signed_area)
from .study import POWER_FACTORS, AnalysisError, Study, StudyOptions, optimum_summary, public
from .sweeps import SCALES, STIFFNESSES, frequency_sweep, scale_sweep, stiffness_frequency
from .tables import EFFICIENCY_FRONT_POINTS, efficiency_table, speed_table

__all__ = ['BODE_INSET_FACTORS', 'EFFICIENCY_FRONT_POINTS', 'FLAT_RTOL', 'LIMIT_CYCLE_AMPLITUDES',
           'LIMIT_CYCLE_FREQUENCY_FACTORS', 'POWER_FACTORS', 'SCALES', 'STIFFNESSES',
           'AnalysisError', 'Study', 'StudyOptions', 'analyze_swimmer', 'bode_data', 'ccf_integral',
           'constant_ccf_value', 'efficiency_table', 'frequency_sweep', 'gait_point',
           'interior_maximum', 'limit_cycle_comparison', 'monotonic_increasing', 'optimum_summary', 'public',
           'run_study', 'scale_sweep', 'signed_area', 'speed_table',
           'stiffness_frequency', 'sweep_claims', 'trend']


def _gait_samples(ev, driven) -> dict:
    """Samples of one cycle for the figures (private: not written to the JSON report): every joint's angle
    as ``_alpha{j}`` (1-based j), the dissipated power and the actuators' power (summed over the swimmer's
    driven joints ``driven``, 0-based).
    """
    d = list(driven)
    p_act = np.sum(ev.r_dot[:, d] * ev.torque[:, d], axis=1)
    out = {'_tau': ev.tau.tolist()}
    out.update({f'_alpha{j + 1}': ev.r[:, j].tolist() for j in range(ev.r.shape[1])})
    out.update({'_power_dissipated': np.asarray(ev.power).tolist(), '_power_actuator': p_act.tolist(),
                '_driven': [j + 1 for j in d]})
    return out


def _ccf_map(study, kind, extent):
    o = study.options
    g, D = ccf_grid(study.swimmer(kind), extent=extent, points=o.ccf_points, frame=o.frame)
    return {'_grid': g.tolist(), '_ccf_x': D[..., 0].tolist(), 'extent': extent, 'frame': o.frame,
            'max_abs': float(np.max(np.abs(D[..., 0]))),
            'value_at_origin': float(D[o.ccf_points // 2, o.ccf_points // 2, 0])}


def _driven_series(sw, res) -> np.ndarray:
    """(A, m): the optimum's series of every driven joint of the swimmer."""
    return res.evaluation.coefficients[list(sw.driven_joints)]


def _unit_sinusoid(sw) -> np.ndarray:
    """sin(2 pi t / T) on every driven joint (one driven joint: the paper's alpha1 = sin(omega t))."""
    c = np.zeros((len(sw.driven_joints), 3))
    c[:, 2] = 1.0
    return c


def _chain_entries(sw) -> dict:
    """What a chain's report adds: its joints, and why the three-link-only figures are null or absent (nothing
    for three links with joint 1 driven and joint 2 passive, the paper's layout).
    """
    if planar_shape(sw) and tuple(sw.driven_joints) == (0,):
        return {}
    out = {'joints': sw.describe()['joints'],
           'driven_joints': [j + 1 for j in sw.driven_joints], 'passive_joints': [j + 1 for j in sw.passive_joints]}
    if not planar_shape(sw):
        out['not_applicable'] = {
            'constant_ccf_value_middle_frame': not_planar_reason(sw),
            'ccf_predictions': not_planar_reason(sw),
            'ccf_map': not_planar_reason(sw)}
    if not one_to_one(sw):
        out.setdefault('not_applicable', {})['transfer_function_1x1'] = not_one_to_one_reason(sw)
    return out


def _forward_travel_note(ev):
    """Why the forward figures |g_x| are not this swimmer's progress, if its passive speed optimum travels more
    than 60 deg off the frame's x axis (None otherwise; the optimizer starts each gait where the travel lies
    along x, which some chains cannot do: a symmetric chain driven at its middle joint has g_x = 0).
    """
    g = ev.displacement
    gxy = float(np.hypot(g[0], g[1]))
    if gxy == 0 or abs(g[0]) >= 0.5 * gxy:
        return None
    return (f'the passive speed optimum travels at {np.degrees(np.arctan2(g[1], g[0])):.0f} deg to the '
            f'{ev.frame} frame\'s x axis (no start phase of the optimizer aligns it): the forward figures |g_x| '
            f'of the tables, sweeps and claims ({abs(g[0]):.3g} per cycle) are not its progress; its net speed |g|/T '
            f'({gxy / ev.period:.4g} L/s) is')


def analyze_swimmer(study: Study, kind: str, sections=('tables', 'sweeps', 'frequency', 'maps')) -> dict:
    """Every comparison for one swimmer as a dict; keys starting with '_' hold plot samples only.

    Any swimmer with a passive joint: the optima, tables, the exact columns of the sweeps, the stiffness-
    frequency relation, the transfer matrix and the limit cycles.  The CCF predictions, the CCF map and
    the constant-CCF value exist for three links only (null, or left out, with the reason under
    ``not_applicable``); K_eq, C_eq and the Bode insets for one driven and one passive joint only.
    """
    o = study.options
    sw = study.swimmer(kind)
    out = {'swimmer': kind, 'stiffness': sw.stiffness, 'link_lengths': list(sw.link_lengths),
           'drag_ratio': sw.drag_ratio, 'frame': o.frame,
           'constant_ccf_value_middle_frame': constant_ccf_value(sw) if planar_shape(sw) else None,
           **_chain_entries(sw)}
    optima = {}
    for objective in ('speed', 'efficiency', 'fully-actuated'):
        res = study.optimum(kind, objective)
        optima[objective] = {**optimum_summary(res), **_gait_samples(res.evaluation, sw.driven_joints)}
    out['optima'] = optima
    note = _forward_travel_note(study.optimum(kind, 'speed').evaluation)
    if note:
        out['forward_travel_note'] = note
    fa = study.optimum(kind, 'fully-actuated')
    out['optima']['fully-actuated']['note'] = (
        'fully actuated optimum of g_x/s; its shape is both speed- and efficiency-optimal; evaluated here at '
        f"constant power {fa.extra.get('power', float('nan')):.3g}")
    if 'tables' in sections:
        study.say(f'{kind}: tables')
        out['speed_table'] = speed_table(study, kind)
        out['efficiency_table'] = efficiency_table(study, kind)
    if 'sweeps' in sections:
        study.say(f'{kind}: frequency and scale sweeps')
        spd = study.optimum(kind, 'speed')
        eff = study.optimum(kind, 'efficiency')
        Tc = corner_period(sw)
        args = dict(frequencies=o.frequencies, span=o.frequency_span, frame=o.frame, waypoints=o.evaluation_waypoints)
        sweeps = {
            'optimal_speed_drive': frequency_sweep(sw, _driven_series(sw, spd), spd.period, **args),
            'unit_sinusoid': frequency_sweep(sw, _unit_sinusoid(sw), Tc, **args),
            'optimal_efficiency_drive': frequency_sweep(sw, _driven_series(sw, eff), eff.period, **args),
        }
        sargs = dict(scales=o.scales, frame=o.frame, waypoints=o.evaluation_waypoints)
        scales = {
            'optimal_speed_drive': scale_sweep(sw, _driven_series(sw, spd), spd.period, **sargs),
            'optimal_efficiency_drive': scale_sweep(sw, _driven_series(sw, eff), eff.period, **sargs),
        }
        out['frequency_sweeps'] = sweeps
        out['scale_sweeps'] = scales
        out['claims'] = sweep_claims(sweeps, scales)
        out['stiffness_frequency'] = stiffness_frequency(sw, _driven_series(sw, spd), spd.period, frame=o.frame,
                                                         waypoints=o.evaluation_waypoints)
    if 'frequency' in sections:
        study.say(f'{kind}: Bode data and limit cycles')
        out['bode'] = bode_data(sw)
        out['limit_cycles'] = limit_cycle_comparison(sw, cycles=o.transient_cycles)
    if 'maps' in sections and planar_shape(sw):
        amax = max(float(np.max(np.abs(np.asarray(optima[k]['_alpha1'] + optima[k]['_alpha2']))))
                   for k in optima)
        extent = round(max(2.2, 1.1 * amax, 1.1 * o.joint_limit), 2)
        if o.frame == 'min-perturbation':
            from ..physics.frames import MIN_PERTURBATION_EXTENT
            extent = min(extent, MIN_PERTURBATION_EXTENT)
        out['ccf_map'] = _ccf_map(study, kind, extent)
    return out


def run_study(swimmers, options: StudyOptions | None = None, progress=None, sections=None):
    """Analyses for several swimmers sharing one Study (optimizer results cached).

    swimmers: kinds ('purcell', 'tlink', built at the options' stiffness) or built Swimmers (any chain
    with a passive joint, e.g. from physics.resolve_swimmer), reported under their names.
    """
    study = Study(options, progress)
    kinds = [s if isinstance(s, str) else study.add(s) for s in swimmers]
    kw = {} if sections is None else {'sections': sections}
    opts = study.options.to_dict()
    if {study.swimmer(k).stiffness for k in kinds} != {study.options.stiffness}:
        opts['stiffness'] = None        # not every swimmer's: each carries its own ('stiffness', 'joints')
    return study, {'options': opts, 'swimmers': {k: analyze_swimmer(study, k, **kw) for k in kinds}}
