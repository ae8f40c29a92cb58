"""PNG figures of the comparisons (matplotlib object API with the Agg canvas; no pyplot state).

Every function takes the dict of ``comparisons.analyze_swimmer`` (the private '_' keys hold
the samples) and writes one PNG, returning its path.
"""
from __future__ import annotations

import os

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .report import file_label, optimum_label

NAMES = {'purcell': 'Purcell', 'tlink': 'T-link'}
PASSIVE = '#d62728'
DPI = 130


def _figure(w, h, dpi=DPI):
    fig = Figure(figsize=(w, h), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path, dpi=DPI):
    fig.savefig(path, dpi=dpi)
    return path


def _name(d):
    return NAMES.get(d['swimmer'], d['swimmer'])


def _sub(d):
    k = 'k per joint' if d['stiffness'] is None else f"k = {d['stiffness']:g}"
    return f"{k}, {d['frame']} frame"


# --------------------------------------------------------------------------- CCF maps
def _power_line(ax, a1, a2, power, color=PASSIVE, wmin=0.6, wmax=6.0, zorder=4, data_per_point=None):
    """Closed gait as a LineCollection with linewidth ~ |power| (white halo underneath).

    data_per_point (rad per typographic point): if given, the widest stroke is capped at a
    quarter of the loop's narrow width, so a thin loop is not drawn as a wide band.
    """
    if data_per_point:
        narrow = min(np.ptp(a1), np.ptp(a2)) / data_per_point
        wmax = max(wmin + 0.4, min(wmax, 0.25 * narrow))
        wmin = min(wmin, 0.5 * wmax)
    a1 = np.append(a1, a1[0])
    a2 = np.append(a2, a2[0])
    p = np.abs(np.asarray(power, float))
    p = np.append(p, p[0])
    pm = 0.5 * (p[:-1] + p[1:])
    widths = wmin + (wmax - wmin) * pm / pm.max() if pm.max() > 0 else np.full(pm.size, wmin)
    seg = np.stack([np.stack([a1[:-1], a2[:-1]], -1), np.stack([a1[1:], a2[1:]], -1)], axis=1)
    ax.add_collection(LineCollection(seg, linewidths=widths + 2.0, colors='white', zorder=zorder, capstyle='round'))
    ax.add_collection(LineCollection(seg, linewidths=widths, colors=color, zorder=zorder + 0.1, capstyle='round'))


