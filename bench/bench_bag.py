#!/usr/bin/env python3
"""Benchmark: sustained recording of sensor_msgs/JointState from another process on loopback.

Prints, in one run on this machine:

1. the ceiling: how fast one Python process publishes serialized JointState messages (raw
   CDR bytes, ``Publisher.publish(bytes)``) with the recorder subscribed and the publisher
   unthrottled, and what the recorder kept of that flood;
2. sustained recording at fixed rates (default 20k, 30k, 40k messages/s, 100k messages
   each): messages published, recorded, lost (gaps in the numbered stream), duplicates, and
   MB/s written to the bag.

Every process runs with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and its own ROS_DOMAIN_ID.
Publisher QoS: RELIABLE, KEEP_LAST 1000 (the simulator's joint_states QoS).

The recorder uses its own receive profile (passive_swimmer_ros/dds_profile.py: its readers on
one loopback UDP locator with a large socket buffer) unless ``--recorder-profile none`` (rmw's
transports) or a ``--transport`` profile is given to it; ``--recorder-nice N`` runs it under
``nice -n N``.

Where the loss is made: ``gaps`` counts the runs of missing numbers and ``gap len`` gives the
median and largest run.  ``--queue-depth`` changes the recorder's subscription depth (rules the
reader history in or out), ``--transport`` the Fast DDS transports of both processes through a
generated XML profile (``default``: rmw's; ``recorder-udp``: the recorder's own profile, given
explicitly; ``shm-big``: the package's profile,
passive_swimmer_ros/dds_profile.py: shared memory with a 16384-message port queue and a 16 MB
segment plus loopback UDP; ``udp``: loopback UDP only), ``--transport-for`` which processes get it,
and ``--publisher-depth``
the publisher's KEEP_LAST depth (how far back the reliable protocol can repair).

    python bench/bench_bag.py [--rates 20000,30000,40000] [--count 100000] [--compression none]
                              [--queue-depth N] [--transport default|recorder-udp|shm-big|udp] [--publisher-depth N]
                              [--recorder-profile own|none] [--recorder-nice N]
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]   # the repository root = the package
sys.path[:0] = [str(ROOT), str(ROOT / 'test')]      # the package, and the tests' loadgen and helpers


def ros_env(domain: int) -> dict:
    env = dict(os.environ)
    ament = [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in ament:
        ament.insert(0, sys.prefix)
    env.update(AMENT_PREFIX_PATH=os.pathsep.join(ament), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


TRANSPORTS = {
    'shm-big': '',        # the package's profile: passive_swimmer_ros/dds_profile.py
    'recorder-udp': '',   # the recorder's readers on one loopback UDP locator (dds_profile.recorder_udp_profile)
    'udp': '''<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_lo</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="bench_bag" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>udp_lo</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
''',
}


def transport_profile(kind: str, workdir: Path) -> Path | None:
    """A Fast DDS XML profile file for ``kind`` (None: rmw's own transports)."""
    if kind == 'default':
        return None
    if kind == 'shm-big':
        from passive_swimmer_ros.dds_profile import write_profile
        return write_profile(workdir)
    if kind == 'recorder-udp':
        from passive_swimmer_ros.dds_profile import free_udp_port, recorder_udp_profile, write_profile
        return write_profile(workdir, recorder_udp_profile(free_udp_port()), 'recorder_udp')
    from passive_swimmer_ros.dds_profile import write_profile
    return write_profile(workdir, TRANSPORTS[kind], kind)


def gap_runs(seen: set[int], published: int) -> list[int]:
    """Lengths of the runs of missing numbers in 0 .. published-1."""
    runs, run = [], 0
    for i in range(published):
        if i in seen:
            if run:
                runs.append(run)
            run = 0
        else:
            run += 1
    if run:
        runs.append(run)
    return runs


def run_case(rate: float, count: int, domain: int, workdir: Path, compression: str,
             queue_depth: int | None, profile: Path | None = None, publisher_depth: int = 1000,
             profile_for: str = 'both', recorder_nice: int = 0, recorder_profile: str = 'own') -> dict:
    """One recorder + one loadgen; returns the figures."""
    from loadgen import stamp_index

    from passive_swimmer_ros.bag.reader import BagReader

    env = ros_env(domain)
    recorder_env = dict(env)
    if recorder_profile == 'none':
        recorder_env['PASSIVE_SWIMMER_RECORDER_PROFILE'] = 'none'
    if profile is not None:
        with_profile = dict(env, FASTRTPS_DEFAULT_PROFILES_FILE=str(profile),
                            FASTDDS_DEFAULT_PROFILES_FILE=str(profile))
        if profile_for in ('both', 'recorder'):
            recorder_env = with_profile
        if profile_for in ('both', 'publisher'):
            env = with_profile
    bag_dir = workdir / f'bench_{int(rate)}_{domain}'
    recorder = subprocess.Popen(
        (['nice', '-n', str(recorder_nice)] if recorder_nice else [])
        + [sys.executable, '-m', 'passive_swimmer_ros.nodes.bag_recorder', '-o', str(bag_dir),
         '--compression', compression, 'joint_states']
        + (['--queue-depth', str(queue_depth)] if queue_depth else []),
        env=recorder_env, cwd=str(ROOT), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        loadgen = subprocess.run(
            [sys.executable, str(ROOT / 'test' / 'loadgen.py'), '--topic', 'joint_states',
             '--count', str(count), '--rate', str(rate), '--depth', str(publisher_depth), '--wait-timeout', '60'],
            env=env, cwd=str(ROOT), capture_output=True, text=True, timeout=600)
        done = [line for line in loadgen.stdout.splitlines() if line.startswith('DONE')]
        if loadgen.returncode != 0 or not done:
            raise RuntimeError(f'loadgen failed: {loadgen.stdout}{loadgen.stderr}')
        _, published, seconds, pub_rate = done[0].split()
        recorder.send_signal(signal.SIGINT)
        out, _ = recorder.communicate(timeout=60)
        if recorder.returncode != 0:
            raise RuntimeError(f'recorder failed ({recorder.returncode}): {out}')
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
    with BagReader(bag_dir) as bag:
        times, indices = [], []
        for msg in bag.messages(topics=['/joint_states']):
            times.append(msg.log_time)
            indices.append(stamp_index(msg.data))
        size = bag.size
    seen = set(indices)
    runs = sorted(gap_runs(seen, int(published)))
    span = (times[-1] - times[0]) / 1e9 if len(times) > 1 else float('nan')
    shutil.rmtree(bag_dir, ignore_errors=True)
    return {'target': rate, 'published': int(published), 'publish_s': float(seconds),
            'publish_rate': float(pub_rate), 'recorded': len(indices),
            'lost': int(published) - len(seen), 'duplicates': len(indices) - len(seen),
            'gaps': len(runs), 'gap_median': runs[len(runs) // 2] if runs else 0,
            'gap_max': runs[-1] if runs else 0,
            'record_rate': len(indices) / span if span == span and span > 0 else float('nan'),
            'mb': size / 1e6, 'mb_per_s': size / 1e6 / span if span == span and span > 0 else float('nan')}


def main() -> int:
    from ros_helpers import new_domain
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--rates', default='20000,30000,40000')
    parser.add_argument('--count', type=int, default=100_000)
    parser.add_argument('--compression', choices=('none', 'zstd'), default='none')
    parser.add_argument('--queue-depth', type=int, default=None,
                        help="recorder's subscription depth (default: the recorder's default)")
    parser.add_argument('--transport', choices=('default', *TRANSPORTS), default='default',
                        help='Fast DDS transports of both processes (see above)')
    parser.add_argument('--transport-for', choices=('both', 'recorder', 'publisher'), default='both',
                        help='which processes get --transport')
    parser.add_argument('--publisher-depth', type=int, default=1000, help="publisher's KEEP_LAST depth")
    parser.add_argument('--recorder-nice', type=int, default=0,
                        help="run the recorder under 'nice -n N' (negative: ahead of other processes; needs the "
                             "privilege to raise a priority)")
    parser.add_argument('--recorder-profile', choices=('own', 'none'), default='own',
                        help="the recorder's own receive profile (default; dds_profile.py) or none (rmw's "
                             "transports); a --transport profile given to the recorder replaces it")
    parser.add_argument('--no-ceiling', action='store_true', help='skip the flood case')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID of every case (default: one claimed per case from the tests\' range)')
    args = parser.parse_args()
    rates = [float(r) for r in args.rates.split(',') if r.strip()]
    workdir = Path(tempfile.mkdtemp(prefix='bench_bag_'))
    profile = transport_profile(args.transport, workdir)
    print(f'bench_bag: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}, '
          f'compression {args.compression}, JointState of 2 joints (~150 bytes CDR), transport '
          f'{args.transport} ({args.transport_for}), recorder profile {args.recorder_profile}, '
          f'recorder queue_depth {args.queue_depth or "default"}, '
          f'publisher depth {args.publisher_depth}'
          + (f', recorder nice {args.recorder_nice}' if args.recorder_nice else ''))
    print(f'{"case":>16} {"published":>9} {"pub msg/s":>10} {"recorded":>9} {"lost":>5} {"dup":>4} '
          f'{"rec msg/s":>10} {"MB":>7} {"MB/s":>6} {"gaps":>5} {"gap len":>9}')
    ok = True
    offered = False           # did a case actually offer >= 20000 msg/s?
    try:
        cases = ([] if args.no_ceiling else [('ceiling (flood)', 0.0)]) + [(f'{r / 1000:g}k msg/s', r)
                                                                          for r in rates]
        for label, rate in cases:
            domain = args.domain if args.domain is not None else new_domain()
            r = run_case(rate, args.count, domain, workdir, args.compression, args.queue_depth, profile,
                         args.publisher_depth, args.transport_for, args.recorder_nice, args.recorder_profile)
            gap_len = f'{r["gap_median"]}/{r["gap_max"]}' if r['gaps'] else '-'
            print(f'{label:>16} {r["published"]:>9} {r["publish_rate"]:>10.0f} {r["recorded"]:>9} '
                  f'{r["lost"]:>5} {r["duplicates"]:>4} {r["record_rate"]:>10.0f} {r["mb"]:>7.2f} '
                  f'{r["mb_per_s"]:>6.2f} {r["gaps"]:>5} {gap_len:>9}', flush=True)
            if rate and rate <= 20000 and (r['lost'] or r['duplicates']):
                ok = False
            if (not rate or rate >= 20000) and r['publish_rate'] >= 0.98 * 20000 and not (r['lost'] or r['duplicates']):
                offered = True
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    print('ceiling: one publisher process flat out (its rate is the most this machine can offer); '
          'lost = published - distinct recorded; gap len = median/largest run of missing numbers')
    if ok and offered:
        print('target met: >= 20000 msg/s recorded with zero loss')
    elif ok:
        print('target not shown: no loss, but the publisher did not reach 20000 msg/s on this machine now '
              '(see the load average)')
    else:
        print('target NOT met at 20000 msg/s')
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
