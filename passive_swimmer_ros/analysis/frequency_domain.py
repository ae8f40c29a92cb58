"""Bode data of the passive joints; exact limit cycles and transients vs the linear prediction.

One driven and one passive joint (the paper's swimmers): H(s) = s / (C_eq s + K_eq), its corner
frequency, the unit-sinusoid insets and the (alpha1, alpha2) loops.  Any other chain: the transfer
matrix H(s) (P x A, physics.passive.TransferMatrix) pair by pair, the passive joints' relaxation
rates, and the exact limit cycles of every passive joint against the linear prediction, for the
same sinusoid on every driven joint.
"""
from __future__ import annotations

import numpy as np

from ..physics import fourier
from ..physics.drives import coefficients_by_joint
from ..physics.passive import TransferMatrix, passive_cycle_from_drives, simulate_chain_transient
from .predictions import one_to_one, signed_area

LIMIT_CYCLE_AMPLITUDES = (0.5, 1.0, 1.5)
LIMIT_CYCLE_FREQUENCY_FACTORS = (1.0, 3.0)      # drive frequency / corner frequency
BODE_INSET_FACTORS = (0.1, 0.3, 1.0, 3.0, 10.0)  # inset frequency / corner frequency
NOT_ONE_TO_ONE = ('not applicable: K_eq, C_eq, the single corner frequency and the unit-sinusoid insets describe '
                  'H(s) = s / (C_eq s + K_eq) of one driven and one passive joint; this swimmer has {a} driven '
                  'and {p} passive joints: H(s) is a {p} x {a} matrix, given pair by pair, with one relaxation '
                  'rate per passive mode (corner_frequency_rad_s is the slowest)')


def not_one_to_one_reason(swimmer) -> str:
    return NOT_ONE_TO_ONE.format(a=len(swimmer.driven_joints), p=len(swimmer.passive_joints))


def _bode(tm, omega):
    """(magnitude [dB], phase [deg]) of the 1 x 1 H at angular frequencies omega [rad/s]."""
    (mag, phase, _), = tm.bode(omega).values()
    return mag, phase


def _chain_bode(swimmer, points, decades):
    """Bode data of every (driven, passive) pair of H, relaxation rates and high-frequency gains."""
    tm = TransferMatrix.of(swimmer)
    rates = tm.corner_frequencies
    wc = float(rates[0])
    w = np.geomspace(wc * 10.0 ** -decades, float(rates[-1]) * 10.0 ** decades, int(points))
    h_inf = -np.linalg.solve(tm.M_pp, tm.M_pa)                   # H(s -> infinity), (P, A)
    pairs, curves = {}, {}
    for (label, (mag, phase, _)), (i, k) in zip(tm.bode(w).items(),
                                               ((i, k) for i in range(len(tm.passive)) for k in range(len(tm.driven)))):
        g = float(abs(h_inf[i, k]))
        with np.errstate(divide='ignore'):
            pairs[label] = {'driven_joint': tm.driven[k] + 1, 'passive_joint': tm.passive[i] + 1,
                            'high_frequency_gain': g, 'high_frequency_gain_db': float(20 * np.log10(g))}
        curves[label] = {'magnitude_db': mag.tolist(),
                         'phase_deg': np.degrees(np.unwrap(np.radians(phase))).tolist()}
    return {'K_eq': None, 'C_eq': None, 'one_to_one_not_applicable': not_one_to_one_reason(swimmer),
            'corner_frequency_rad_s': wc, 'corner_frequency_hz': wc / (2 * np.pi), 'corner_period': 2 * np.pi / wc,
            'corner_frequencies_rad_s': rates.tolist(), 'high_frequency_gain': None, 'high_frequency_gain_db': None,
            'pairs': pairs, 'insets': [], '_omega': w.tolist(), '_pairs': curves}


def bode_data(swimmer, points=400, decades=2.0, inset_factors=BODE_INSET_FACTORS, samples=128):
    """H(i omega) over +-decades around the corner frequency, and the unit-sinusoid gait at insets (one
    driven and one passive joint); any other chain: every pair of H over +-decades around its relaxation
    rates (no insets: ``one_to_one_not_applicable`` says why).
    """
    if not one_to_one(swimmer):
        return _chain_bode(swimmer, points, decades)
    tm = TransferMatrix.of(swimmer)
    K_eq, C_eq, wc = tm.K_eq, tm.C_eq, tm.corner_frequency
    w = wc * np.logspace(-decades, decades, int(points))
    mag, phase = _bode(tm, w)
    phase = np.degrees(np.unwrap(np.radians(phase)))
    insets = []
    tau = fourier.phases(samples)
    for fac in inset_factors:
        om = wc * fac
        T = 2 * np.pi / om
        c2 = tm.steady_state([[0.0, 0.0, 1.0]], T)[0]
        a2, _ = fourier.sample(c2, samples)
        m, p = _bode(tm, [om])
        insets.append({'omega': om, 'omega_over_corner': fac, 'gain_db': float(m[0]), 'phase_deg': float(p[0]),
                       'passive_coefficients': coefficients_by_joint(tm.passive, [c2]),
                       'area': signed_area(np.stack([np.sin(2 * np.pi * tau), a2], -1)),
                       '_alpha1': np.sin(2 * np.pi * tau).tolist(), '_alpha2': a2.tolist()})
    return {'K_eq': K_eq, 'C_eq': C_eq, 'corner_frequency_rad_s': wc, 'corner_frequency_hz': wc / (2 * np.pi),
            'corner_period': 2 * np.pi / wc, 'high_frequency_gain': float(1 / abs(C_eq)),
            'high_frequency_gain_db': float(20 * np.log10(1 / abs(C_eq))),
            'insets': insets, '_omega': w.tolist(), '_magnitude_db': mag.tolist(), '_phase_deg': phase.tolist()}


