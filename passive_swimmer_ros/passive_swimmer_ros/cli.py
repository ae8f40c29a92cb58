"""`passive-swimmer`: offline command-line interface (no DDS).

Thin adapter over the physics core, the optimizer, the analysis and the bag tools.  Output is
human-readable by default and JSON with --json.  Every flag's type, range, choices and default
come from :mod:`passive_swimmer_ros.parameters`; exit codes and error lines follow
:mod:`passive_swimmer_ros.cli_contract` (2 bad input, 1 failure, one line on stderr).
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from . import parameters as P
from .cli_contract import EXIT_FAILURE, Failure, Parser, UsageError, add_command, image_path, print_json, run
from .cli_contract import save_figure, time_limit


def _fmt(v):
    if isinstance(v, (list, tuple, np.ndarray)):
        return '[' + ', '.join(_fmt(x) for x in v) + ']'
    if isinstance(v, (float, np.floating)):
        return f'{v:.6g}'
    return str(v)


def print_table(d: dict, keys=None):
    keys = [k for k in (keys or list(d)) if k in d]
    width = max(len(k) for k in keys)
    for k in keys:
        print(f'{k:<{width}}  {_fmt(d[k])}')


# ---------------------------------------------------------------------------------- flags
def add_swimmer_args(p, frame=None):
    """The swimmer model flags (MODEL_PARAMS) and --frame (OPTIMIZER_PARAMS), from the table."""
    for spec in P.MODEL_PARAMS:
        P.add_argument(p, spec)
    frame_spec = P.find(P.OPTIMIZER_PARAMS, 'frame')
    P.add_argument(p, frame_spec, default=frame or frame_spec.default)


def add_cli_arg(p, command: str, name: str, **overrides):
    return P.add_argument(p, P.cli_param(command, name), **overrides)


def add_drive_arg(p, command: str, name: str, **overrides):
    """A drive's Fourier coefficients: strict list, odd count, peak |angle| <= MAX_JOINT_ANGLE (parse time)."""
    spec = P.cli_param(command, name)
    action = P.add_argument(p, spec, **overrides)
    parse = action.type

    def drive(text):
        values = parse(text)
        reason = P.drive_error(values, name)
        if reason:
            raise argparse.ArgumentTypeError(reason)
        return np.array(values, float)
    drive.__name__ = name
    action.type = drive
    return action


def _number(text):
    try:
        return P.number(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'must be a number (got {text!r})') from None


def swimmer_from_args(args):
    from .physics import make_swimmer
    return make_swimmer(args.swimmer, args.link_lengths, args.drag_ratio, args.drag_coefficient, args.stiffness)


def _check_frame_domain(args, peaks):
    """The min-perturbation frame exists on |alpha| <= MIN_PERTURBATION_EXTENT only (refused before any work)."""
    from .physics.frames import MIN_PERTURBATION_EXTENT
    if args.frame != 'min-perturbation':
        return
    for flag, peak in peaks:
        if peak > MIN_PERTURBATION_EXTENT:
            raise UsageError(f'{args.prog}: error: {flag} reaches {peak:.4g} rad, but the min-perturbation frame is '
                             f'built on |alpha| <= {MIN_PERTURBATION_EXTENT:g} rad (choose another --frame)')


def _finite(d: dict, keys, what: str):
    for k in keys:
        if k in d and not np.all(np.isfinite(np.asarray(d[k], float))):
            raise Failure(f'{what} gave a non-finite {k}')


# ---------------------------------------------------------------------------------- commands
def cmd_model(args):
    from .physics.ccf import ccf
    from .physics.frames import make_frame
    shape, reason = P.cli_param('model', 'shape').check(args.shape)
    if reason:
        raise UsageError(f'{args.prog}: error: argument --shape: {reason}')
    _check_frame_domain(args, [('--shape', max(abs(a) for a in shape))])
    sw = swimmer_from_args(args)
    r = np.array(shape, float)
    frame = make_frame(sw, args.frame)
    out = {'swimmer': sw.kind, 'frame': frame.name, 'shape': r.tolist(),
           'local_connection': frame.connection(r).tolist(), 'metric': sw.metric(r).tolist(),
           'ccf': ccf(sw, r, frame).tolist()}
    _finite(out, ('local_connection', 'metric', 'ccf'), 'the model')
    if args.json:
        print_json(out)
    else:
        print(f'{sw.kind} swimmer at alpha = ({r[0]:g}, {r[1]:g}) rad, frame {frame.name}')
        print('local connection A (xi = -A r_dot; rows x, y, theta):')
        print(np.array2string(np.array(out['local_connection']), precision=6))
        print('power metric M:')
        print(np.array2string(np.array(out['metric']), precision=6))
        print('constraint curvature D(-A) (x, y, theta):', _fmt(out['ccf']))
    return 0


