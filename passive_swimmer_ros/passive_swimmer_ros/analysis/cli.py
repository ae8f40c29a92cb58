"""`passive-swimmer compare` and `passive-swimmer figures --out DIR` (thin CLI over comparisons.py).

The package CLI calls ``register(subparsers)``; ``main(argv)`` runs these two subcommands alone.
Errors: one line on stderr and a non-zero exit code (2 bad parameter, 1 computation failed),
never a traceback.  Progress goes to stderr.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time

from .comparisons import SCALES, SWIMMER_CHOICES, AnalysisError, StudyOptions, public, run_study, swimmer_kinds

DEFAULTS = StudyOptions()


def _scales(text):
    try:
        vals = tuple(float(v) for v in str(text).replace(' ', '').split(',') if v)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected comma-separated numbers (got {text!r})')
    if not vals:
        raise argparse.ArgumentTypeError('expected at least one scale factor')
    return vals


def add_common_arguments(p):
    g = p.add_argument_group('swimmer and optimizer')
    g.add_argument('--swimmer', default='both', help=f"{' | '.join(SWIMMER_CHOICES)} (default both)")
    g.add_argument('--stiffness', type=float, default=DEFAULTS.stiffness,
                   help=f'spring stiffness k of the passive joint (default {DEFAULTS.stiffness})')
    g.add_argument('--frame', default=DEFAULTS.frame,
                   help='body frame for displacements and the CCF: middle | com-mean | min-perturbation '
                        f'(default {DEFAULTS.frame})')
    g.add_argument('--fourier-order', type=int, default=DEFAULTS.fourier_order,
                   help=f'Fourier order of the drive (default {DEFAULTS.fourier_order})')
    g.add_argument('--joint-limit', type=float, default=DEFAULTS.joint_limit,
                   help=f'joint limit |alpha1|, |alpha2| <= RAD (default {DEFAULTS.joint_limit})')
    g.add_argument('--waypoints', type=int, default=DEFAULTS.waypoints,
                   help=f'optimizer waypoints per cycle (default {DEFAULTS.waypoints})')
    g.add_argument('--max-iterations', type=int, default=DEFAULTS.max_iterations,
                   help=f'optimizer iterations per seed (default {DEFAULTS.max_iterations})')
    g.add_argument('--quick', action='store_true',
                   help='one seed per passive optimization and a loose efficiency continuation (fast, less robust)')
    s = p.add_argument_group('sweeps (paper fig. 12)')
    s.add_argument('--frequencies', type=int, default=DEFAULTS.frequencies,
                   help=f'points per frequency sweep (odd; default {DEFAULTS.frequencies})')
    s.add_argument('--frequency-span', type=float, default=DEFAULTS.frequency_span,
                   help=f'decades either side of the reference frequency (default {DEFAULTS.frequency_span})')
    s.add_argument('--scales', type=_scales, default=SCALES,
                   help='comma-separated scale factors of the optimal drive (default 0.2,0.3,...,1.2)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _options(args) -> StudyOptions:
    return StudyOptions(stiffness=args.stiffness, frame=args.frame, fourier_order=args.fourier_order,
                        joint_limit=args.joint_limit, waypoints=args.waypoints, max_iterations=args.max_iterations,
                        quick=args.quick, frequencies=args.frequencies, frequency_span=args.frequency_span,
                        scales=args.scales).validated()


def _progress(args):
    if args.quiet:
        return None
    t0 = time.perf_counter()

    def say(msg):
        print(f'[{time.perf_counter() - t0:6.1f} s] {msg}', file=sys.stderr, flush=True)
    return say


def _guard(name, fn):
    """Run fn(args) -> int, turning every failure into one stderr line and an exit code."""
    def run(args):
        try:
            return int(fn(args) or 0)
        except (ValueError, argparse.ArgumentTypeError) as exc:
            print(f'passive-swimmer {name}: error: {_one_line(exc)}', file=sys.stderr)
            return 2
        except AnalysisError as exc:
            print(f'passive-swimmer {name}: error: {_one_line(exc)}', file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(f'passive-swimmer {name}: interrupted', file=sys.stderr)
            return 130
        except Exception as exc:  # noqa: BLE001 - the CLI contract: one line, never a traceback
            print(f'passive-swimmer {name}: error: {type(exc).__name__}: {_one_line(exc)}', file=sys.stderr)
            return 1
    return run


def _one_line(exc) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__


def cmd_compare(args) -> int:
    kinds = swimmer_kinds(args.swimmer)
    opts = _options(args)
    sections = ('tables', 'sweeps')
    _, result = run_study(kinds, opts, progress=_progress(args), sections=sections)
    if args.json:
        json.dump(public(result), sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write('\n')
    else:
        from .report import format_text
        sys.stdout.write(format_text(public(result)) + '\n')
    return 0


def cmd_figures(args) -> int:
    if not args.out:
        raise ValueError('--out DIR is required')
    kinds = swimmer_kinds(args.swimmer)
    opts = _options(args)
    if not 30 <= args.dpi <= 600:
        raise ValueError(f'--dpi must be in 30..600 (got {args.dpi})')
    out = os.path.abspath(args.out)
    if os.path.exists(out) and not os.path.isdir(out):
        raise ValueError(f'--out {args.out!r} exists and is not a directory')
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        raise ValueError(f'--out {args.out!r}: cannot create directory ({exc.strerror})')
    say = _progress(args)
    _, result = run_study(kinds, opts, progress=say)
    from .figures import write_figures
    from .report import markdown
    paths = write_figures(result, out, progress=say, dpi=args.dpi)
    pub = public(result)
    pub['figures'] = [os.path.basename(p) for p in paths]
    argv = getattr(args, '_argv', None) or sys.argv[1:]
    command = 'passive-swimmer ' + ' '.join(shlex.quote(a) for a in argv)
    with open(os.path.join(out, 'report.json'), 'w') as fh:
        json.dump(pub, fh, indent=1, allow_nan=False)
    with open(os.path.join(out, 'report.md'), 'w') as fh:
        fh.write(markdown(pub, paths, command=command))
    for p in paths + [os.path.join(out, 'report.md'), os.path.join(out, 'report.json')]:
        print(p)
    return 0


def register(subparsers):
    """Add `compare` and `figures` to the package CLI's subparsers."""
    p = subparsers.add_parser('compare', help="passive vs fully actuated tables and the paper's fig. 12 checks",
                              description='Speed at several power levels and efficiency at the passive speed for the '
                                          'passive and fully actuated swimmers (paper figs. 8-11(c)), and the '
                                          'frequency / scale sweeps of fig. 12 (exact vs CCF predictions).')
    add_common_arguments(p)
    p.add_argument('--json', action='store_true', help='print every number as JSON')
    p.set_defaults(func=_guard('compare', cmd_compare))
    p = subparsers.add_parser('figures', help='write the comparison figures (PNG) and report.md / report.json',
                              description='CCF maps with optimal gaits, power over a cycle, Bode plot, limit cycles and '
                                          'the fig. 12 panels, as PNG files plus report.md and report.json.')
    add_common_arguments(p)
    p.add_argument('--out', required=True, metavar='DIR', help='output directory (created if needed)')
    p.add_argument('--dpi', type=int, default=130, help='PNG resolution (default 130)')
    p.set_defaults(func=_guard('figures', cmd_figures))
    return subparsers


class _Parser(argparse.ArgumentParser):
    def error(self, message):   # one line, exit code 2
        self.exit(2, f'{self.prog}: error: {message}\n')


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _Parser(prog='passive-swimmer')
    sub = parser.add_subparsers(dest='command', parser_class=_Parser)
    register(sub)
    args = parser.parse_args(argv)
    if not getattr(args, 'func', None):
        parser.print_usage(sys.stderr)
        return 2
    args._argv = argv
    return args.func(args)


if __name__ == '__main__':
    sys.exit(main())
