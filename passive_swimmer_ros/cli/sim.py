"""``passive-swimmer simulate``: a swim written straight to a rosbag2 bag (no DDS).

    passive-swimmer simulate --swimmer purcell --objective speed --cycles 20 --bag out/swim
    passive-swimmer simulate --swimmer tlink --gait gait.json --cycles 5 --bag out/tlink

``--gait FILE``: JSON or YAML with ``period`` (s) and ``drive_coefficients`` ({joint: [c0, c1, s1,
...]}; ``passive-swimmer optimize --json`` writes exactly this, and so is a cache entry; files of
earlier versions with a three-link ``alpha1_coefficients`` are read too).  ``--objective``: the
optimum through the cache of :mod:`passive_swimmer_ros.optimize.cache` (``--no-cache``,
``--cache-dir``); the entry's path and whether it was a hit are printed.  The bag has the topics and format of
a recorded bring-up (``passive-swimmer analyze DIR`` and rosbags read it).
"""
from __future__ import annotations

import sys

from ..parameters import SIMULATOR_PARAMS

_SIM = {s.name: s for s in SIMULATOR_PARAMS}
MAX_CYCLES = 10 ** 6


def _checked(name: str, value):
    value, err = _SIM[name].check(value)
    if err:
        raise ValueError(err)
    return value


def add_cache_args(p) -> None:
    """--no-cache and --cache-dir (optimize/cache.py): the optimum of the same question is not recomputed."""
    p.add_argument('--no-cache', action='store_true',
                   help='optimize even if this optimum is cached, and do not store it')
    p.add_argument('--cache-dir', metavar='DIR',
                   help='cache folder (default $PASSIVE_SWIMMER_CACHE_DIR, else $XDG_CACHE_HOME/passive_swimmer_ros, '
                        'else ~/.cache/passive_swimmer_ros)')


def cached_optimum(sw, args, say, **settings):
    """(OptimizationResult, CacheInfo) of --objective with the cache flags; says when it optimizes."""
    from ..optimize.cache import optimize_cached
    return optimize_cached(sw, args.objective, cache=not args.no_cache, cache_dir=args.cache_dir,
                           announce=lambda note: say((f'cache: {note}; ' if note else '')
                                                     + f'optimizing the {args.objective} gait of the {sw.name} '
                                                       f'swimmer ...'), **settings)


def _drive_trajectory(sw, saved):
    """(gait, /gait trajectory) of a saved gait: its driven joints sampled uniformly over one period."""
    from ..physics.gait_input import GaitError, gait_from_samples
    names, t, a, da = saved.samples()
    try:
        gait = gait_from_samples(names, t, a, swimmer=sw)
    except GaitError as exc:
        raise ValueError(f'--gait {saved.source}: {exc}') from None
    return gait, (names, t, a, da)


