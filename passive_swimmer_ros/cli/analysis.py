"""``passive-swimmer compare | figures | chains``: the paper's comparisons, their figures and report,
and the four-link chain study (thin adapters over passive_swimmer_ros.analysis).

Flags come from :mod:`passive_swimmer_ros.parameters`; errors follow
:mod:`passive_swimmer_ros.cli.contract` (one line on stderr; 2 bad input, 1 computation or I/O
failure).  Progress goes to stderr.
"""
from __future__ import annotations

import json
import os
import shlex
import sys
import time

from .. import parameters as P
from ..parameter_spec import add_argument, find
from .common import _Given
from .contract import Failure, UsageError, add_command, jsonable, print_json


def add_common_arguments(p):
    """The study's flags: swimmer and optimizer (MODEL_PARAMS / OPTIMIZER_PARAMS) and the sweeps, from the table."""
    g = p.add_argument_group('swimmer and optimizer')
    add_argument(g, P.cli_param('study', 'swimmer'))
    add_argument(g, find(P.OPTIMIZER_PARAMS, 'stiffness'), action=_Given)    # purcell / tlink (a preset has its own)
    for name in ('frame', 'fourier_order', 'joint_limit', 'waypoints', 'max_iterations'):
        add_argument(g, find(P.OPTIMIZER_PARAMS, name))
    g.add_argument('--quick', action='store_true',
                   help='one seed per passive optimization and a loose efficiency continuation (fast, less robust)')
    s = p.add_argument_group('sweeps (paper fig. 12)')
    for name in ('frequencies', 'frequency_span', 'scales'):
        add_argument(s, P.cli_param('study', name))
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')


def _options(args):
    from ..analysis.comparisons import StudyOptions
    return StudyOptions(stiffness=args.stiffness, frame=args.frame, fourier_order=args.fourier_order,
                        joint_limit=args.joint_limit, waypoints=args.waypoints, max_iterations=args.max_iterations,
                        quick=args.quick, frequencies=args.frequencies, frequency_span=args.frequency_span,
                        scales=tuple(args.scales)).validated()


def _progress(args):
    if args.quiet:
        return None
    t0 = time.perf_counter()

    def say(msg):
        print(f'[{time.perf_counter() - t0:6.1f} s] {msg}', file=sys.stderr, flush=True)
    return say


def _swimmers(args, opts) -> list:
    """The swimmers of --swimmer (the resolver of optimize / pareto / convergence), each checked against
    --frame before any work.
    """
    from ..physics.frames import frame_error
    from .optimize import _passive_swimmers
    swimmers = _passive_swimmers(args)
    for sw in swimmers:
        err = frame_error(sw, opts.frame)
        if err:
            raise ValueError(f'swimmer {sw.name}: {err}')
    return swimmers


def cmd_compare(args) -> int:
    from ..analysis.comparisons import public, run_study
    opts = _options(args)
    swimmers = _swimmers(args, opts)
    sections = ('tables', 'sweeps')
    _, result = run_study(swimmers, opts, progress=_progress(args), sections=sections)
    if args.json:
        print_json(public(result))
    else:
        from ..analysis.report import format_text
        sys.stdout.write(format_text(public(result)) + '\n')
    return 0


def cmd_figures(args) -> int:
    from ..analysis.comparisons import public, run_study
    opts = _options(args)
    swimmers = _swimmers(args, opts)
    out = os.path.abspath(args.out)
    if os.path.exists(out) and not os.path.isdir(out):
        raise UsageError(f'{args.prog}: error: --out {args.out!r} exists and is not a directory')
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:                   # an I/O failure (exit 1), not bad input
        raise Failure(f'cannot create --out {args.out}: {exc.strerror or exc}') from None
    say = _progress(args)
    _, result = run_study(swimmers, opts, progress=say)
    from ..analysis.figures import write_figures
    from ..analysis.report import markdown
    paths = write_figures(result, out, progress=say, dpi=args.dpi)
    pub = public(result)
    pub['figures'] = [os.path.basename(p) for p in paths]
    argv = getattr(args, '_argv', None) or sys.argv[1:]
    command = 'passive-swimmer ' + ' '.join(shlex.quote(a) for a in argv)
    with open(os.path.join(out, 'report.json'), 'w') as fh:
        json.dump(jsonable(pub), fh, indent=1, allow_nan=False)
    with open(os.path.join(out, 'report.md'), 'w') as fh:
        fh.write(markdown(pub, paths, command=command))
    for p in paths + [os.path.join(out, 'report.md'), os.path.join(out, 'report.json')]:
        print(p)
    return 0


def cmd_chains(args) -> int:
    from ..analysis.chains import replot, write_study
    if args.replot:
        replot(args.out)
        print(os.path.join(args.out, 'chains.md'))
        return 0
    say = (lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True))
    for name in write_study(args.out, args.fourier_order, args.sweep_order, log=say):
        print(os.path.join(args.out, name))
    return 0


def register(subparsers) -> None:
    """Add the compare, figures and chains verbs."""
    p = add_command(subparsers, 'compare', cmd_compare,
                    help="passive vs fully actuated tables and the paper's fig. 12 checks",
                    description='Speed at several power levels and efficiency at the passive speed for the '
                                'passive and fully actuated swimmers (paper figs. 8-11(c)), and the '
                                'frequency / scale sweeps of fig. 12 (exact vs CCF predictions), for any swimmer '
                                'with a passive joint; the CCF predictions exist for three links only (null '
                                'with the reason for longer chains, docs/results.md).')
    add_common_arguments(p)
    p.add_argument('--json', action='store_true', help='print every number as JSON')
    p = add_command(subparsers, 'figures', cmd_figures,
                    help='write the comparison figures (PNG) and report.md / report.json',
                    description='CCF maps with optimal gaits, power over a cycle, Bode plot, limit cycles and '
                                'the fig. 12 panels, as PNG files plus report.md and report.json (longer chains: '
                                'no CCF map, the exact fig. 12 curves, the transfer matrix pair by pair).')
    add_common_arguments(p)
    p.add_argument('--out', required=True, metavar='DIR', help='output directory (created if needed)')
    add_argument(p, P.cli_param('study', 'dpi'))
    p = add_command(subparsers, 'chains', cmd_chains,
                    help='the four-link chain study (figures, chains.json, chains.md)',
                    description='Speed optima of four-link chains with one or two passive joints, the stiffness '
                                'and link-length sweeps, written to --out.')
    p.add_argument('--out', default=os.path.join('docs', 'figures'), metavar='DIR', help='(default docs/figures)')
    for name in ('fourier_order', 'sweep_order'):
        add_argument(p, P.cli_param('chains', name))
    p.add_argument('--replot', action='store_true', help='figures and report again from DIR/chains.json')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
