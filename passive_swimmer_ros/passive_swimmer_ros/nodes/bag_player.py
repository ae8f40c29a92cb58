"""bag_player: replay a rosbag2 MCAP bag (directory or single .mcap) with its timing and QoS.

Usage (flags and ``--ros-args -p`` parameters may be mixed; a flag wins)::

    bag_player BAG [--rate R] [--loop] [--start-offset S] [--topics T ...] [--clock [HZ]]
               [--wait-for-subscribers] [--delay S] [--stay] [--ros-args -p bag:=DIR ...]

Parameters (read-only):
  bag                   bag directory (with metadata.yaml) or one .mcap file
  rate                  playback speed factor (1 = recorded timing; 0 = as fast as possible)
  loop                  start again at the end
  start_offset          seconds into the bag at which playback starts
  topics                topics to play (recorded names; relative names get a leading '/')
  publish_clock         publish rosgraph_msgs/Clock on /clock with the bag's (recorded) time
  clock_frequency       Hz of /clock messages
  wait_for_subscribers  before playing, wait until every played topic has a subscriber
  delay                 seconds to wait after creating the publishers, before playing
  exit_at_end           exit when playback ends (false: keep the publishers, latched topics
                        included, until Ctrl-C)
  queue_depth           KEEP_LAST depth of the (volatile) publishers; latched topics get 1

Messages are published as the recorded CDR bytes (``Publisher.publish(bytes)``: no
deserialisation), in recorded log-time order, at ``log_time / rate`` after the start.  Each
topic's publisher uses the QoS recorded in the bag (rosbag2's rule: the offered profile if all
recorded publishers agreed; TRANSIENT_LOCAL topics are republished latched).
"""
from __future__ import annotations

import argparse
import sys
import threading
import time

from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.parameter import Parameter
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from passive_swimmer_ros.bag.errors import BagError
from passive_swimmer_ros.bag.reader import BagReader
from passive_swimmer_ros.bag.ros_interop import describe_qos, import_message_type, playback_qos
from passive_swimmer_ros.nodes.qos import LATCHED_QOS
from passive_swimmer_ros.nodes.ros_parameters import ParameterSet
from passive_swimmer_ros.nodes.runner import RunnableNode, StartupError, run_node
from passive_swimmer_ros.parameters import ParamSpec

NODE_NAME = 'bag_player'
MAX_SLEEP = 0.05            # s: the longest sleep, so stop requests are served promptly
ACK_TIMEOUT = 5.0           # s to wait at the end for reliable subscribers to acknowledge

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('bag', '', 'Bag directory (with metadata.yaml) or single .mcap file to play.', 'string',
              read_only=True),
    ParamSpec('rate', 1.0, 'Playback speed factor: 1 = recorded timing, 2 = twice as fast, '
              '0 = as fast as possible.', 'double', lo=0.0, hi=1e6, read_only=True),
    ParamSpec('loop', False, 'Start again from the beginning when the bag ends.', 'bool', read_only=True),
    ParamSpec('start_offset', 0.0, 'Seconds into the bag at which playback starts.', 'double',
              lo=0.0, hi=1e9, read_only=True),
    ParamSpec('publish_clock', False, 'Publish /clock (rosgraph_msgs/Clock) with the recorded time.',
              'bool', read_only=True),
    ParamSpec('clock_frequency', 100.0, 'Frequency of /clock messages (Hz).', 'double', lo=0.1, hi=10000.0,
              read_only=True),
    ParamSpec('wait_for_subscribers', False, 'Before playing, wait until every played topic has at '
              'least one subscriber.', 'bool', read_only=True),
    ParamSpec('delay', 0.0, 'Seconds between creating the publishers and the first message.', 'double',
              lo=0.0, hi=3600.0, read_only=True),
    ParamSpec('exit_at_end', True, 'Exit when playback ends (false: keep publishing nothing but keep '
              'the publishers, latched ones included, until Ctrl-C).', 'bool', read_only=True),
    ParamSpec('queue_depth', 1000, 'KEEP_LAST depth of the volatile publishers (latched: 1).', 'int',
              lo=1, hi=1_000_000, read_only=True),
)


