"""Design sweeps on Dask: throughput with 1 and 2 workers, scheduling overhead, worker memory.

Workload: three-link (Purcell) passive speed optima, one per design (middle-link fraction on a
grid), exactly what `passive-swimmer sweep --vary link.2=... --objective speed` runs.
Prints: the in-process time per optimization (no Dask), designs per second with 1 and 2 local
workers and the parallel efficiency (goal >= 85 % on 2 cores), the per-task scheduling overhead
(no-op tasks, and 1-worker sweep vs in-process), the peak resident memory of each worker (goal
< 500 MB), and an estimate for 1e4 designs on a 100-core cluster.  The machine's load average is
printed first and last: other processes on the cores lower the parallel figures.
Run: ./run env python bench/bench_sweep.py [--designs N] [--fourier-order N]
"""
import argparse
import os
import resource
import time

import numpy as np

from passive_swimmer_ros.design.runner import dask_client, execute
from passive_swimmer_ros.design.space import point_key
from passive_swimmer_ros.design.store import ResultStore
from passive_swimmer_ros.design.task import Task, run_task
from passive_swimmer_ros.physics import make_swimmer


def _noop(i):
    return {'i': i}


def _peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def tasks_for(base, n, settings):
    pts = [{'link.2': round(float(v), 12)} for v in np.linspace(0.2, 0.6, n)]
    d = base.describe()
    return [Task(point_key(d, p, settings, 'speed'), base, p, 'speed', settings) for p in pts]


def timed_sweep(client, tasks):
    rows = []
    t0 = time.perf_counter()
    execute(client, tasks, lambda r: r is not None and rows.append(r))
    wall = time.perf_counter() - t0
    assert len(rows) == len(tasks) and all(r['status'] == 'ok' for r in rows), [r['reason'] for r in rows]
    return wall, rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--designs', type=int, default=12)
    ap.add_argument('--fourier-order', type=int, default=2)
    ap.add_argument('--waypoints', type=int, default=48)
    ap.add_argument('--noop-tasks', type=int, default=2000)
    a = ap.parse_args()
    print(f'load average at start: {" ".join(f"{v:.2f}" for v in os.getloadavg())} on {os.cpu_count()} cores')
    base = make_swimmer('purcell')
    settings = dict(fourier_order=a.fourier_order, joint_limit=2.0, frame='com-mean', waypoints=a.waypoints,
                    max_iterations=200)
    tasks = tasks_for(base, a.designs, settings)
    print(f'workload: {a.designs} Purcell speed optima (link.2 = 0.2..0.6), fourier order {a.fourier_order}, '
          f'{a.waypoints} waypoints')

    # in-process reference (no Dask)
    t0, c0 = time.perf_counter(), time.process_time()
    serial = [run_task(t) for t in tasks]
    serial_wall, serial_cpu = time.perf_counter() - t0, time.process_time() - c0
    per_task = serial_wall / len(tasks)
    print(f'in-process: {serial_wall:.2f} s wall, {serial_cpu:.2f} s CPU -> {per_task:.3f} s wall and '
          f'{serial_cpu / len(tasks):.3f} s CPU per optimization')

    rates, peak, share = {}, {}, {}
    for n in (1, 2):
        with dask_client(workers=n) as client:
            warm = [Task(t.key + f'-warm{n}', t.base, t.point, t.objective, t.settings) for t in tasks[:n]]
            timed_sweep(client, warm)                 # warm the workers (imports) before timing
            wall, rows = timed_sweep(client, tasks)
            rates[n] = len(tasks) / wall
            # the same numbers as in-process (the optimization is deterministic)
            ref = {r['key']: r['speed'] for r in serial}
            assert all(abs(r['speed'] - ref[r['key']]) <= 1e-12 * abs(ref[r['key']]) for r in rows)
            cpu = sum(r['cpu_time'] for r in rows)
            share[n] = cpu / (wall * n)
            print(f'{n} worker(s): {wall:.2f} s -> {rates[n]:.3f} designs/s; the workers got {100 * share[n]:.0f} % '
                  f'of {n} core(s) ({cpu:.1f} CPU s in tasks)')
            if n == 1:
                overhead_1 = (wall - serial_wall) / len(tasks)
            if n == 2:
                t0 = time.perf_counter()
                futs = client.map(_noop, range(a.noop_tasks), pure=False)
                client.gather(futs)
                noop = (time.perf_counter() - t0) / a.noop_tasks
                del futs
            peak[n] = client.run(_peak_rss_mb)
    eff = rates[2] / (2 * rates[1])
    print(f'parallel efficiency on 2 workers: {100 * eff:.1f} % (goal >= 85 %); busy share of their cores: '
          f'{100 * share[1]:.0f} % (1 worker), {100 * share[2]:.0f} % (2 workers): time not spent in tasks is other '
          'processes on the cores, scheduling and the tail')
    print(f'scheduling overhead: {1e3 * noop:.2f} ms per no-op task (2 workers, {a.noop_tasks} tasks); '
          f'1-worker sweep vs in-process: {1e3 * overhead_1:+.1f} ms per optimization')
    worst = max(max(v.values()) for v in peak.values())
    print('peak worker memory (RSS): ' + '; '.join(
        f'{n} worker(s): ' + ', '.join(f'{v:.0f} MB' for v in peak[n].values()) for n in peak)
        + f' (goal < 500 MB: {"met" if worst < 500 else "NOT met"})')

    # commit cost of results (client side)
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        store = ResultStore(os.path.join(tmp, 'sw'))
        store.open({'base': base.describe(), 'settings': settings, 'varied': ['link.2'], 'objectives': ['speed']})
        rows64 = (serial * (64 // len(serial) + 1))[:64]
        t0 = time.perf_counter()
        for _ in range(10):
            store.write(rows64)
        commit = (time.perf_counter() - t0) / 640
    print(f'commit: {1e3 * commit:.3f} ms per result row (64-row atomic Parquet parts, fsync)')

    # estimate: 1e4 designs on 100 cores
    n_designs, cores = 10_000, 100
    cpu_task = serial_cpu / len(tasks)
    t_ideal = n_designs * cpu_task / cores
    t_est = n_designs * cpu_task / (cores * max(eff, 1e-3)) + cpu_task
    sched_rate = 1.0 / noop
    need_rate = cores / cpu_task
    limits = []
    if need_rate > 0.5 * sched_rate:
        limits.append(f'the scheduler: {need_rate:.0f} tasks/s needed, {sched_rate:.0f} tasks/s measured here '
                      '(its own process shares these 2 cores with the workers; batch several designs per task '
                      'to cut the rate)')
    if need_rate * commit > 0.5:
        limits.append(f'the client commits: {need_rate * commit:.2f} s of Parquet writes per second')
    limits.append('the per-design optimization time itself (fourier order; efficiency continuation costs more) and '
                  'the tail of the slowest designs (one task length at the end)')
    print(f'estimate, 1e4 designs x 1 objective on 100 cores: {t_ideal / 60:.1f} min of pure computation '
          f'({cpu_task:.2f} CPU s each); with the measured parallel efficiency and one task of tail: '
          f'{t_est / 60:.1f} min. Needs {need_rate:.0f} tasks/s from the scheduler (measured {sched_rate:.0f}) and '
          f'{need_rate * commit * 1e3:.0f} ms/s of client commits. Limited by: ' + '; '.join(limits) + '.')
    print(f'load average at end: {" ".join(f"{v:.2f}" for v in os.getloadavg())}')


if __name__ == '__main__':
    main()