def _evaluate(sw, args, **kw):
    from .physics import evaluate_gait
    with time_limit(args.time_limit, 'the gait evaluation'):
        return evaluate_gait(sw, args.alpha1, args.period, args.alpha2, frame=args.frame, **kw)


def cmd_evaluate(args):
    if args.alpha2 is not None and args.linear:
        raise UsageError(f'{args.prog}: error: --linear applies to the passive swimmer (use --stiffness, '
                         'not --alpha2)')
    _check_frame_domain(args, [(f'--{n}', P.drive_peak(getattr(args, n))) for n in ('alpha1', 'alpha2')
                               if getattr(args, n) is not None])
    sw = swimmer_from_args(args)
    ev = _evaluate(sw, args, waypoints=args.waypoints, linear=args.linear)
    d = ev.to_dict()
    _finite(d, ('displacement', 'energy', 'max_abs_alpha', 'alpha2_coefficients'), 'the evaluation')
    if args.json:
        print_json(d)
    else:
        kind = 'passive (' + d['alpha2_model'] + ' limit cycle)' if ev.passive else 'fully actuated'
        print(f'{sw.kind} swimmer, {kind}, period {ev.period:g} s, frame {ev.frame}')
        print_table(d, ['displacement', 'speed', 'energy', 'average_power', 'efficiency', 'path_length',
                        'lighthill_efficiency', 'max_abs_alpha', 'max_abs_torque', 'alpha2_coefficients'])
    return 0


def cmd_bode(args):
    from .physics.passive import TransferFunction
    if not args.wmin < args.wmax:
        raise UsageError(f'{args.prog}: error: --wmin must be below --wmax (got {args.wmin:g} and {args.wmax:g})')
    sw = swimmer_from_args(args)
    tf = TransferFunction.of(sw)
    w = np.logspace(np.log10(args.wmin), np.log10(args.wmax), args.points)
    mag, ph, _ = tf.bode(w)
    out = {'swimmer': sw.kind, 'stiffness': sw.stiffness, 'K_eq': tf.K_eq, 'C_eq': tf.C_eq,
           'corner_frequency': tf.corner_frequency, 'omega': w.tolist(), 'magnitude_db': mag.tolist(),
           'phase_deg': ph.tolist()}
    _finite(out, ('K_eq', 'C_eq', 'omega', 'magnitude_db', 'phase_deg'), 'the transfer function')
    if args.png:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
        a.semilogx(w, mag)
        a.set_ylabel('|H| [dB]')
        a.axvline(tf.corner_frequency, color='grey', ls='--', label=f'corner {tf.corner_frequency:.3g} rad/s')
        a.legend()
        b.semilogx(w, ph)
        b.axvline(tf.corner_frequency, color='grey', ls='--')
        b.set_ylabel('phase [deg]')
        b.set_xlabel('drive frequency ω [rad/s]')
        a.set_title(f'{sw.kind}: passive joint H(s) = s/(C_eq s + K_eq), k = {sw.stiffness:g}', fontsize=10)
        out['png'] = save_figure(fig, args.png)
    if args.json:
        print_json(out)
    else:
        print(f'{sw.kind}: K_eq = {tf.K_eq:.6g}, C_eq = {tf.C_eq:.6g}, '
              f'corner frequency {tf.corner_frequency:.6g} rad/s')
        for i in np.linspace(0, args.points - 1, min(args.points, 9)).astype(int):
            print(f'  omega {w[i]:10.4g} rad/s   |H| {mag[i]:8.3f} dB   phase {ph[i]:8.2f} deg')
        if args.png:
            print(f'wrote {args.png}')
    return 0