class BagPlayer(RunnableNode):
    """The player node; :meth:`play` replays until the end (or a stop)."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self._params = ParameterSet(self, PARAMS)
        v = self._params.values
        topics_param = self.declare_parameter(
            'topics', Parameter.Type.STRING_ARRAY,
            ParameterDescriptor(name='topics', type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
                                description='Recorded topics to play; empty = all.'))
        if not v['bag']:
            raise StartupError('no bag given: pass BAG (or -p bag:=DIR)')
        try:
            self.reader = BagReader(v['bag'])
        except BagError as exc:
            raise StartupError(str(exc)) from None
        length = (self.reader.end_time - self.reader.start_time) / 1e9
        if v['start_offset'] > length:
            self.reader.close()
            raise StartupError(f"start_offset {v['start_offset']:g} s is beyond the end of the bag "
                               f"({length:.6g} s long): nothing to play")
        self._players = {}
        wanted = [t if t.startswith('/') else '/' + t for t in (topics_param.value or []) if t.strip()]
        recorded = {t.name: t for t, _ in self.reader.topics}
        unknown = [t for t in wanted if t not in recorded]
        if unknown:
            self.reader.close()
            raise StartupError(f'topics not in the bag: {", ".join(unknown)} '
                               f'(recorded: {", ".join(recorded) or "none"})')
        selected = wanted or list(recorded)
        if v['publish_clock'] and '/clock' in selected:
            self.get_logger().warning('publish_clock is set: the recorded /clock is not played')
            selected.remove('/clock')
        for name in selected:
            topic = recorded[name]
            try:
                msg_class = import_message_type(topic.type)
            except BagError as exc:
                if wanted:
                    self.reader.close()
                    raise StartupError(f'cannot play {name}: {exc}') from None
                self.get_logger().warning(f'not playing {name}: {exc}')
                continue
            qos = playback_qos(topic.offered_qos_profiles, 1 if topic.latched else v['queue_depth'])
            self._players[name] = self.create_publisher(msg_class, name, qos)
            self.get_logger().info(f'publishing {name} [{topic.type}] ({describe_qos(qos)})')
        if not self._players:
            self.reader.close()
            raise StartupError(f'nothing to play in {v["bag"]}')
        self._clock_publisher = self.create_publisher(Clock, '/clock', LATCHED_QOS) if v['publish_clock'] else None
        self.played = 0

    # ------------------------------------------------------------------ playback
    @property
    def stopped(self) -> bool:
        return self.stop_event.is_set()

    def _publish_clock(self, bag_time_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_time_ns), 1_000_000_000)
        self._clock_publisher.publish(msg)

    def wait_for_subscribers(self) -> bool:
        """Block until every publisher has a subscriber (False if stopped first)."""
        logged = False
        while not self.stopped:
            missing = [n for n, p in self._players.items() if p.get_subscription_count() == 0]
            if not missing:
                return True
            if not logged:
                self.get_logger().info(f'waiting for subscribers on {", ".join(missing)}')
                logged = True
            self.stop_event.wait(0.05)
        return False

    def play(self) -> None:
        """Play (and loop) as the parameters say; returns at the end or on a stop."""
        v = self._params.values
        if v['wait_for_subscribers'] and not self.wait_for_subscribers():
            return
        if v['delay'] > 0 and self.stop_event.wait(v['delay']):
            return
        start = self.reader.start_time + int(round(v['start_offset'] * 1e9))
        duration = max(0, self.reader.end_time - start)
        self.get_logger().info(
            f'playing {self.reader.path}: {len(self._players)} topics, {duration / 1e9:.3f} s '
            f'from offset {v["start_offset"]:g} s at rate {v["rate"]:g}{", looping" if v["loop"] else ""}')
        while not self.stopped:
            begun = time.monotonic()
            n = self._play_once(start, v['rate'], v['clock_frequency'])
            self.played += n
            self.get_logger().info(f'played {n} messages in {time.monotonic() - begun:.3f} s')
            if not v['loop'] or n == 0:
                break
        if not self.stopped:          # a stop (signal) must end within the runner's grace
            self._wait_for_acks()

    def _play_once(self, start: int, rate: float, clock_hz: float) -> int:
        players = self._players
        clock_period = 1.0 / clock_hz
        wall0 = time.monotonic()
        next_clock = wall0
        count = 0
        if self._clock_publisher is not None:
            self._publish_clock(start)
            next_clock += clock_period
        for msg in self.reader.messages(topics=list(players), start_time=start):
            if rate > 0:
                target = wall0 + (msg.log_time - start) / 1e9 / rate
                while True:
                    now = time.monotonic()
                    if self._clock_publisher is not None and now >= next_clock:
                        self._publish_clock(start + int((now - wall0) * rate * 1e9))
                        next_clock = now + clock_period
                    if now >= target or self.stopped:
                        break
                    wake = min(target, next_clock) if self._clock_publisher is not None else target
                    time.sleep(min(max(wake - now, 0.0), MAX_SLEEP))
            elif self._clock_publisher is not None and time.monotonic() >= next_clock:
                self._publish_clock(msg.log_time)
                next_clock = time.monotonic() + clock_period
            if self.stopped:
                break
            players[msg.topic].publish(msg.data)
            count += 1
        return count

    def _wait_for_acks(self) -> None:
        deadline = time.monotonic() + ACK_TIMEOUT
        for publisher in self._players.values():
            if publisher.qos_profile.reliability != ReliabilityPolicy.RELIABLE:
                continue
            left = deadline - time.monotonic()
            if left <= 0 or not publisher.wait_for_all_acked(Duration(seconds=left)):
                self.get_logger().warning(f'{publisher.topic_name}: not every subscriber acknowledged '
                                          f'all messages within {ACK_TIMEOUT:g} s')

    @property
    def exit_at_end(self) -> bool:
        return self._params.values['exit_at_end']

    def idle(self) -> None:
        """Keep the publishers (latched topics) alive until a stop."""
        self.get_logger().info('playback finished; keeping the publishers until Ctrl-C')
        while not self.stop_event.wait(0.1):
            pass

    def close(self) -> None:
        self.reader.close()


# ---------------------------------------------------------------------------------- command line
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog=NODE_NAME, formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Replay a rosbag2 MCAP bag with its recorded timing and QoS.',
        epilog='Also accepts --ros-args (e.g. -r /joint_states:=/replayed -p rate:=2.0); a flag '
               'given here wins over the same -p parameter.\n\nParameters:\n'
               + '\n'.join(f'  {s.name}: {s.description}' for s in PARAMS)
               + '\n  topics: recorded topics to play; empty = all.')
    parser.add_argument('bag', nargs='?', help='bag directory or .mcap file')
    parser.add_argument('-r', '--rate', type=float)
    parser.add_argument('-l', '--loop', action='store_true', default=None)
    parser.add_argument('--start-offset', type=float, metavar='SECONDS')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC')
    parser.add_argument('--clock', nargs='?', type=float, const=0.0, metavar='HZ',
                        help='publish /clock (optionally at HZ)')
    parser.add_argument('--wait-for-subscribers', action='store_true', default=None)
    parser.add_argument('--delay', type=float, metavar='SECONDS')
    parser.add_argument('--stay', action='store_true', help='do not exit at the end (exit_at_end false)')
    parser.add_argument('--queue-depth', type=int, metavar='N')
    return parser


def overrides_from_cli(args: argparse.Namespace) -> list[Parameter]:
    out = []
    if args.bag:
        out.append(Parameter('bag', value=args.bag))
    if args.topics:
        out.append(Parameter('topics', Parameter.Type.STRING_ARRAY, list(args.topics)))
    if args.clock is not None:
        out.append(Parameter('publish_clock', value=True))
        if args.clock > 0:
            out.append(Parameter('clock_frequency', value=float(args.clock)))
    if args.stay:
        out.append(Parameter('exit_at_end', value=False))
    for name in ('rate', 'loop', 'start_offset', 'wait_for_subscribers', 'delay', 'queue_depth'):
        value = getattr(args, name)
        if value is not None:
            out.append(Parameter(name, value=value))
    return out


def _play(node: BagPlayer, executor) -> None:
    """The player's work: callbacks in a thread, playback in the main thread."""
    spinner = threading.Thread(target=_spin, args=(executor,), daemon=True)
    spinner.start()
    try:
        node.play()
        if not node.stopped and not node.exit_at_end:
            node.idle()
    finally:            # the spinner leaves the executor before the node is destroyed
        executor.shutdown(timeout_sec=1.0)
        spinner.join(timeout=1.0)


def main(args: list[str] | None = None) -> int:
    return run_node(NODE_NAME, lambda cli: BagPlayer(parameter_overrides=overrides_from_cli(cli)), args,
                    parse=build_parser().parse_args, work=_play, num_threads=1)


def _spin(executor) -> None:
    try:
        executor.spin()
    except (ExternalShutdownException, Exception):  # noqa: BLE001 - shutting down
        pass


if __name__ == '__main__':
    sys.exit(main())