def cmd_simulate(args) -> int:
    from .common import swimmer_from_args
    from ..physics.gait_input import GaitError, gait_from_samples
    from ..sim.offline import simulate_to_bag

    if not 1 <= args.cycles <= MAX_CYCLES:
        raise ValueError(f'--cycles must be in 1..{MAX_CYCLES} (got {args.cycles})')
    rate = _checked('rate', float(args.rate))
    pose_rate = _checked('pose_rate', float(args.pose_rate))
    marker_rate = _checked('marker_rate', float(args.marker_rate))
    tolerance = _checked('tolerance', float(args.tolerance))
    sw = swimmer_from_args(args)
    say = (lambda m: None) if args.quiet else (lambda m: print(f'[simulate] {m}', file=sys.stderr, flush=True))
    optimization, trajectory, params, cache, samples = None, None, {}, None, None
    if args.gait:
        from ..optimize.cache import read_gait_file
        gait, trajectory = _drive_trajectory(sw, read_gait_file(args.gait, sw))
    else:
        res, cache = cached_optimum(sw, args, say, fourier_order=args.fourier_order, joint_limit=args.joint_limit,
                                    frame=args.frame)
        if not res.success:
            print(f'passive-swimmer simulate: failed: optimization failed: {res.message}', file=sys.stderr)
            return 1
        params = {'swimmer': args.swimmer, 'stiffness': args.stiffness, 'drag_ratio': args.drag_ratio,
                  'fourier_order': args.fourier_order, 'joint_limit': args.joint_limit, 'frame': args.frame,
                  'waypoints': 100}
        samples = res.sample(100)
        t, r, _ = samples
        try:
            gait = gait_from_samples(list(sw.joint_names), t, r, swimmer=sw)
        except GaitError as exc:
            print(f'passive-swimmer simulate: failed: the optimized gait is not swimmable: {exc}', file=sys.stderr)
            return 1
        optimization = res
    from ..bag.errors import BagError
    try:
        run = simulate_to_bag(sw, gait, args.cycles, args.bag, rate=rate, pose_rate=pose_rate,
                              marker_rate=marker_rate, clock=not args.no_clock, start=args.start, tolerance=tolerance,
                              optimization=optimization, params=params, trajectory=trajectory,
                              compression=args.compression, samples=samples)
    except BagError as exc:
        raise ValueError(str(exc)) from None
    if args.json:
        from .contract import print_json
        d = run.to_dict()
        if cache is not None:
            d['cache'] = cache.to_dict()
        print_json(d)
    else:
        print(f'bag: {run.bag} ({run.message_count} messages: '
              + ', '.join(f'{k} {v}' for k, v in run.message_counts.items()) + ')')
        print(f'{run.cycles} cycles of {run.period:.6g} s = {run.sim_seconds:.6g} s simulated (start: {run.start}) '
              f'in {run.wall_seconds:.3f} s ({run.real_time_factor:.0f}x real time)')
        if cache is not None:
            print(cache.describe())
    return 0


def register(subparsers):
    """Add ``simulate`` to the passive-swimmer CLI's subparsers."""
    from .common import add_swimmer_args
    p = subparsers.add_parser(
        'simulate', help='swim a gait and write the bag straight to disk (no DDS)',
        description='Simulate whole cycles of a gait (optimized on the fly with --objective, or from --gait FILE) '
                    'and write joint_states, pose, odom, markers, /clock and the gait as a rosbag2 (MCAP) bag, '
                    'the topics and format of a recorded bring-up, without ROS or DDS.')
    add_swimmer_args(p)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument('--objective', choices=('speed', 'efficiency', 'fully-actuated'), help='optimize this gait first')
    src.add_argument('--gait', metavar='FILE', help='a saved gait: JSON / YAML with period and drive_coefficients '
                                                    '(what optimize --json writes)')
    p.add_argument('--cycles', type=int, required=True, help=f'whole cycles to simulate (1..{MAX_CYCLES})')
    p.add_argument('--bag', required=True, metavar='DIR', help='bag directory to create (must not exist or be empty)')
    p.add_argument('--rate', type=float, default=_SIM['rate'].default, help='joint_states rate in Hz (default 100)')
    p.add_argument('--pose-rate', type=float, default=_SIM['pose_rate'].default,
                   help='pose / odom rate in Hz, a divisor of --rate (default 0: every output)')
    p.add_argument('--marker-rate', type=float, default=_SIM['marker_rate'].default,
                   help='markers rate in Hz, a divisor of --rate, 0 = none (default 10)')
    p.add_argument('--start', choices=('limit-cycle', 'rest'), default='limit-cycle',
                   help='passive joints on their limit cycle from t = 0 (default: the settled swim, evaluated as '
                        'arrays) or at rest like the node (the transient integrated, slower)')
    p.add_argument('--tolerance', type=float, default=_SIM['tolerance'].default,
                   help='integration tolerance (--start rest; spline gaits)')
    p.add_argument('--fourier-order', type=int, default=4, help='harmonics of the optimized drive (default 4)')
    p.add_argument('--joint-limit', type=float, default=2.0, help='joint limit of the optimization (rad, default 2)')
    p.add_argument('--no-clock', action='store_true', help='do not write /clock')
    p.add_argument('--compression', choices=('none', 'zstd'), default='none',
                   help="MCAP chunk compression (default none, rosbag2's default)")
    add_cache_args(p)
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.add_argument('--json', action='store_true', help='machine-readable summary')
    p.set_defaults(func=cmd_simulate)