def cmd_ccf(args):
    from .physics.ccf import ccf, ccf_grid
    if args.alpha1 is None and (args.period is not None or args.alpha2 is not None):
        raise UsageError(f'{args.prog}: error: --period and --alpha2 describe the --alpha1 overlay '
                         '(give --alpha1 too)')
    if args.alpha1 is not None and args.period is None:
        raise UsageError(f'{args.prog}: error: the --alpha1 overlay needs its --period')
    _check_frame_domain(args, [('--extent', args.extent)] + [
        (f'--{n}', P.drive_peak(getattr(args, n))) for n in ('alpha1', 'alpha2') if getattr(args, n) is not None])
    sw = swimmer_from_args(args)
    g, D = ccf_grid(sw, args.extent, args.points, args.frame)
    comp = {'x': 0, 'y': 1, 'theta': 2}[args.component]
    gait = _evaluate(sw, args) if args.alpha1 is not None else None
    if not np.all(np.isfinite(D[..., comp])):
        raise Failure('the constraint curvature is not finite on the grid')
    out = {'swimmer': sw.kind, 'frame': args.frame, 'component': args.component, 'extent': args.extent,
           'points': args.points, 'min': float(D[..., comp].min()), 'max': float(D[..., comp].max()),
           'centre': float(ccf(sw, np.zeros(2), args.frame)[comp])}
    if args.png:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        from matplotlib.colors import TwoSlopeNorm
        Z = D[..., comp].T
        lim = float(np.abs(Z).max()) or 1.0
        fig, ax = plt.subplots(figsize=(5.6, 4.8))
        im = ax.pcolormesh(g, g, Z, cmap='RdBu_r', norm=TwoSlopeNorm(0, -lim, lim), shading='auto')
        fig.colorbar(im, ax=ax, label=f'D(-A)_{args.component} [per rad²]')
        if gait is not None:
            loop = np.vstack([gait.r, gait.r[:1]])
            ax.plot(loop[:, 0], loop[:, 1], 'k-', lw=2, label='gait')
            ax.plot(*gait.r[0], 'ko')
            ax.legend(loc='upper right')
        ax.set_xlabel('α1 [rad] (driven)')
        ax.set_ylabel('α2 [rad] (passive)')
        ax.set_aspect('equal')
        ax.set_title(f'{sw.kind}: constraint curvature D(-A)_{args.component}, {args.frame} frame', fontsize=10)
        out['png'] = save_figure(fig, args.png)
    if args.json:
        print_json(out)
    else:
        print_table(out)
    return 0


def cmd_optimize(args):
    from .optimize import optimize_gait
    power_given = args.power is not None
    if power_given and args.objective != 'fully-actuated':
        raise UsageError(f'{args.prog}: error: --power applies to --objective fully-actuated '
                         '(a passive gait has its own power)')
    sw = swimmer_from_args(args)

    def progress(it, value, label):
        print(f'[{label}] iteration {it}: objective {value:.6g}', file=sys.stderr, flush=True)

    extra = {'power': args.power} if power_given else {}
    res = optimize_gait(sw, args.objective, fourier_order=args.fourier_order, joint_limit=args.joint_limit,
                        frame=args.frame, waypoints=args.waypoints, max_iterations=args.max_iterations,
                        progress=None if args.quiet else progress, **extra)
    d = res.to_dict()
    if args.json:
        print_json(d)
    else:
        print(res.message)
        if res.success:
            print_table(d, ['alpha1_coefficients', 'alpha2_coefficients', 'period', 'displacement', 'speed',
                            'energy', 'average_power', 'efficiency', 'path_length', 'lighthill_efficiency',
                            'max_abs_alpha', 'max_abs_torque', 'iterations', 'evaluations', 'wall_time',
                            'displacement_per_path_length', 'g_x', 's', 'power', 'speed_at_power',
                            'stopping_criterion'])
    if not res.success:
        print(f'{args.prog}: error: no optimum: {" ".join(str(res.message).split())}', file=sys.stderr)
        return EXIT_FAILURE
    return 0