def _chain_limit_cycles(swimmer, amplitudes, frequency_factors, cycles, samples):
    """limit_cycle_comparison of a chain: A sin(omega t) on every driven joint, every passive joint compared."""
    tm = TransferMatrix.of(swimmer)
    wc = float(tm.corner_frequencies[0])
    A, passive = len(tm.driven), [j + 1 for j in tm.passive]
    cases = []
    for fac in frequency_factors:
        T = 2 * np.pi / (wc * fac)
        for amp in amplitudes:
            c = np.zeros((A, 3))
            c[:, 2] = float(amp)
            lin = np.stack([fourier.sample(cp, samples)[0] for cp in tm.steady_state(c, T)], -1)   # (n, P)
            pc = passive_cycle_from_drives(swimmer, c, T, waypoints=samples)
            exact = pc.passive                                                   # (n, P)
            t, r = simulate_chain_transient(swimmer, c, T, cycles=cycles, points_per_cycle=100, rtol=1e-8,
                                            atol=1e-10)
            last = t >= (cycles - 1) * T - 1e-9
            lc_at = fourier.evaluate_at_many(fourier.fit(exact.T, samples // 2 - 1), (t[last] / T) % 1.0)[0]
            amp_exact = np.max(np.abs(exact), axis=0)
            err = float(np.max(np.abs(exact - lin)))
            cases.append({
                'omega_over_corner': fac, 'omega': wc * fac, 'period': T, 'amplitude': float(amp),
                'passive_joints': passive, 'passive_amplitude_exact': amp_exact.tolist(),
                'passive_amplitude_linear': np.max(np.abs(lin), axis=0).tolist(),
                'max_abs_passive_error_linear': err, 'relative_passive_error_linear': err / float(amp_exact.max()),
                'transient_last_cycle_deviation': float(np.max(np.abs(r[last][:, list(tm.passive)] - lc_at))),
                '_t': t.tolist(), '_r': r.tolist(), '_lc_passive': exact.tolist(), '_linear_passive': lin.tolist()})
    return {'amplitudes': list(amplitudes), 'frequency_factors': list(frequency_factors), 'cycles': cycles,
            'drive': 'A sin(omega t) on every driven joint (' + ', '.join(str(j + 1) for j in tm.driven) + ')',
            'corner_frequency_rad_s': wc, 'cases': cases}


def limit_cycle_comparison(swimmer, amplitudes=LIMIT_CYCLE_AMPLITUDES, frequency_factors=LIMIT_CYCLE_FREQUENCY_FACTORS,
                           cycles=6, samples=256):
    """Exact transients from alpha2 = 0 and exact limit cycles vs the linear (constant-M) prediction.

    Chains other than one driven + one passive joint: the same sinusoid A sin(omega t) on every driven
    joint, omega a multiple of the slowest relaxation rate, every passive joint compared (``passive_*``
    figures: the largest over the passive joints).
    """
    if not one_to_one(swimmer):
        return _chain_limit_cycles(swimmer, amplitudes, frequency_factors, cycles, samples)
    tm = TransferMatrix.of(swimmer)
    wc = tm.corner_frequency
    cases = []
    for fac in frequency_factors:
        T = 2 * np.pi / (wc * fac)
        for amp in amplitudes:
            c1 = np.array([0.0, 0.0, float(amp)])
            c2 = tm.steady_state(c1[None], T)[0]
            lin, _ = fourier.sample(c2, samples)
            pc = passive_cycle_from_drives(swimmer, c1[None], T, waypoints=samples)
            lc_alpha1, lc_alpha2 = pc.drive[:, 0], pc.passive[:, 0]
            # rtol 1e-8 is plenty for a picture (1e-10 rad from the 1e-10 run) and 3x faster
            t, r = simulate_chain_transient(swimmer, c1[None], T, cycles=cycles, points_per_cycle=100, rtol=1e-8,
                                            atol=1e-10)
            a1, a2 = r[:, swimmer.driven_joints[0]], r[:, swimmer.passive_joints[0]]   # [driven, passive], as lc_*
            last = t >= (cycles - 1) * T - 1e-9
            lc_at = fourier.evaluate_at(fourier.fit(lc_alpha2, samples // 2 - 1), (t[last] / T) % 1.0)[0]
            amp2 = float(np.max(np.abs(lc_alpha2)))
            r_exact = np.stack([lc_alpha1, lc_alpha2], -1)
            r_lin = np.stack([lc_alpha1, lin], -1)
            cases.append({
                'omega_over_corner': fac, 'omega': wc * fac, 'period': T, 'amplitude': float(amp),
                'alpha2_amplitude_exact': amp2, 'alpha2_amplitude_linear': float(np.max(np.abs(lin))),
                'max_abs_alpha2_error_linear': float(np.max(np.abs(lc_alpha2 - lin))),
                'relative_alpha2_error_linear': float(np.max(np.abs(lc_alpha2 - lin)) / amp2),
                'area_exact': signed_area(r_exact), 'area_linear': signed_area(r_lin),
                'transient_last_cycle_deviation': float(np.max(np.abs(a2[last] - lc_at))),
                '_t': t.tolist(), '_alpha1': a1.tolist(), '_alpha2': a2.tolist(),
                '_lc_alpha1': lc_alpha1.tolist(), '_lc_alpha2': lc_alpha2.tolist(), '_linear_alpha2': lin.tolist()})
    return {'amplitudes': list(amplitudes), 'frequency_factors': list(frequency_factors), 'cycles': cycles,
            'cases': cases}
