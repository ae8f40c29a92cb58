"""``passive-swimmer library`` and ``passive-swimmer navigate``: turning-gait libraries and the
offline swim to a goal (no DDS).

    passive-swimmer library --swimmer purcell --out purcell.json --png speed_vs_curvature.png
    passive-swimmer navigate --swimmer purcell --goal 0.5,0.5 --bag out/nav --png out/nav.png
"""
from __future__ import annotations

import sys

MAX_POINTS = 41


def _goal(text: str):
    parts = [p for p in str(text).split(',')]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f'--goal must be X,Y[,HEADING] numbers (got {text!r})') from None
    if len(values) not in (2, 3):
        raise ValueError(f'--goal must be X,Y[,HEADING] (got {text!r})')
    from ..navigation.navigate import check_goal
    check_goal(values)
    return values


def _library_for(args, sw):
    from ..navigation.library import GaitLibrary, shipped_library
    if args.library:
        lib = GaitLibrary.load(args.library)
    else:
        lib = shipped_library(args.swimmer)
        if lib is None:
            raise ValueError(f'--swimmer {args.swimmer}: no shipped gait library; build one with '
                             f'`passive-swimmer library --swimmer {args.swimmer} --out FILE` and pass --library FILE')
    model = lib.swimmer()
    if model.describe() != sw.describe():
        raise ValueError(f'--library was built for {model.describe()}, not for the swimmer given '
                         f'({sw.describe()}); use --sim-stiffness-scale / --sim-drag-ratio-scale for a model error')
    return lib


def cmd_library(args) -> int:
    from .common import swimmer_from_args
    from ..navigation.library import build_library, plot_library
    if not 2 <= args.points <= MAX_POINTS:
        raise ValueError(f'--points must be in 2..{MAX_POINTS} (got {args.points})')
    if not 0 < args.joint_limit <= 3.141592653589793:
        raise ValueError(f'--joint-limit must be in (0, pi] rad (got {args.joint_limit})')
    if not 1 <= args.fourier_order <= 12:
        raise ValueError(f'--fourier-order must be in 1..12 (got {args.fourier_order})')
    sw = swimmer_from_args(args)
    if not sw.passive_joints:
        raise ValueError(f'--swimmer {args.swimmer}: a gait library is for a swimmer with a passive joint')
    say = None if args.quiet else (lambda s: print(f'[library] {s}', file=sys.stderr, flush=True))
    try:
        lib = build_library(sw, points=args.points, fourier_order=args.fourier_order, joint_limit=args.joint_limit,
                            frame=args.frame, fully_actuated=not args.no_fully_actuated,
                            sharper=(1.5, 2.0, 3.0), progress=say)
    except RuntimeError as exc:
        print(f'passive-swimmer library: failed: {exc}', file=sys.stderr)
        return 1
    lib.save(args.out)
    if args.png:
        plot_library(lib, args.png)
    if args.json:
        from .contract import print_json
        print_json(lib.to_dict())
    else:
        print(f'library: {args.out} ({len(lib.entries)} gaits, kappa in [-{lib.kappa_max:.4g}, {lib.kappa_max:.4g}] '
              f'rad/BL, top speed {lib.top_speed:.5g} BL/s, fastest turn {lib.max_turn_rate:.4g} rad/s, power '
              f'{lib.power_budget:.4g}; built in {lib.build["seconds"]:.1f} s)')
    return 0