# ---------------------------------------------------------------------------------- parser
BOUNDS_EPILOG = (f'Bounds: a drive may not bend a joint beyond {P.MAX_JOINT_ANGLE:.4g} rad (pi: a larger angle '
                 f'folds one link through its neighbour); periods {P.PERIOD_RANGE[0]:g}..{P.PERIOD_RANGE[1]:g} s; at '
                 f'most {P.MAX_WAYPOINTS} waypoints, {P.MAX_FOURIER_ORDER} harmonics. Exit codes: 0 success, '
                 '2 bad input, 1 computation or I/O failure (one line on stderr).')


def build_parser():
    p = Parser(prog='passive-swimmer', description='Optimal gaits of viscous three-link swimmers with a '
               'passive elastic joint (offline tools; no DDS).', epilog=BOUNDS_EPILOG)
    sub = p.add_subparsers(dest='command', parser_class=Parser)

    m = add_command(sub, 'model', cmd_model, help='local connection, metric and CCF at one shape')
    add_swimmer_args(m, frame='middle')   # the raw connection's frame (SPEC 1) unless asked
    m.add_argument('--shape', nargs=2, required=True, metavar=('A1', 'A2'), type=_number,
                   help=P.cli_param('model', 'shape').help())
    m.add_argument('--json', action='store_true', help='machine-readable output')

    e = add_command(sub, 'evaluate', cmd_evaluate, help='evaluate one gait (passive with --stiffness, or --alpha2)',
                    epilog=BOUNDS_EPILOG)
    add_swimmer_args(e)
    add_cli_arg(e, 'evaluate', 'period', required=True, default=None)
    add_drive_arg(e, 'evaluate', 'alpha1', required=True)
    add_drive_arg(e, 'evaluate', 'alpha2')
    e.add_argument('--linear', action='store_true', help='passive response from the transfer function H(s)')
    add_cli_arg(e, 'evaluate', 'waypoints')
    add_cli_arg(e, 'evaluate', 'time_limit')
    e.add_argument('--json', action='store_true', help='machine-readable output')

    b = add_command(sub, 'bode', cmd_bode, help='Bode data of the passive joint transfer function')
    add_swimmer_args(b)
    for name in ('wmin', 'wmax', 'points'):
        add_cli_arg(b, 'bode', name)
    b.add_argument('--png', type=image_path, metavar='FILE',
                   help=f'write the Bode plot here (format from the extension: {", ".join(P.IMAGE_FORMATS)})')
    b.add_argument('--json', action='store_true', help='machine-readable output')

    c = add_command(sub, 'ccf', cmd_ccf, help='constraint curvature heat map (optionally with a gait)',
                    epilog=BOUNDS_EPILOG)
    add_swimmer_args(c)
    for name in ('component', 'extent', 'points'):
        add_cli_arg(c, 'ccf', name)
    add_drive_arg(c, 'ccf', 'alpha1')
    add_drive_arg(c, 'ccf', 'alpha2')
    add_cli_arg(c, 'ccf', 'period')
    add_cli_arg(c, 'ccf', 'time_limit')
    c.add_argument('--png', type=image_path, metavar='FILE',
                   help=f'write the map here (format from the extension: {", ".join(P.IMAGE_FORMATS)})')
    c.add_argument('--json', action='store_true', help='machine-readable output')

    o = add_command(sub, 'optimize', cmd_optimize, help='optimal gait (speed | efficiency | fully-actuated)')
    add_swimmer_args(o)
    o.add_argument('--objective', required=True, choices=('speed', 'efficiency', 'fully-actuated'))
    for spec in P.OPTIMIZER_PARAMS[len(P.MODEL_PARAMS):]:
        if spec.name != 'frame':
            P.add_argument(o, spec)
    add_cli_arg(o, 'optimize', 'power', default=None)
    o.add_argument('--quiet', action='store_true', help='no progress on stderr')
    o.add_argument('--json', action='store_true', help='machine-readable output')

    from .analysis import animation
    from .analysis import cli as analysis_cli
    from .bag import cli as bag_cli
    from .design import cli as design_cli
    for module in (analysis_cli, bag_cli, animation, design_cli):   # each adds its subcommands
        module.register(sub)
    return p


def main(argv=None) -> int:
    return run(build_parser(), argv)


if __name__ == '__main__':
    sys.exit(main())
