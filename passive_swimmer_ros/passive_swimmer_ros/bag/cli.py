"""``passive-swimmer`` subcommands of the bag tools (no ROS graph needed, no rclpy).

* ``bag info DIR|FILE.mcap [--json]``: topics, types, QoS, counts, duration, size, files;
* ``bag repair DIR [--keep-original] [--json]``: make a killed recording a valid bag again;
* ``analyze DIR|FILE.mcap [--png FILE] [--json] [--skip-cycles N] [--joint-states T] ...``:
  cycle-by-cycle speed, power, energy, efficiency vs the optimizer's recorded summary.

``passive_swimmer_ros.cli`` calls :func:`register`; ``python -m passive_swimmer_ros.bag.cli``
runs the same commands alone.  Errors: one line on stderr, exit code 2 (bad input) or 1.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import datetime, timezone
from typing import Any

from .errors import BagError

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2


def _print_json(data: Any) -> None:
    print(json.dumps(data, indent=2, default=_json_default, allow_nan=True))


def _json_default(value):
    if hasattr(value, 'tolist'):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return str(value)


def _fail(message: str, code: int = EXIT_USAGE) -> int:
    print(f'passive-swimmer: error: {message}', file=sys.stderr)
    return code


# ---------------------------------------------------------------------------------- bag info
def bag_info(path: str) -> dict[str, Any]:
    """Everything ``bag info`` shows, as a JSON-ready dict."""
    from .reader import BagReader
    with BagReader(path) as bag:
        topics = [{'name': t.name, 'type': t.type, 'count': n, 'serialization_format': t.serialization_format,
                   'latched': t.latched, 'type_description_hash': t.type_description_hash,
                   'offered_qos_profiles': [p.to_dict() for p in t.offered_qos_profiles]}
                  for t, n in bag.topics]
        rosbag2 = bag.metadata
        return {
            'path': str(bag.path), 'storage_identifier': 'mcap',
            'ros_distro': rosbag2.ros_distro if rosbag2 else None,
            'custom_data': rosbag2.custom_data if rosbag2 else None,
            'compression': bag.compression, 'message_count': bag.message_count,
            'start_time_ns': bag.start_time, 'end_time_ns': bag.end_time, 'duration_s': bag.duration / 1e9,
            'size_bytes': bag.size,
            'files': [{'path': f.path.name, 'size_bytes': f.size, 'message_count': f.message_count,
                       'chunks': f.chunk_count, 'duration_s': (f.end_time - f.start_time) / 1e9}
                      for f in bag.file_summaries],
            'topics': topics,
        }


def _iso(ns: int) -> str:
    if not ns:
        return '-'
    return datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).astimezone().isoformat(timespec='milliseconds')


def format_info(info: dict[str, Any]) -> str:
    lines = [f'bag:         {info["path"]}',
             f'storage:     mcap, compression {info["compression"]}'
             + (f', ROS {info["ros_distro"]}' if info.get('ros_distro') else ''),
             f'files:       {len(info["files"])}, {info["size_bytes"] / 1e6:.3f} MB',
             f'duration:    {info["duration_s"]:.3f} s',
             f'start:       {_iso(info["start_time_ns"])}',
             f'end:         {_iso(info["end_time_ns"])}',
             f'messages:    {info["message_count"]}',
             'topics:']
    width = max([len(t['name']) for t in info['topics']] + [5])
    type_width = max([len(t['type']) for t in info['topics']] + [4])
    for t in info['topics']:
        qos = t['offered_qos_profiles']
        policy = f'{qos[0]["reliability"]}, {qos[0]["durability"]}' if qos else 'qos unknown'
        lines.append(f'  {t["name"]:<{width}}  {t["type"]:<{type_width}}  {t["count"]:>9} msgs  '
                     f'({policy}{", latched" if t["latched"] else ""})')
    if len(info['files']) > 1:
        lines.append('files:')
        for f in info['files']:
            lines.append(f'  {f["path"]}  {f["message_count"]} msgs  {f["size_bytes"] / 1e6:.3f} MB')
    return '\n'.join(lines)


def cmd_info(args: argparse.Namespace) -> int:
    try:
        info = bag_info(args.bag)
    except BagError as exc:
        return _fail(str(exc))
    if args.json:
        _print_json(info)
    else:
        print(format_info(info))
    return EXIT_OK


# ---------------------------------------------------------------------------------- bag repair
def cmd_repair(args: argparse.Namespace) -> int:
    from .repair import repair_bag
    try:
        report = repair_bag(args.bag, keep_original=args.keep_original)
    except BagError as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f'cannot repair {args.bag}: {exc}', EXIT_FAILURE)
    if args.json:
        _print_json(report.to_dict())
        return EXIT_OK
    for f in report.files:
        if f.status == 'intact':
            print(f'{f.name}: intact, {f.message_count} messages')
        else:
            print(f'{f.name}: repaired, kept {f.message_count} messages, dropped {f.dropped_bytes} '
                  f'bytes ({f.problem})')
    print(f'metadata.yaml: {"unchanged" if report.metadata_status == "kept" else "written"}; '
          f'{report.message_count} messages in {len(report.files)} file(s)')
    if not report.changed:
        print(f'{args.bag} was already a valid bag')
    return EXIT_OK


# ---------------------------------------------------------------------------------- analyze
def cmd_analyze(args: argparse.Namespace) -> int:
    from passive_swimmer_ros.analysis.recorded import RecordedSwimError, analyze_bag, format_report, plot
    try:
        result = analyze_bag(args.bag, joint_states=args.joint_states, pose=args.pose,
                             summary=args.summary, skip_cycles=args.skip_cycles,
                             keep_series=True)
        png = plot(result, args.png) if args.png else None
    except (BagError, RecordedSwimError) as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f'cannot write {args.png}: {exc.strerror or exc}', EXIT_FAILURE)
    if args.json:
        data = result.to_dict()
        data['png'] = str(png) if png else None
        _print_json(data)
    else:
        print(format_report(result))
        if png:
            print(f'figure: {png}')
    return EXIT_OK


# ---------------------------------------------------------------------------------- wiring
def register(subparsers) -> None:
    """Add ``bag info``, ``bag repair`` and ``analyze`` to the passive-swimmer CLI."""
    bag = subparsers.add_parser('bag', help='inspect or repair a recorded rosbag2 (MCAP) bag',
                                description='Inspect or repair rosbag2 (Jazzy, MCAP) bags.')
    bag_sub = bag.add_subparsers(dest='bag_command', metavar='{info,repair}')
    bag_sub.required = True
    info = bag_sub.add_parser('info', help='topics, types, counts, duration, size of a bag',
                              description='Show what a bag (directory or .mcap file) contains.')
    info.add_argument('bag', metavar='DIR', help='bag directory or .mcap file')
    info.add_argument('--json', action='store_true', help='machine-readable output')
    info.set_defaults(func=cmd_info)
    repair = bag_sub.add_parser('repair', help='rebuild a valid bag from a killed recording',
                                description='Keep every complete chunk of a recording that was '
                                            'killed, rebuild the MCAP summaries and metadata.yaml.')
    repair.add_argument('bag', metavar='DIR', help='bag directory')
    repair.add_argument('--keep-original', action='store_true',
                        help='keep each damaged file as <file>.orig')
    repair.add_argument('--json', action='store_true', help='machine-readable output')
    repair.set_defaults(func=cmd_repair)

    analyze = subparsers.add_parser(
        'analyze', help='cycle-by-cycle speed, power, energy and efficiency of a recorded swim',
        description='Analyse the joint_states and pose recorded in a bag, cycle by cycle, and '
                    "compare with the optimizer's recorded summary.")
    analyze.add_argument('bag', metavar='DIR', help='bag directory or .mcap file')
    analyze.add_argument('--png', metavar='FILE', help='write the figure (path, gait, power) here')
    analyze.add_argument('--json', action='store_true', help='machine-readable output')
    analyze.add_argument('--skip-cycles', type=int, default=1, metavar='N',
                         help='complete cycles left out at the start (gait blend); default 1')
    analyze.add_argument('--joint-states', metavar='TOPIC', help='default: the .../joint_states topic')
    analyze.add_argument('--pose', metavar='TOPIC', help='default: the .../pose topic')
    analyze.add_argument('--summary', metavar='TOPIC', help='default: the .../summary topic, if any')
    analyze.set_defaults(func=cmd_analyze)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='passive-swimmer', description='Bag tools of passive_swimmer_ros.')
    register(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return _fail('interrupted', 130)


if __name__ == '__main__':
    sys.exit(main())