def _arrow(ax, a1, a2, color, j=None, zorder=6):
    n = len(a1)
    j = n // 8 if j is None else j
    k = (j + max(1, n // 40)) % n
    ax.annotate('', xy=(a1[k], a2[k]), xytext=(a1[j], a2[j]), zorder=zorder,
                arrowprops=dict(arrowstyle='-|>', color=color, lw=1.5, mutation_scale=18))


def _ccf_background(ax, grid, D, vmax, cmap='PuOr_r'):
    e = (grid[0], grid[-1], grid[0], grid[-1])
    im = ax.imshow(np.asarray(D).T, origin='lower', extent=e, cmap=cmap, vmin=-vmax, vmax=vmax,
                   interpolation='bilinear', aspect='equal')
    ax.contour(grid, grid, np.asarray(D).T, levels=[0.0], colors='0.35', linewidths=0.8, linestyles=':')
    return im


_SUBSCRIPT = str.maketrans('0123456789', '₀₁₂₃₄₅₆₇₈₉')


def _pair(d) -> tuple:
    """(driven joint, passive joint), 1-based, of a one-driven one-passive report: (1, 2) for the paper's."""
    return int(d.get('driven_joints', [1])[0]), int(d.get('passive_joints', [2])[0])


def _alpha(j: int) -> str:
    return f'α{str(j).translate(_SUBSCRIPT)}'


def _joint_axis(d, j: int) -> str:
    """Axis label of joint j (1-based): driven or passive as in the report (joint 1 driven unless its
    ``driven_joints`` says otherwise).
    """
    kind = 'driven' if j in d.get('driven_joints', [1]) else 'passive'
    return f'{_alpha(j)} ({kind} joint) [rad]'


def figure_ccf_gaits(d, path, dpi=DPI):
    m = d['ccf_map']
    g = np.asarray(m['_grid'])
    D = np.asarray(m['_ccf_x'])
    vmax = float(np.max(np.abs(D)))
    jl = d.get('joint_limit', None)
    fig = _figure(13.0, 6.2, dpi)
    axes = [fig.add_axes([0.06, 0.11, 0.36, 0.76]), fig.add_axes([0.50, 0.11, 0.36, 0.76])]
    cax = fig.add_axes([0.89, 0.11, 0.015, 0.76])
    fa = d['optima']['fully-actuated']
    for ax, objective, panel in zip(axes, ('speed', 'efficiency'), ('(a)', '(b)')):
        im = _ccf_background(ax, g, D, vmax)
        o = d['optima'][objective]
        label = f'{panel} {optimum_label(o, objective)}'
        a1, a2 = np.asarray(o['_alpha1']), np.asarray(o['_alpha2'])
        if jl:
            ax.plot([-jl, jl, jl, -jl, -jl], [-jl, -jl, jl, jl, -jl], color='0.4', lw=0.8, ls='--', zorder=2)
        ax.plot(np.append(fa['_alpha1'], fa['_alpha1'][0]), np.append(fa['_alpha2'], fa['_alpha2'][0]),
                color='k', lw=1.6, zorder=3)
        _arrow(ax, np.asarray(fa['_alpha1']), np.asarray(fa['_alpha2']), 'k')
        box = ax.get_position()
        rad_per_pt = (g[-1] - g[0]) / (box.width * fig.get_figwidth() * 72)
        _power_line(ax, a1, a2, o['_power_actuator'], data_per_point=rad_per_pt)
        span = max(np.ptp(a1), np.ptp(a2))
        if span >= 0.1 * (g[-1] - g[0]):
            pw = np.abs(np.asarray(o['_power_actuator']))
            _arrow(ax, a1, a2, 'darkred', j=int(np.argmin(np.abs(pw - np.quantile(pw, 0.35)))))
        ax.set_xlim(g[0], g[-1])
        ax.set_ylim(g[0], g[-1])
        ax.set_xlabel(_joint_axis(d, 1))
        ax.set_ylabel(_joint_axis(d, 2))
        if objective == 'speed':
            txt = (f"passive: T = {o['period']:.3g} s, speed {o['forward_speed']:.4g} L/s, "
                   f"P = {o['average_power']:.3g}\n"
                   f"fully actuated: g_x/s = {fa['displacement_per_path_length']:.4g}")
        else:
            txt = (f"passive: T = {o['period']:.3g} s, efficiency {o['efficiency']:.4g}, max|α| = "
                   f"{max(o['max_abs_alpha']):.3g} rad\n"
                   f"fully actuated: g_x/s = {fa['displacement_per_path_length']:.4g}")
        ax.set_title(f'{label}, {_name(d)} swimmer\n{txt}', fontsize=10)
        if span < 0.1 * (g[-1] - g[0]):
            # the passive optimum is tiny: zoomed inset around it
            ins = ax.inset_axes([0.02, 0.68, 0.34, 0.30])
            c1, c2 = 0.5 * (a1.max() + a1.min()), 0.5 * (a2.max() + a2.min())
            h = 0.65 * max(span, 1e-12)
            ins.set_facecolor(im.cmap(im.norm(float(np.interp(0, g, D[:, len(g) // 2])))))
            _power_line(ins, a1, a2, o['_power_actuator'], wmin=0.5, wmax=3.5)
            _arrow(ins, a1, a2, 'darkred')
            ins.set_xlim(c1 - h, c1 + h)
            ins.set_ylim(c2 - h, c2 + h)
            ins.set_aspect('equal')
            ins.set_xticks([])
            ins.set_yticks([])
            ins.text(0.5, 0.03, f'passive gait, zoom ×{(g[-1] - g[0]) / (2 * h):.0f}\n'
                     f'|α₁| ≤ {np.abs(a1).max():.2g}, |α₂| ≤ {np.abs(a2).max():.2g} rad',
                     transform=ins.transAxes, ha='center', va='bottom', fontsize=6.5)
    cb = fig.colorbar(im, cax=cax)
    cb.set_label(r'$D(-A)_x$, ' + d['frame'] + ' frame [body lengths / rad$^2$]')
    handles = [Line2D([], [], color=PASSIVE, lw=4,
                      label='passive gait (width ∝ |actuator power|, capped to the loop width)'),
               Line2D([], [], color='k', lw=1.6, label='fully actuated optimum (constant power)'),
               Line2D([], [], color='0.35', lw=0.8, ls=':', label='CCF = 0'),
               Line2D([], [], color='0.4', lw=0.8, ls='--', label='joint limit')]
    fig.legend(handles=handles, loc='lower center', ncol=4, fontsize=9, frameon=False, bbox_to_anchor=(0.47, 0.0))
    fig.suptitle(f'Constraint curvature and optimal gaits ({_sub(d)})', fontsize=12, y=0.995)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------- power over a cycle
def figure_power(d, path, dpi=DPI):
    fig = _figure(12.0, 7.4, dpi)
    gs = fig.add_gridspec(2, 2, height_ratios=[1.6, 1.0], hspace=0.42, wspace=0.42,
                          left=0.08, right=0.92, top=0.88, bottom=0.08)
    et = d.get('efficiency_table', {})
    fa_rows = {r['reference']: r['rows'][2] for r in et.get('rows', [])}
    for col, objective in enumerate(('speed', 'efficiency')):
        o = d['optima'][objective]
        label = f"({'ab'[col]}) {optimum_label(o, objective)}"
        tau = np.append(o['_tau'], 1.0)
        close = lambda v: np.append(v, v[0])  # noqa: E731
        ax = fig.add_subplot(gs[0, col])
        driven = o.get('_driven', [1])
        act = (r'passive, actuator $\dot\alpha_1\tau_1$' if driven == [1] else
               'passive, actuators ' + ' + '.join(rf'$\dot\alpha_{j}\tau_{j}$' for j in driven))
        ax.plot(tau, close(o['_power_actuator']), color=PASSIVE, lw=2, label=act)
        ax.plot(tau, close(o['_power_dissipated']), color=PASSIVE, lw=1.2, ls='--',
                label=r'passive, dissipated $\dot r^T M \dot r$')
        ax.axhline(o['average_power'], color=PASSIVE, lw=0.8, ls=':', label=f"passive, mean {o['average_power']:.3g}")
        fa = fa_rows.get(f'passive {objective} optimum')
        peak = max(np.max(np.abs(o['_power_actuator'])), np.max(np.abs(o['_power_dissipated'])))
        if fa is not None and fa['average_power'] >= 0.05 * peak:
            ax.axhline(fa['average_power'], color='k', lw=1.6,
                       label=f"fully actuated, same speed: {fa['average_power']:.3g}")
        elif fa is not None:     # would be flat at zero on the passive scale: own (right) axis
            axr = ax.twinx()
            axr.axhline(fa['average_power'], color='k', lw=1.6)
            axr.set_ylim(0, 2.2 * fa['average_power'])
            axr.set_ylabel('fully actuated power (right axis)', fontsize=8)
            axr.ticklabel_format(axis='y', style='sci', scilimits=(-3, 3))
            ax.plot([], [], color='k', lw=1.6,
                    label=f"fully actuated, same speed: {fa['average_power']:.3g} (right axis)")
        ax.axhline(0, color='0.6', lw=0.6)
        ax.set_xlim(0, 1)
        ax.set_xlabel('phase t / T')
        ax.set_ylabel('power [energy units / s]')
        ax.set_title(f"{label}\nT = {o['period']:.3g} s, speed {o['forward_speed']:.3g} L/s", fontsize=10)
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.55 * (hi - lo))
        ax.legend(fontsize=8, loc='upper center', ncol=2)
        ax.ticklabel_format(axis='y', style='sci', scilimits=(-3, 3))
        ax2 = fig.add_subplot(gs[1, col])
        joints = sorted(int(k[len('_alpha'):]) for k in o if k.startswith('_alpha'))
        if joints == [1, 2] and driven == [1]:
            ax2.plot(tau, close(o['_alpha1']), color='k', lw=1.5, label=r'$\alpha_1$ (driven)')
            ax2.plot(tau, close(o['_alpha2']), color=PASSIVE, lw=1.5, ls='--', label=r'$\alpha_2$ (passive response)')
        else:
            styles = iter(('-', '--', '-.', ':') * len(joints))
            for j in joints:
                what = 'driven' if j in driven else 'passive'
                ax2.plot(tau, close(o[f'_alpha{j}']), color='k' if j in driven else PASSIVE, lw=1.5, ls=next(styles),
                         label=rf'$\alpha_{j}$ ({what})')
        ax2.set_xlim(0, 1)
        ax2.set_xlabel('phase t / T')
        ax2.set_ylabel('joint angle [rad]')
        lo, hi = ax2.get_ylim()
        ax2.set_ylim(lo, hi + 0.3 * (hi - lo))
        ax2.legend(fontsize=8, loc='upper right', ncol=2)
        ax2.ticklabel_format(axis='y', style='sci', scilimits=(-2, 3))
    fig.suptitle(f'Power over one cycle, {_name(d)} swimmer ({_sub(d)})', fontsize=12)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------- Bode
def _figure_bode_pairs(d, path, dpi=DPI):
    """Bode plot of every (driven, passive) pair of a chain's transfer matrix (no insets)."""
    b = d['bode']
    w = np.asarray(b['_omega'])
    fig = _figure(10.0, 7.0, dpi)
    axm, axp = fig.subplots(2, 1, sharex=True)
    colors = ('k', PASSIVE, 'tab:blue', 'tab:green', 'tab:purple', 'tab:orange')
    for (label, c), color in zip(b['_pairs'].items(), colors * len(b['_pairs'])):
        axm.semilogx(w, c['magnitude_db'], color=color, lw=1.6, label=f"{label.replace('->', ' → ')}")
        axp.semilogx(w, c['phase_deg'], color=color, lw=1.6)
    for i, wc in enumerate(b['corner_frequencies_rad_s']):
        for ax in (axm, axp):
            ax.axvline(wc, color='tab:blue', lw=0.9, ls=':', label=f'relaxation rate {wc:.3g} rad/s'
                       if (ax is axm) else None)
    w_opt = 2 * np.pi / d['optima']['speed']['period']
    for ax in (axm, axp):
        ax.axvline(w_opt, color=PASSIVE, lw=1.0, ls='-.',
                   label=f'speed-optimal drive, 2π/T = {w_opt:.3g} rad/s' if ax is axm else None)
        ax.grid(True, which='both', lw=0.3, alpha=0.6)
    axm.set_ylabel('|H(iω)| [dB]')
    axp.set_ylabel('phase of H(iω) [deg]')
    axp.set_xlabel('drive angular frequency ω [rad/s]')
    axm.legend(fontsize=8, loc='lower right')
    fig.suptitle(f'Transfer matrix H(s) = -(K + s M_pp)⁻¹ s M_pa, pair by pair, {_name(d)} swimmer', fontsize=11)
    return _save(fig, path, dpi)


def figure_bode(d, path, dpi=DPI):
    b = d['bode']
    if 'pairs' in b:
        return _figure_bode_pairs(d, path, dpi)
    w = np.asarray(b['_omega'])
    wc = b['corner_frequency_rad_s']
    insets = b['insets']           # '_alpha1' the driven joint's sine, '_alpha2' the passive response
    jd, jp = _pair(d)
    fig = _figure(10.0, 8.6, dpi)
    n = len(insets)
    gs = fig.add_gridspec(3, n, height_ratios=[1.05, 1.5, 1.5], hspace=0.45, wspace=0.35,
                          left=0.1, right=0.97, top=0.9, bottom=0.07)
    axm = fig.add_subplot(gs[1, :])
    axp = fig.add_subplot(gs[2, :], sharex=axm)
    axm.semilogx(w, b['_magnitude_db'], color='k', lw=1.8)
    axp.semilogx(w, b['_phase_deg'], color='k', lw=1.8)
    axm.axhline(b['high_frequency_gain_db'], color='0.5', lw=0.8, ls='--',
                label=f"high-frequency gain 1/|C_eq| = {b['high_frequency_gain']:.3g} "
                      f"({b['high_frequency_gain_db']:.2f} dB)")
    spd = d['optima']['speed']
    w_opt = 2 * np.pi / spd['period']
    for ax in (axm, axp):
        ax.axvline(wc, color='tab:blue', lw=1.2, label=f'corner frequency ω_c = k/M{jp}{jp}(0) = {wc:.3g} rad/s')
        ax.axvline(w_opt, color=PASSIVE, lw=1.0, ls='-.',
                   label=f'speed-optimal drive, fundamental 2π/T = {w_opt:.3g} rad/s')
        ax.grid(True, which='both', lw=0.3, alpha=0.6)
    letters = 'ABCDEFGH'
    for i, ins in enumerate(insets):
        for ax, key in ((axm, 'gain_db'), (axp, 'phase_deg')):
            ax.plot([ins['omega']], [ins[key]], 'o', color='tab:green', ms=5, zorder=5)
            ax.annotate(letters[i], (ins['omega'], ins[key]), textcoords='offset points', xytext=(4, 5), fontsize=9,
                        color='tab:green')
        a = fig.add_subplot(gs[0, i])
        a1, a2 = np.append(ins['_alpha1'], ins['_alpha1'][0]), np.append(ins['_alpha2'], ins['_alpha2'][0])
        a.plot(a1, a2, color='tab:green', lw=1.5)
        _arrow(a, np.asarray(ins['_alpha1']), np.asarray(ins['_alpha2']), 'tab:green')
        a.set_xlim(-1.15, 1.15)
        a.set_ylim(-1.15, 1.15)
        a.set_aspect('equal')
        a.tick_params(labelsize=6)
        a.set_xlabel(f'{_alpha(jd)} (driven)', fontsize=7, labelpad=1)
        if i == 0:
            a.set_ylabel(f'{_alpha(jp)} (passive) [rad]', fontsize=7, labelpad=1)
        a.set_title(f"{letters[i]}: ω = {ins['omega_over_corner']:g} ω_c\n"
                    f"{ins['gain_db']:.1f} dB, {ins['phase_deg']:.0f}°",
                    fontsize=8)
    lo, hi = axm.get_ylim()
    axm.set_ylim(lo, hi + 0.08 * (hi - lo))
    axm.set_ylabel('|H(iω)| [dB]')
    axp.set_ylabel('phase of H(iω) [deg]')
    axp.set_xlabel('drive angular frequency ω [rad/s]')
    axm.legend(fontsize=8, loc='lower right')
    axm.set_title('H(s) = s / (C_eq s + K_eq):  '
                  f"K_eq = {b['K_eq']:.4g}, C_eq = {b['C_eq']:.4g}", fontsize=10)
    fig.suptitle(f'Passive-joint transfer function, {_name(d)} swimmer (k = {d["stiffness"]:g});\n'
                 f'insets: steady-state gait (linear model) for {_alpha(jd)} = sin ωt', fontsize=11)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------- limit cycles
def _figure_limit_cycles_chain(d, path, dpi=DPI):
    """Every passive joint's exact limit cycle (solid) and linear prediction (dashed) over one period."""
    lc = d['limit_cycles']
    facs = lc['frequency_factors']
    fig = _figure(6.2 * len(facs) + 0.4, 4.9, dpi)
    axes = [fig.add_subplot(1, len(facs), i + 1) for i in range(len(facs))]
    colors = (PASSIVE, 'tab:blue', 'tab:green', 'tab:purple', 'tab:orange')
    for ax, fac in zip(axes, facs):
        cases = [c for c in lc['cases'] if c['omega_over_corner'] == fac]
        for case in cases:
            exact, lin = np.asarray(case['_lc_passive']), np.asarray(case['_linear_passive'])
            tau = np.arange(len(exact) + 1) / len(exact)
            for i, (j, color) in enumerate(zip(case['passive_joints'], colors * len(case['passive_joints']))):
                ax.plot(tau, np.append(exact[:, i], exact[0, i]), color=color, lw=1.4,
                        label=f'α{j} exact' if case is cases[0] else None)
                ax.plot(tau, np.append(lin[:, i], lin[0, i]), color=color, lw=1.0, ls='--',
                        label=f'α{j} linear' if case is cases[0] else None)
        ax.set_xlim(0, 1)
        ax.set_xlabel('phase t / T')
        ax.set_ylabel('passive joint angle [rad]')
        ax.set_title(f"ω = {fac:g} ω_c (T = {cases[0]['period']:.3g} s)", fontsize=10)
        ax.grid(True, lw=0.3, alpha=0.6)
        ax.legend(fontsize=8, loc='upper right', ncol=2)
    fig.suptitle(f"Limit cycles for {lc['drive']}, A = {', '.join(f'{a:g}' for a in lc['amplitudes'])} rad, "
                 f'{_name(d)} swimmer', fontsize=11)
    fig.subplots_adjust(left=0.07, right=0.98, top=0.86, bottom=0.12, wspace=0.22)
    return _save(fig, path, dpi)


def figure_limit_cycles(d, path, dpi=DPI):
    lc = d['limit_cycles']
    if 'drive' in lc:
        return _figure_limit_cycles_chain(d, path, dpi)
    facs = lc['frequency_factors']     # every case's '_alpha1' / '_alpha2': [driven, passive] joint
    jd, jp = _pair(d)
    fig = _figure(6.2 * len(facs) + 0.4, 4.9, dpi)
    axes = [fig.add_subplot(1, len(facs), i + 1) for i in range(len(facs))]
    for ax, fac in zip(axes, facs):
        for case in (c for c in lc['cases'] if c['omega_over_corner'] == fac):
            a1, a2 = np.asarray(case['_alpha1']), np.asarray(case['_alpha2'])
            ax.plot(a1, a2, color='k', lw=0.6)
            ax.plot([a1[0]], [a2[0]], 'k.', ms=5)
            lin = np.asarray(case['_linear_alpha2'])
            la1 = np.asarray(case['_lc_alpha1'])
            ax.plot(np.append(la1, la1[0]), np.append(lin, lin[0]), color=PASSIVE, lw=1.6, ls='--')
            j = int(np.argmax(la1))
            ax.annotate(f"{case['amplitude']:g} rad", (la1[j], lin[j]), textcoords='offset points', xytext=(4, -2),
                        fontsize=8)
        T = lc['cases'][[c['omega_over_corner'] for c in lc['cases']].index(fac)]['period']
        amax = max(lc['amplitudes'])
        ax.plot([-1.1 * amax, 1.35 * amax], [0, 0], alpha=0)   # room for the amplitude labels
        ax.set_aspect('equal', adjustable='datalim')
        ax.set_xlabel(_joint_axis(d, jd))
        ax.set_ylabel(_joint_axis(d, jp))
        ax.set_title(f'ω = {fac:g} ω_c (T = {T:.3g} s)', fontsize=10)
        ax.grid(True, lw=0.3, alpha=0.6)
    handles = [Line2D([], [], color='k', lw=0.6,
                      label=f"exact passive dynamics from {_alpha(jp)}(0) = 0 ({lc['cycles']} cycles)"),
               Line2D([], [], color='k', marker='.', ls='', label='start'),
               Line2D([], [], color=PASSIVE, lw=1.6, ls='--', label='frequency-domain (constant-M) prediction')]
    fig.legend(handles=handles, loc='lower center', ncol=3, fontsize=9, frameon=False)
    fig.suptitle(f'Limit cycles for {_alpha(jd)} = A sin ωt, A = {", ".join(f"{a:g}" for a in lc["amplitudes"])} rad, '
                 f'{_name(d)} swimmer', fontsize=11)
    fig.subplots_adjust(left=0.07, right=0.98, top=0.86, bottom=0.2, wspace=0.22)
    return _save(fig, path, dpi)


# --------------------------------------------------------------------------- fig 12
def _pred_plot(ax, x, s, key, exact_label='exact (simulation)', grey=False, log=True):
    x = np.asarray(x, float)
    plot = ax.semilogx if log else ax.plot
    plot(x, s[f'{key}_exact'], color=PASSIVE, lw=2, label=exact_label)
    if 'predictions_not_applicable' in s:       # more than three links: no CCF predictions
        _honest_ylim(ax, [s[f'{key}_exact']])
        return
    plot(x, s[f'{key}_ccf_integral'], 'o', color=PASSIVE, mfc='none', ms=5, mew=1.2,
         label='CCF integral (enclosed area)')
    if f'{key}_ccf_integral_min_perturbation' in s:
        plot(x, s[f'{key}_ccf_integral_min_perturbation'], 's', color='tab:blue', mfc='none', ms=4, mew=1.0,
             label='CCF integral, min-perturbation frame')
    plot(x, s[f'{key}_constant_ccf'], color='0.55' if grey else 'k', lw=1.4, ls='-',
         label='constant CCF (link frame, D(0) × area)')
    _honest_ylim(ax, [s[f'{key}_exact']])


def _honest_ylim(ax, series, min_span=0.1):
    """Keep a y-range of at least min_span x the largest |value|, so a tiny change is not blown up."""
    v = np.concatenate([np.asarray(a, float).ravel() for a in series])
    v = v[np.isfinite(v)]
    if v.size == 0:
        return
    lo, hi = ax.get_ylim()
    top = np.max(np.abs(v))
    if top > 0 and hi - lo < min_span * top:
        mid = 0.5 * (v.max() + v.min())
        ax.set_ylim(mid - 0.5 * min_span * top, mid + 0.5 * min_span * top)


def figure_fig12(d, path, dpi=DPI):
    fs = d['frequency_sweeps']
    ss = d['scale_sweeps']
    fc = d['bode']['corner_frequency_hz'] if 'bode' in d else None
    fig = _figure(15.5, 9.2, dpi)
    axes = fig.subplots(2, 3)
    unit_v = 'forward speed [body lengths / s]'
    unit_e = 'efficiency |g_x| / E [body lengths / energy]'

    def marks(ax, f_ref, label):
        ax.axvline(f_ref, color='tab:green', lw=0.9, ls='-.', label=label)
        if fc:
            ax.axvline(fc, color='tab:blue', lw=0.8, ls=':', label=f'corner frequency {fc:.3g} Hz')

    ax = axes[0, 0]
    s = fs['optimal_speed_drive']
    _pred_plot(ax, s['frequency'], s, 'speed')
    marks(ax, s['reference_frequency'], f"optimal frequency {s['reference_frequency']:.3g} Hz")
    ax.set_title('(a) speed-optimal drive shape, frequency varied', fontsize=10)
    ax.set_xlabel('drive frequency f = 1/T [Hz]')
    ax.set_ylabel(unit_v)
    ax = axes[0, 1]
    s = fs['unit_sinusoid']
    _pred_plot(ax, s['frequency'], s, 'speed', grey=True)
    if fc:
        ax.axvline(fc, color='tab:blue', lw=0.8, ls=':', label=f'corner frequency {fc:.3g} Hz')
    driven = d.get('driven_joints', [1])
    ax.set_title('(b) unit sinusoid α₁ = sin(2πt/T), frequency varied' if driven == [1] else
                 f"(b) sin(2πt/T) on joint{'s' if len(driven) > 1 else ''} {', '.join(map(str, driven))}, "
                 'frequency varied', fontsize=10)
    ax.set_xlabel('drive frequency f = 1/T [Hz]')
    ax.set_ylabel(unit_v)
    ax = axes[0, 2]
    s = fs['optimal_efficiency_drive']
    _pred_plot(ax, s['frequency'], s, 'efficiency')
    marks(ax, s['reference_frequency'], f"optimizer's frequency {s['reference_frequency']:.3g} Hz")
    ax.set_title('(c) efficiency-optimal drive shape, frequency varied', fontsize=10)
    ax.set_xlabel('drive frequency f = 1/T [Hz]')
    ax.set_ylabel(unit_e)
    ax = axes[1, 0]
    s = ss['optimal_speed_drive']
    _pred_plot(ax, s['scale'], s, 'speed', log=False)
    ax.axvline(1.0, color='tab:green', lw=0.9, ls='-.', label='optimum (scale 1)')
    ax.set_title(f"(d) speed-optimal drive scaled (T = {s['period_fixed']:.3g} s)", fontsize=10)
    ax.set_xlabel('drive scale factor')
    ax.set_ylabel(unit_v)
    ax = axes[1, 1]
    s = ss['optimal_efficiency_drive']
    _pred_plot(ax, s['scale'], s, 'efficiency', log=False)
    ax.axvline(1.0, color='tab:green', lw=0.9, ls='-.', label='optimum (scale 1)')
    ax.set_title(f"(e) efficiency-optimal drive scaled (T = {s['period_fixed']:.3g} s)", fontsize=10)
    e = np.asarray(s['efficiency_exact'], float)
    if np.all(np.isfinite(e)) and np.ptp(e) < 1e-4 * np.max(np.abs(e)):
        ax.text(0.5, 0.5, f'exact efficiency varies by only {np.ptp(e) / np.max(np.abs(e)):.1e} (relative):\n'
                'the optimal gait is small, all predictions agree', transform=ax.transAxes, ha='center',
                fontsize=8, bbox=dict(fc='white', ec='0.7'))
    ax.set_xlabel('drive scale factor')
    ax.set_ylabel(unit_e)
    ax = axes[1, 2]
    predicted = all('predictions_not_applicable' not in ss[name] for name in ss)
    if not predicted:
        ax.text(0.5, 0.5, f"no CCF predictions for this swimmer:\nthey need a 2-D shape space (three links);\n"
                f"it has {len(d['link_lengths']) - 1} joints", transform=ax.transAxes, ha='center', va='center',
                fontsize=9, bbox=dict(fc='white', ec='0.7'))
        ax.set_xticks([])
        ax.set_yticks([])
    for name, sty, lab in (('optimal_speed_drive', '-', 'speed-opt. drive'),
                           ('optimal_efficiency_drive', '--', 'eff.-opt. drive')):
        s = ss[name]
        if not predicted:
            break
        x = np.asarray(s['scale'])
        ei = np.maximum(np.abs(np.asarray(s['relative_error_ccf_integral'], float)) * 100, 1e-9)
        ec = np.maximum(np.abs(np.asarray(s['relative_error_constant_ccf'], float)) * 100, 1e-9)
        ax.semilogy(x, ei, 'o' + sty, color=PASSIVE, mfc='none', lw=1.0, label=f'CCF integral, {lab}')
        ax.semilogy(x, ec, sty, color='k', lw=1.4, label=f'constant CCF, {lab}')
        if 'relative_error_ccf_integral_min_perturbation' in s:
            em = np.abs(np.asarray(s['relative_error_ccf_integral_min_perturbation'], float)) * 100
            ax.semilogy(x, np.maximum(em, 1e-9), 's' + sty, color='tab:blue', mfc='none', ms=4, lw=0.9,
                        label=f'CCF integral (min-pert.), {lab}')
    ax.set_title('(f) prediction error of the displacement per cycle', fontsize=10)
    ax.set_xlabel('drive scale factor')
    ax.set_ylabel('|prediction / exact − 1| [%]')
    for a in axes.ravel():
        a.grid(True, which='both', lw=0.3, alpha=0.6)
        if a is axes[1, 2]:     # below the axes: no tick or curve covered
            if predicted:
                a.legend(fontsize=6.5, loc='upper center', bbox_to_anchor=(0.5, -0.14), ncol=2, frameon=False)
        else:
            a.legend(fontsize=7, loc='best')
        if a is not axes[1, 2]:
            a.ticklabel_format(axis='y', style='sci', scilimits=(-3, 3))
    title = ('Exact simulation vs CCF predictions (cf. paper Fig. 12)' if predicted else
             'Exact simulation, drive frequency and scale varied (no CCF predictions beyond three links)')
    fig.suptitle(f'{title}, {_name(d)} swimmer ({_sub(d)})', fontsize=12)
    fig.subplots_adjust(left=0.06, right=0.99, top=0.91, bottom=0.15, wspace=0.28, hspace=0.38)
    return _save(fig, path, dpi)


FIGURES = (('ccf_gaits', figure_ccf_gaits, 'maps'),
           ('power', figure_power, 'tables'),
           ('bode', figure_bode, 'frequency'),
           ('limit_cycles', figure_limit_cycles, 'frequency'),
           ('fig12', figure_fig12, 'sweeps'),
           ('stiffness_frequency', lambda d, path, dpi=DPI: figure_stiffness_frequency(
               {d['swimmer']: d['stiffness_frequency']}, path, dpi), 'sweeps'))


def write_figures(result: dict, out_dir: str, progress=None, dpi=DPI) -> list:
    """All figures for every swimmer in `result` (from comparisons.run_study); returns the paths."""
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    jl = result.get('options', {}).get('joint_limit')
    for kind, d in result['swimmers'].items():
        d = dict(d, joint_limit=jl)
        for stem, fn, needs in FIGURES:
            needed = {'maps': 'ccf_map', 'tables': 'optima', 'frequency': 'bode', 'sweeps': 'frequency_sweeps'}[needs]
            if needed not in d:
                continue
            path = os.path.join(out_dir, f'{stem}_{file_label(kind)}.png')
            if progress is not None:
                progress(f'writing {path}')
            paths.append(fn(d, path, dpi))
    return paths


def figure_stiffness_frequency(results, path, dpi=DPI):
    """Optimal drive frequency against stiffness, one line per swimmer (results: {kind: stiffness_frequency()})."""
    fig = _figure(6.4, 4.6, dpi)
    ax = fig.subplots()
    for (kind, r), color in zip(results.items(), (PASSIVE, 'tab:blue')):
        k = np.array([row['stiffness'] for row in r['rows']])
        f = np.array([row['optimal_frequency'] for row in r['rows']])
        kk = np.linspace(0, 1.05 * k.max(), 50)
        ax.plot(kk, r['slope_frequency_per_stiffness'] * kk, color=color, lw=1.0,
                label=f"{NAMES.get(kind, kind)}: f* = {r['slope_frequency_per_stiffness']:.4g} k")
        ax.plot(k, f, 'o', color=color, mfc='none', ms=7, label=f'{NAMES.get(kind, kind)}: optimum per k')
    ax.set_xlim(0, None)
    ax.set_ylim(0, None)
    ax.set_xlabel('passive joint stiffness k')
    ax.set_ylabel('speed-optimal drive frequency 1/T* [Hz]')
    ax.set_title('Stiffness-frequency relation (drive shape fixed, period optimised)', fontsize=10)
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=8)
    return _save(fig, path, dpi)
