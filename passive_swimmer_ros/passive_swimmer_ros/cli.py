"""`passive-swimmer`: offline command-line interface (no DDS).

Thin adapter over the physics core, the optimizer, the analysis and the bag tools.  Output is
human-readable by default and JSON with --json.  Bad arguments give one clear line on stderr
and a non-zero exit code, never a traceback.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

EXIT_USAGE = 2
EXIT_FAILURE = 1


class UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise UsageError(f'{self.prog}: {message}')


def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, np.bool_):
        return bool(o)
    return o


def print_json(obj):
    print(json.dumps(_jsonable(obj), indent=2))


def _fmt(v):
    if isinstance(v, (list, tuple, np.ndarray)):
        return '[' + ', '.join(_fmt(x) for x in v) + ']'
    if isinstance(v, (float, np.floating)):
        return f'{v:.6g}'
    return str(v)


def print_table(d: dict, keys=None):
    keys = keys or list(d)
    width = max(len(k) for k in keys)
    for k in keys:
        if k in d:
            print(f'{k:<{width}}  {_fmt(d[k])}')


def save_png(fig, path):
    """Lay out, write and close a matplotlib figure; returns the path."""
    import os

    import matplotlib.pyplot as plt
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def add_swimmer_args(p, frame='com-mean'):
    p.add_argument('--swimmer', default='purcell', help='purcell | tlink (default purcell)')
    p.add_argument('--stiffness', type=float, default=0.01, help='passive joint stiffness k (default 0.01)')
    p.add_argument('--drag-ratio', type=float, default=2.0, help='lateral/tangential drag ratio (default 2)')
    p.add_argument('--link-lengths', default='1/3,1/3,1/3', help='three link lengths (default 1/3,1/3,1/3)')
    p.add_argument('--drag-coefficient', type=float, default=1.0, help='tangential drag per length (default 1)')
    p.add_argument('--frame', default=frame, help=f'middle | com-mean | min-perturbation (default {frame})')


def _number(text):
    text = text.strip()
    if '/' in text:
        a, b = text.split('/', 1)
        return float(a) / float(b)
    return float(text)


def swimmer_from_args(args):
    from .physics import make_swimmer
    from .physics.frames import check_frame
    try:
        lengths = [_number(v) for v in str(args.link_lengths).split(',')]
    except ValueError:
        raise ValueError(f'--link-lengths must be three comma-separated numbers (got {args.link_lengths!r})')
    args.frame = check_frame(args.frame)
    return make_swimmer(args.swimmer, lengths, args.drag_ratio, args.drag_coefficient, args.stiffness)


def cmd_model(args):
    from .physics.ccf import ccf
    from .physics.frames import make_frame
    sw = swimmer_from_args(args)
    r = np.array(args.shape, float)
    frame = make_frame(sw, args.frame)
    out = {'swimmer': sw.kind, 'frame': frame.name, 'shape': r.tolist(),
           'local_connection': frame.connection(r).tolist(), 'metric': sw.metric(r).tolist(),
           'ccf': ccf(sw, r, frame).tolist()}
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


def cmd_evaluate(args):
    from .physics import evaluate_gait, fourier
    sw = swimmer_from_args(args)
    c1 = fourier.parse_coefficients(args.alpha1)
    c2 = fourier.parse_coefficients(args.alpha2) if args.alpha2 is not None else None
    if c2 is not None and args.linear:
        raise ValueError('--linear applies to the passive swimmer (use --stiffness, not --alpha2)')
    ev = evaluate_gait(sw, c1, args.period, c2, frame=args.frame, waypoints=args.waypoints, linear=args.linear)
    d = ev.to_dict()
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
    sw = swimmer_from_args(args)
    tf = TransferFunction.of(sw)
    w = np.logspace(np.log10(args.wmin), np.log10(args.wmax), args.points)
    mag, ph, _ = tf.bode(w)
    out = {'swimmer': sw.kind, 'stiffness': sw.stiffness, 'K_eq': tf.K_eq, 'C_eq': tf.C_eq,
           'corner_frequency': tf.corner_frequency, 'omega': w.tolist(), 'magnitude_db': mag.tolist(),
           'phase_deg': ph.tolist()}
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
        out['png'] = save_png(fig, args.png)
    if args.json:
        print_json(out)
    else:
        print(f'{sw.kind}: K_eq = {tf.K_eq:.6g}, C_eq = {tf.C_eq:.6g}, corner frequency {tf.corner_frequency:.6g} rad/s')
        for i in np.linspace(0, args.points - 1, min(args.points, 9)).astype(int):
            print(f'  omega {w[i]:10.4g} rad/s   |H| {mag[i]:8.3f} dB   phase {ph[i]:8.2f} deg')
        if args.png:
            print(f'wrote {args.png}')
    return 0


def cmd_ccf(args):
    from .physics import evaluate_gait, fourier
    from .physics.ccf import ccf_grid
    sw = swimmer_from_args(args)
    g, D = ccf_grid(sw, args.extent, args.points, args.frame)
    comp = {'x': 0, 'y': 1, 'theta': 2}[args.component]
    gait = None
    if args.alpha1:
        c1 = fourier.parse_coefficients(args.alpha1)
        c2 = fourier.parse_coefficients(args.alpha2) if args.alpha2 else None
        gait = evaluate_gait(sw, c1, args.period, c2, frame=args.frame)
    out = {'swimmer': sw.kind, 'frame': args.frame, 'component': args.component, 'extent': args.extent,
           'points': args.points, 'min': float(D[..., comp].min()), 'max': float(D[..., comp].max()),
           'centre': float(D[args.points // 2, args.points // 2, comp])}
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
        out['png'] = save_png(fig, args.png)
    if args.json:
        print_json(out)
    else:
        print_table(out)
    return 0


def cmd_optimize(args):
    from .optimize import optimize_gait
    sw = swimmer_from_args(args)

    def progress(it, value, label):
        print(f'[{label}] iteration {it}: objective {value:.6g}', file=sys.stderr, flush=True)

    extra = {}
    if args.power is not None:
        if args.objective != 'fully-actuated':
            raise ValueError('--power applies to --objective fully-actuated (a passive gait has its own power)')
        if not args.power > 0:
            raise ValueError(f'--power must be > 0 (got {args.power})')
        extra['power'] = args.power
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
    return 0 if res.success else EXIT_FAILURE


def build_parser():
    p = _Parser(prog='passive-swimmer', description='Optimal gaits of viscous three-link swimmers with a '
                'passive elastic joint (offline tools; no DDS).')
    sub = p.add_subparsers(dest='command', parser_class=_Parser)

    m = sub.add_parser('model', help='local connection, metric and CCF at one shape')
    add_swimmer_args(m, frame='middle')   # the raw connection's frame (SPEC 1) unless asked
    m.add_argument('--shape', nargs=2, type=float, required=True, metavar=('A1', 'A2'))
    m.add_argument('--json', action='store_true')
    m.set_defaults(func=cmd_model)

    e = sub.add_parser('evaluate', help='evaluate one gait (passive with --stiffness, or --alpha2)')
    add_swimmer_args(e)
    e.add_argument('--period', type=float, required=True, help='gait period T [s]')
    e.add_argument('--alpha1', required=True, help='drive coefficients c0,c1,s1,c2,s2,... [rad]')
    e.add_argument('--alpha2', help='prescribed second joint (fully actuated); omit for the passive joint')
    e.add_argument('--linear', action='store_true', help='passive response from the transfer function H(s)')
    e.add_argument('--waypoints', type=int, default=128)
    e.add_argument('--json', action='store_true')
    e.set_defaults(func=cmd_evaluate)

    b = sub.add_parser('bode', help='Bode data of the passive joint transfer function')
    add_swimmer_args(b)
    b.add_argument('--wmin', type=float, default=1e-2)
    b.add_argument('--wmax', type=float, default=1e2)
    b.add_argument('--points', type=int, default=200)
    b.add_argument('--png', help='write a Bode plot PNG')
    b.add_argument('--json', action='store_true')
    b.set_defaults(func=cmd_bode)

    c = sub.add_parser('ccf', help='constraint curvature heat map (optionally with a gait)')
    add_swimmer_args(c)
    c.add_argument('--component', choices=('x', 'y', 'theta'), default='x')
    c.add_argument('--extent', type=float, default=2.5)
    c.add_argument('--points', type=int, default=101)
    c.add_argument('--alpha1', help='overlay the gait with this drive')
    c.add_argument('--alpha2', help='second joint coefficients (fully actuated overlay)')
    c.add_argument('--period', type=float, default=1.6)
    c.add_argument('--png')
    c.add_argument('--json', action='store_true')
    c.set_defaults(func=cmd_ccf)

    o = sub.add_parser('optimize', help='optimal gait (speed | efficiency | fully-actuated)')
    add_swimmer_args(o)
    o.add_argument('--objective', required=True, choices=('speed', 'efficiency', 'fully-actuated'))
    o.add_argument('--fourier-order', type=int, default=4)
    o.add_argument('--joint-limit', type=float, default=2.0)
    o.add_argument('--waypoints', type=int, default=100)
    o.add_argument('--max-iterations', type=int, default=200)
    o.add_argument('--power', type=float, help='fully actuated: execute at this constant power (default 1e-3)')
    o.add_argument('--quiet', action='store_true', help='no progress on stderr')
    o.add_argument('--json', action='store_true')
    o.set_defaults(func=cmd_optimize)

    for module in ('passive_swimmer_ros.analysis.cli', 'passive_swimmer_ros.bag.cli',
                   'passive_swimmer_ros.sim.cli'):
        try:
            mod = __import__(module, fromlist=['register'])
        except ImportError:
            continue
        register = getattr(mod, 'register', None)
        if register is not None:
            register(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, 'func', None):
            parser.print_help()
            return EXIT_USAGE
        return int(args.func(args) or 0)
    except UsageError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:      # output piped into e.g. `head`: not an error
        sys.stdout = None
        return 0
    except (ValueError, OSError) as exc:
        print(f'passive-swimmer: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print('passive-swimmer: interrupted', file=sys.stderr)
        return 130
    except Exception as exc:  # last resort: still one line
        print(f'passive-swimmer: failed: {type(exc).__name__}: {exc}', file=sys.stderr)
        return EXIT_FAILURE


if __name__ == '__main__':
    sys.exit(main())
