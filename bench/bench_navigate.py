"""Swims to goals with the shipped gait libraries: reached?, time against the lower bound, energy per
distance against the fully actuated swimmer, robustness to model error, and the real-time factor.

    ./run env python bench/bench_navigate.py [--swimmers purcell,tlink] [--distances 0.3,1] [--bearings 8]
                                             [--errors 1,1:1.2,1.2:0.8,0.8] [--law auto|pursuit|lookahead]
                                             [--max-cycles 1500] [--json FILE] [--speed-only | --no-speed]
                                             [--repeat 3]

Goals at ``--bearings`` bearings (0 = straight ahead in the swimmer's direction of travel, counter-
clockwise) and each distance (BL), from rest on the limit cycle of the first gait, pose (0, 0, 0).
The exact simulator (navigation/swim.py) swims every cycle; nothing is written to a bag here (the
bag costs are those of ``navigate``).  Per swimmer and model (``--errors``: stiffness scale,
drag-ratio scale of the simulated body against the library's model) it prints every goal, then the
median and worst time / lower bound, energy per unit straight-line distance and the fully actuated
swimmer's at the same power (its library figure sqrt(P) / (|g|/s) on the straight gait: a lower
bound for it, no turns), and the wall time and real-time factor with the load average.

The speed figure (per swimmer, the exact model; ``--speed-only``: only it): the real-time factor
(seconds swum per wall second) and the wall time per cycle of the swim alone (``navigate``) and
with the bag (``navigate_to_bag``: the 100 Hz rows written to a bag in a temporary directory, the
whole call timed: rows, opening and closing the bag), for every goal above together and for the
README's example goal (0.5, 0.5) alone; each the best of ``--repeat`` runs, in this process (imports,
the libraries and the bag's message layouts loaded before), with the load average.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time

import numpy as np


def goals(distances, bearings, law, pose):
    """Goal points at each distance and bearing relative to the travel heading at the start."""
    h = law.travel_heading(pose)
    out = []
    for d in distances:
        for k in range(bearings):
            b = 2 * math.pi * k / bearings
            out.append((d, math.degrees(b), (pose[0] + d * math.cos(h + b), pose[1] + d * math.sin(h + b))))
    return out


def _best(run, repeat):
    """(result of the last run, best wall seconds of ``repeat`` runs)."""
    best, res = math.inf, None
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        res = run()
        best = min(best, time.perf_counter() - t0)
    return res, best


def speed_figure(name, model, lib, targets, args):
    """Real-time factor and wall time per cycle of the swim alone and with the bag (see the module docstring)."""
    import shutil
    import tempfile
    from passive_swimmer_ros.navigation.navigate import navigate, navigate_to_bag, resolve_law
    tmp = tempfile.mkdtemp(prefix='bench_navigate_')
    count = [0]

    def bag_dir():
        count[0] += 1
        return os.path.join(tmp, f'bag{count[0]}')
    try:
        navigate(model, lib, targets[0][2], max_cycles=3, law=args.law)               # warm (first calls)
        for label, goals in (('every goal above', [g for _, _, g in targets]), ('goal (0.5, 0.5)', [(0.5, 0.5)])):
            res, alone = _best(lambda: [navigate(model, lib, g, max_cycles=args.max_cycles, law=args.law)
                                        for g in goals], args.repeat)
            _, bagged = _best(lambda: [navigate_to_bag(model, lib, g, bag_dir(), max_cycles=args.max_cycles,
                                                       law=args.law) for g in goals], args.repeat)
            swum = sum(r.time for r in res)
            cycles = sum(r.cycles for r in res)
            law = resolve_law(args.law, lib)
            print(f'  [speed, {name}, {law}, {label}] {swum:.1f} s swum in {cycles} cycles: swim alone '
                  f'{alone:.3f} s wall = {swum / alone:.0f}x real time ({alone / cycles * 1e3:.2f} ms per cycle); '
                  f'with the bag {bagged:.3f} s = {swum / bagged:.0f}x ({bagged / cycles * 1e3:.2f} ms per cycle); '
                  f'best of {args.repeat}, load {os.getloadavg()[0]:.1f}', flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--swimmers', default='purcell,tlink')
    ap.add_argument('--distances', default='0.3,1')
    ap.add_argument('--bearings', type=int, default=8)
    ap.add_argument('--errors', default='1,1:1.2,1.2:0.8,0.8', help='stiffness,drag-ratio scales, colon-separated')
    ap.add_argument('--max-cycles', type=int, default=1500)
    ap.add_argument('--law', default='auto', choices=('auto', 'pursuit', 'lookahead'),
                    help='feedback law (default auto: the body\'s, lookahead for the T-link, else pursuit)')
    ap.add_argument('--json', help='write every row to this JSON file')
    ap.add_argument('--speed-only', action='store_true', help='only the real-time factor figure')
    ap.add_argument('--no-speed', action='store_true', help='without the real-time factor figure')
    ap.add_argument('--repeat', type=int, default=3, help='runs of the speed figure (the best counts)')
    args = ap.parse_args(argv)
    from passive_swimmer_ros.navigation.library import shipped_library
    from passive_swimmer_ros.navigation.navigate import navigate, resolve_law
    from passive_swimmer_ros.navigation.pursuit import PurePursuit
    from passive_swimmer_ros.navigation.swim import SwitchingSwim
    rows = []
    for name in args.swimmers.split(','):
        lib = shipped_library(name)
        if lib is None:
            print(f'bench_navigate: no shipped library for {name}', file=sys.stderr)
            return 2
        model = lib.swimmer()
        law = resolve_law(args.law, lib)
        fa = min((f for f in lib.fully_actuated if f.get('eta')), key=lambda f: abs(f['kappa']))
        fa_epd = math.sqrt(lib.power_budget) / fa['eta']
        ref = SwitchingSwim(model, lib, lib.nearest(0.0))     # the body's centroid and heading at the start
        targets = goals([float(v) for v in args.distances.split(',')], args.bearings, PurePursuit(lib),
                        ref.frame_pose)
        print(f'{name}: kappa_max {lib.kappa_max:.4g} rad/BL, top speed {lib.top_speed:.5g} BL/s, fastest turn '
              f'{lib.max_turn_rate:.4g} rad/s, power {lib.power_budget:.4g}; fully actuated straight at that power: '
              f'energy per BL {fa_epd:.4g}')
        for err in ([] if args.speed_only else args.errors.split(':')):
            ks, kd = (float(v) for v in err.split(','))
            sim = model.scaled_stiffness(ks)
            sim = dataclasses.replace(sim, drag_ratio=sim.drag_ratio * kd)
            label = f'{law}, stiffness x{ks:g}, drag ratio x{kd:g}'
            res_rows = []
            wall0 = time.perf_counter()
            for d, b, g in targets:
                r = navigate(sim, lib, g, max_cycles=args.max_cycles, law=law)
                row = {'swimmer': name, 'model': label, 'distance': d, 'bearing_deg': b, 'goal': list(g),
                       **r.to_dict(), 'fully_actuated_energy_per_distance': fa_epd}
                res_rows.append(row)
                print(f'  [{label}] d {d:g} bearing {b:5.1f}: {"reached" if r.reached else "NOT reached"} '
                      f'error {r.final_error:.4f} BL, {r.cycles} cycles, {r.time:7.1f} s (lower bound '
                      f'{r.lower_bound_time:6.1f} s, x{r.time / r.lower_bound_time:.2f}), energy/BL '
                      f'{r.energy_per_distance:.4g} (x{r.energy_per_distance / fa_epd:.2f} fully actuated), '
                      f'{r.switches} switches, largest transient {r.max_transient:.2e} BL', flush=True)
            wall = time.perf_counter() - wall0
            ratio = np.array([r['time_over_lower_bound'] for r in res_rows])
            epd = np.array([r['energy_per_distance'] for r in res_rows])
            sim_s = sum(r['time'] for r in res_rows)
            reached = sum(r['reached'] for r in res_rows)
            print(f'  [{label}] reached {reached}/{len(res_rows)}; time / lower bound median {np.median(ratio):.2f}, '
                  f'worst {ratio.max():.2f}; energy per BL median {np.median(epd):.4g} (x{np.median(epd) / fa_epd:.2f} '
                  f'the fully actuated straight figure), worst {epd.max():.4g}; {sim_s:.0f} s swum in {wall:.1f} s '
                  f'wall = {sim_s / wall:.0f}x real time (load {os.getloadavg()[0]:.1f})', flush=True)
            rows += res_rows
        if not args.no_speed:
            speed_figure(name, model, lib, targets, args)
    if args.json:
        with open(args.json, 'w') as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
