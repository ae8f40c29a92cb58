"""``passive-swimmer optimize | pareto | convergence``: optimal gaits, speed-efficiency fronts and
the optimum against the drive's Fourier order.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

from .. import parameters as P
from ..parameter_spec import add_argument, find
from .common import _Given, add_cli_arg, add_swimmer_args, fmt, print_table, swimmer_from_args
from .contract import EXIT_FAILURE, Failure, UsageError, add_command, image_path, jsonable, print_json

CERTIFY_MODES = ('default', 'global', 'off')   # optimize/certify.py MODES (not imported: --help stays light)


def cmd_optimize(args):
    from ..optimize import optimize_gait
    power_given = args.power is not None
    if power_given and args.objective not in ('fully-actuated', 'speed-at-power'):
        raise UsageError(f'{args.prog}: error: --power applies to --objective fully-actuated or speed-at-power '
                         '(a passive speed or efficiency optimum has its own power)')
    if args.objective == 'speed-at-power' and not power_given:
        raise UsageError(f'{args.prog}: error: --objective speed-at-power needs --power P (the average power budget)')
    sw = swimmer_from_args(args)

    def progress(it, value, label):
        print(f'[{label}] iteration {it}: objective {value:.6g}', file=sys.stderr, flush=True)

    extra = {'power': args.power} if power_given else {}
    extra['certify'] = args.certify
    deadline = time.monotonic() + args.time_limit     # checked at every objective evaluation

    def past_deadline() -> bool:
        return time.monotonic() > deadline
    res = optimize_gait(sw, args.objective, fourier_order=args.fourier_order, joint_limit=args.joint_limit,
                        frame=args.frame, waypoints=args.waypoints, max_iterations=args.max_iterations,
                        progress=None if args.quiet else progress, should_stop=past_deadline, **extra)
    if not res.success and past_deadline():
        raise Failure(f'the optimization did not finish within the time limit of '
                      f'{args.time_limit:g} s (--time-limit raises it)')
    d = res.to_dict()
    # what the optimizer node answers for the same run: an interior optimum or a limit at a bound is a
    # result; a run stopped by --max-iterations is not (its best gait is still shown)
    limit = str(d.get('classification') or '').startswith('limit')
    stopped_early = bool(res.success and not res.converged and not limit)
    d['success'] = bool(res.success and not stopped_early)
    if args.objective == 'efficiency' and res.success:
        d.update(_efficiency_limits(res, sw, args.joint_limit))
    if args.json:
        print_json(d)
    else:
        print(res.message)
        if res.success:
            for label, key in (('drive', 'drive_coefficients'), ('passive', 'passive_coefficients')):
                for j, c in d[key].items():
                    print(f'{label} joint {j}: {fmt(c)}')
            print_table(d, ['period', 'frame', 'displacement', 'forward_speed', 'net_speed', 'direction',
                            'energy', 'average_power', 'efficiency', 'path_length', 'lighthill_efficiency',
                            'max_abs_alpha', 'max_abs_torque', 'iterations', 'evaluations', 'wall_time',
                            'displacement_per_path_length', 'g_x', 's', 'power', 'speed_at_power',
                            'stopping_criterion', 'period_lower_bound', 'period_at_lower_bound', 'speed_supremum',
                            'efficiency_supremum', 'attained_by', 'classification', 'supremum', 'fourier_order',
                            'joint_limit', 'converged', 'net_efficiency', 'direction_of_travel_deg',
                            'power_budget', 'power_budget_binding', 'fully_actuated_speed_at_power',
                            'share_of_fully_actuated'])
            cert = d.get('certificate')
            if cert:
                gs = cert['global_search']
                print(f"certificate: mode {cert['mode']}, seeds {cert['seeds']} {cert['seed_classes']}, "
                      f"global search best {gs['best']} ({gs['samples']} samples, {gs['polished']} polished), "
                      f"gap {cert['gap']}")
    if not res.success:
        print(f'{args.prog}: error: no optimum: {" ".join(str(res.message).split())}', file=sys.stderr)
        return EXIT_FAILURE
    if stopped_early:                            # the node answers success=false for the same run
        print(f'{args.prog}: error: not converged within --max-iterations {args.max_iterations}: the best '
              f'gait found is shown, not an optimum (raise --max-iterations)', file=sys.stderr, flush=True)
        return EXIT_FAILURE
    return 0


def _efficiency_limits(res, sw, joint_limit) -> dict:
    """Issue 10: passive efficiency has no finite optimum; its supremum (T -> infinity) and how it is attained."""
    if not (sw.joint_count == 2 and sw.driven_joints == (0,)):
        return {'efficiency_supremum': None,
                'attained_by': 'not derived for this swimmer (the quasi-static supremum of '
                               'optimize.efficiency_limit is for three links with joint 1 driven, joint 2 passive)'}
    from ..optimize.efficiency_limit import result_limits
    return result_limits(res, joint_limit)


def cmd_pareto(args):
    from ..optimize.efficiency_limit import efficiency_supremum
    from ..optimize.pareto import pareto_front, plot_fronts
    swimmers = _passive_swimmers(args)
    out = []
    say = (lambda msg: print(msg, file=sys.stderr)) if not args.quiet else None
    for sw in swimmers:
        try:
            d = pareto_front(sw, args.points, fourier_order=args.fourier_order, joint_limit=args.joint_limit,
                             progress=say, certify=args.certify)
        except RuntimeError as exc:
            print(f'passive-swimmer pareto: {exc}', file=sys.stderr)
            return 1
        three_link = sw.joint_count == 2 and sw.driven_joints == (0,)
        # the closed-form quasi-static supremum exists for three links with joint 1 driven (methods.md)
        d['efficiency_supremum'] = (efficiency_supremum(sw, args.joint_limit)['efficiency_supremum']
                                    if three_link else None)
        out.append(d)
    if args.png:
        plot_fronts(out, args.png)
    if args.json:
        print_json(out[0] if len(out) == 1 else {'swimmers': out})
    else:
        for d in out:
            print(f"{d['swimmer']}: speed  efficiency(passive)  efficiency(fully actuated)  period(passive)")
            for p, q in zip(d['front'], d['fully_actuated_front']):
                print(f"  {p['speed']:.5g}  {p['efficiency']:.5g}  {q['efficiency']:.5g}  {p['period']:.4g}")
    return 0


def _passive_swimmers(args) -> list:
    """The swimmers of --swimmer (purcell | tlink | both | a preset | PATH.yaml | definition text), built and
    checked before any work.
    """
    from ..physics import make_swimmer, resolve_swimmer
    key = str(args.swimmer).strip().lower().replace('-', '').replace('_', '')
    kinds = ('purcell', 'tlink') if key == 'both' else (key,) if key in ('purcell', 'tlink') else (args.swimmer,)
    swimmers = []
    for kind in kinds:
        if kind in ('purcell', 'tlink'):
            swimmers.append(make_swimmer(kind, stiffness=args.stiffness))
            continue
        if 'stiffness' in getattr(args, 'given', set()):
            raise ValueError(f'--stiffness applies to purcell and tlink ({kind} defines its joints itself)')
        sw = resolve_swimmer(kind)
        if not sw.passive_joints:
            raise ValueError(f'swimmer {sw.name}: every joint is driven (this verb studies a passive swimmer)')
        swimmers.append(sw)
    return swimmers


def cmd_convergence(args):
    from ..analysis.order_convergence import order_convergence, plot_convergence
    swimmers = _passive_swimmers(args)
    orders = tuple(args.orders)
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    out = [order_convergence(sw, orders, joint_limit=args.joint_limit, progress=say) for sw in swimmers]
    failed = [f"{d['swimmer']} order {r['order']}" for d in out for r in d['rows'] if not r['success']]
    if args.jsonl:
        os.makedirs(os.path.dirname(os.path.abspath(args.jsonl)), exist_ok=True)
        with open(args.jsonl, 'w') as f:
            for d in out:
                for r in d['rows']:
                    f.write(json.dumps(jsonable(r), allow_nan=False) + '\n')
    if args.png:
        plot_convergence(out, args.png)
    if args.json:
        print_json(out[0] if len(out) == 1 else {'swimmers': out})
    else:
        for d in out:
            print(f"{d['swimmer']}: order  speed [BL/s]  period [s]")
            for r in d['rows']:
                print(f"  {r['order']:>5}  " + (f"{r['net_speed']:.6g}  {r['period']:.4g}"
                                                + ('  (period at the lower bound: T -> 0 limit '
                                                   f"{r['speed_supremum']:.6g})" if r['period_at_lower_bound'] else '')
                                                if r['success'] else r['message']))
            s = d['settling']
            if s:
                print(f"  settling: extrapolated {s['limit']:.6g} for {s['of']} (exponent {s['exponent']:.3g}, "
                      f"orders {s['from_orders']})")
            else:
                print('  settling: no estimate (fewer than three orders of one kind, or increments not shrinking)')
    if failed:
        raise Failure('optimization failed at ' + ', '.join(failed))
    return 0


def register(sub) -> None:
    """Add the optimize, pareto and convergence verbs."""
    o = add_command(sub, 'optimize', cmd_optimize, help='optimal gait (speed | efficiency | fully-actuated) of any '
                    'swimmer')
    add_swimmer_args(o)
    o.add_argument('--objective', required=True, choices=('speed', 'efficiency', 'fully-actuated', 'speed-at-power'),
                   help='speed: the largest net speed |g|/T of the passive swimmer; efficiency: the largest '
                        'g/E; fully-actuated: every joint driven, the largest displacement per metric path '
                        'length, paced at constant --power; speed-at-power: the largest passive net speed at '
                        'average power <= --power, beside the fully actuated speed at that power')
    for spec in P.OPTIMIZER_PARAMS[len(P.MODEL_PARAMS):]:
        if spec.name != 'frame':
            add_argument(o, spec)
    add_cli_arg(o, 'optimize', 'power', default=None)
    o.add_argument('--certify', choices=CERTIFY_MODES, default='default',
                   help="certificate of the optimum: 'default' (symmetry-class restarts and a small Sobol' global "
                        "search, interactive), 'global' (a wider search: 256 samples, 8 polished, mirror images and "
                        "time reversals of every seed), 'off'")
    o.add_argument('--quiet', action='store_true', help='no progress on stderr')
    o.add_argument('--json', action='store_true', help='machine-readable output')
    register_pareto(sub)
    register_convergence(sub)


def _orders(text):
    """--orders N,N,...: distinct Fourier orders in the table's range."""
    spec = P.cli_param('convergence', 'orders')
    try:
        vals = [int(v) for v in str(text).split(',') if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'orders must be comma-separated integers (got {text!r})') from None
    if not vals or any(not (spec.lo <= v <= spec.hi) for v in vals):
        raise argparse.ArgumentTypeError(f'orders must be in {spec.lo:g}..{spec.hi:g} (got {text!r})')
    if len(set(vals)) != len(vals):
        raise argparse.ArgumentTypeError(f'orders must not repeat (got {text!r})')
    return vals