def cmd_navigate(args) -> int:
    from dataclasses import replace
    from .common import swimmer_from_args
    from ..bag.errors import BagError
    from ..navigation.navigate import navigate_to_bag, plot_navigation
    goal = _goal(args.goal)
    for name in ('tolerance', 'blend', 'sim_stiffness_scale', 'sim_drag_ratio_scale'):
        v = getattr(args, name)
        if not (v == v and 0 < v < 100):
            raise ValueError(f'--{name.replace("_", "-")} must be in (0, 100) (got {v})')
    if not 1 <= args.max_cycles <= 10 ** 5:
        raise ValueError(f'--max-cycles must be in 1..100000 (got {args.max_cycles})')
    if args.blend > 2:
        raise ValueError(f'--blend must be in (0, 2] periods (got {args.blend})')
    sw = swimmer_from_args(args)
    lib = _library_for(args, sw)
    sim_sw = sw.scaled_stiffness(args.sim_stiffness_scale)
    sim_sw = replace(sim_sw, drag_ratio=sim_sw.drag_ratio * args.sim_drag_ratio_scale)
    try:
        res = navigate_to_bag(sim_sw, lib, goal[:2], args.bag, tolerance=args.tolerance, blend=args.blend,
                              max_cycles=args.max_cycles, law=args.law)
    except BagError as exc:
        raise ValueError(str(exc)) from None
    if args.png:
        plot_navigation(res, args.png, title=f'{args.swimmer}: {res.message}')
    d = res.to_dict()
    d['bag'] = args.bag
    if len(goal) == 3:
        d['goal_heading'] = goal[2]
        d['heading_note'] = 'the heading of a goal is recorded, not controlled'
    if args.json:
        from .contract import print_json
        print_json(d)
    else:
        print(f'{res.message}; time {res.time:.1f} s (lower bound {res.lower_bound_time:.1f} s), path '
              f'{res.path_length:.3f} BL, energy {res.energy:.4g}, {res.switches} gait switches (largest '
              f'transient {res.max_transient:.2e} BL per cycle); bag {args.bag} in {res.wall_seconds:.2f} s '
              f'({res.real_time_factor:.0f}x real time)')
    return 0 if res.reached else 1


def register(subparsers):
    """Add ``library`` and ``navigate`` to the passive-swimmer CLI's subparsers."""
    from .common import add_swimmer_args
    p = subparsers.add_parser('library', help='build the turning-gait library of a swimmer (speed vs curvature)',
                              description='Speed-optimal turning gaits over curvature kappa in [-kappa_max, '
                              'kappa_max] at the straight optimum\'s power, stored as JSON (coefficients and '
                              'period per kappa, speed, power, displacement per cycle).')
    add_swimmer_args(p)
    p.add_argument('--out', required=True, metavar='FILE', help='library JSON to write')
    p.add_argument('--points', type=int, default=9, help=f'gaits on [0, kappa_max] (mirrored below 0; '
                   f'2..{MAX_POINTS}, default 9)')
    p.add_argument('--fourier-order', type=int, default=4, help='harmonics of the drives (1..12, default 4)')
    p.add_argument('--joint-limit', type=float, default=2.0, help='joint limit (rad, default 2)')
    p.add_argument('--no-fully-actuated', action='store_true', help='skip the fully actuated comparison')
    p.add_argument('--png', metavar='FILE', help='figure: speed vs curvature, passive vs fully actuated')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.add_argument('--json', action='store_true', help='print the library as JSON')
    p.set_defaults(func=cmd_library)
    q = subparsers.add_parser('navigate', help='swim to a goal with the library gaits and write the bag (no DDS)',
                              description='Pure pursuit on curvature picks a library gait every cycle; the exact '
                              'simulator swims it (gait switches blended at cycle boundaries) and its topics go to '
                              'a rosbag2 bag with /goal_pose and /navigator/path.  Exit 1 if the goal is not '
                              'reached within --max-cycles.')
    add_swimmer_args(q)
    q.add_argument('--goal', required=True, metavar='X,Y[,HEADING]', help='goal in the world frame (BL)')
    q.add_argument('--bag', required=True, metavar='DIR', help='bag directory to create')
    q.add_argument('--library', metavar='FILE', help='gait library (default: the one shipped for the preset)')
    q.add_argument('--tolerance', type=float, default=0.05, help='goal reached within this distance (BL, '
                   'default 0.05)')
    q.add_argument('--law', choices=('auto', 'pursuit', 'lookahead'), default='auto',
                   help='feedback law: pure pursuit on curvature or the library gait reaching the goal first; '
                        'auto (default): the one measured for the body, lookahead for the T-link, else pursuit '
                        '(docs/navigation.md)')
    q.add_argument('--blend', type=float, default=0.5, help='blend after a gait switch, in periods (default 0.5)')
    q.add_argument('--max-cycles', type=int, default=3000, help='give up after this many cycles (default 3000)')
    q.add_argument('--sim-stiffness-scale', type=float, default=1.0,
                   help='simulated stiffness / the library model\'s (model error; default 1)')
    q.add_argument('--sim-drag-ratio-scale', type=float, default=1.0,
                   help='simulated drag ratio / the library model\'s (model error; default 1)')
    q.add_argument('--png', metavar='FILE', help='figure of the path and the goal')
    q.add_argument('--json', action='store_true', help='machine-readable summary')
    q.set_defaults(func=cmd_navigate)