def register_pareto(sub) -> None:
    """Add the pareto verb (flags, bounds and defaults from the parameter table)."""
    p = add_command(sub, 'pareto', cmd_pareto, help='speed-efficiency Pareto front, passive vs fully actuated',
                    description='Maximum efficiency subject to speed >= v, from the slowest point to the '
                                'passive speed optimum, for the passive and the fully actuated swimmer.')
    for name in ('swimmer', 'points'):
        add_argument(p, P.cli_param('pareto', name))
    add_argument(p, find(P.MODEL_PARAMS, 'stiffness'), action=_Given)
    for name in ('fourier_order', 'joint_limit'):
        add_argument(p, find(P.OPTIMIZER_PARAMS, name))
    p.add_argument('--png', type=image_path, metavar='FILE', help='write the front here (format from the extension)')
    p.add_argument('--certify', choices=CERTIFY_MODES, default='default',
                   help='certificate of the speed and fully actuated optima (see optimize --certify)')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.add_argument('--json', action='store_true', help='machine-readable output')


def register_convergence(sub) -> None:
    """Add the convergence verb (bounds and defaults from the parameter table)."""
    p = add_command(sub, 'convergence', cmd_convergence,
                    help='passive speed optimum against the Fourier order of the drive',
                    description='One passive speed optimization per Fourier order (each warm-started from the '
                                'previous order), with the settling estimate and the T -> 0 limit where the '
                                'period sits at its bound.')
    add_argument(p, P.cli_param('convergence', 'swimmer'))
    spec = P.cli_param('convergence', 'orders')
    p.add_argument('--orders', type=_orders, default=[int(n) for n in spec.default], metavar='N,N,...',
                   help=f"{spec.description} Default {','.join(str(int(n)) for n in spec.default)}; each "
                        f'{spec.lo:g}..{spec.hi:g}.')
    add_argument(p, find(P.MODEL_PARAMS, 'stiffness'), action=_Given)
    add_argument(p, find(P.OPTIMIZER_PARAMS, 'joint_limit'))
    p.add_argument('--png', type=image_path, metavar='FILE', help='write the figure here')
    p.add_argument('--jsonl', metavar='FILE', help='write one JSON row per swimmer and order here')
    p.add_argument('--quiet', action='store_true', help='no progress on stderr')
    p.add_argument('--json', action='store_true', help='machine-readable output')
