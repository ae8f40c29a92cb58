"""navigator node: swims the simulated swimmer to a goal pose with its gait library.

Goals: the action ``~/swim_to`` (passive_swimmer_interfaces/action/SwimTo: pose, tolerance,
use_heading, heading_tolerance, max_cycles; feedback current_pose, navigation_time,
estimated_time_remaining, distance_remaining, cycles, kappa; result success, error_code,
error_msg, final_pose, final_error, heading_error, navigation_time, energy, path_length, cycles,
gait_switches) and ``/goal_pose`` (geometry_msgs/PoseStamped, what RViz's and Foxglove's goal
tools publish; works without the interface package).  One goal at a time: a new goal (either
way) preempts the running one, which ends ABORTED ("preempted").  Cancel is honoured within
0.05 s (the goal ends CANCELED; the swimmer keeps swimming the last gait: a passive swimmer has
no gait that stands still; the simulator's ``~/hold`` brings its drive to rest, and with
``hold_at_end`` the navigator calls it when a goal ends).

It follows the simulator's ``pose`` and ``joint_states`` (the shape: the library's frame, the
body centroid, is the base pose composed with the frame offset of the shape at the same stamp),
and once per period of the gait being swum (simulated time: the stamps' scale is measured from
the driven joint, navigation/online.py) the feedback law (``law``) picks a library gait; a new
choice is published on ``gait`` (trajectory_msgs/JointTrajectory, latched, tagged
``swimmer:NAME``), which the simulator blends in.

Publishes: ``gait``; ``~/goal`` (geometry_msgs/PoseStamped: the goal being swum to, from either
source); ``~/path`` (nav_msgs/Path: the centroid at every decision), ``~/plan``
(nav_msgs/Path: the chosen gait repeated, up to the point nearest the goal), ``~/markers``
(visualization_msgs/MarkerArray: goal arrow, tolerance disc, plan and path lines), ``~/status``
(diagnostic_msgs/DiagnosticStatus, latched: state idle | navigating | reached | failed |
cancelled | refused, the goal and the figures), all latched; and /diagnostics.  It reads the
simulator's ``~/status`` (parameter ``simulator_status``): a gait the simulator rejects (another
swimmer, ...) or a failed simulation ends the goal (SIMULATOR_FAILED, with the simulator's reason).
Bad goals (NaN, inf, another frame_id than ``world_frame``, beyond 1e4 BL, a bad tolerance) are
refused with the reason: an action goal ends ABORTED with error_code INVALID_GOAL and the reason
in error_msg; a /goal_pose one is logged and shown on ``~/status`` (state refused).
"""
from __future__ import annotations

import math
import sys
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from passive_swimmer_ros.navigation import online
from passive_swimmer_ros.navigation.library import GaitLibrary, shipped_library
from passive_swimmer_ros.navigation.navigate import resolve_law
from passive_swimmer_ros.nodes.diagnostics import ERROR, OK, WARN, status_message, status_values
from passive_swimmer_ros.nodes.optimize_interface import joint_trajectory
from passive_swimmer_ros.nodes.qos import INPUT_QOS, LATCHED_QOS, SERVICE_QOS, STREAM_QOS
from passive_swimmer_ros.nodes.ros_parameters import ParameterSet, format_parameters
from passive_swimmer_ros.nodes.runner import RunnableNode, StartupError, run_node
from passive_swimmer_ros.parameters import NAVIGATOR_PARAMS

try:    # the typed interface is optional: without it goals come on /goal_pose
    from passive_swimmer_interfaces.action import SwimTo
except ImportError:
    SwimTo = None

NODE_NAME = 'navigator'
INTERFACES_MISSING = ('passive_swimmer_interfaces is not installed: the action ~/swim_to is skipped; goals on '
                      '/goal_pose (geometry_msgs/PoseStamped) still work (build it: ./run setup, or colcon build '
                      '--base-paths src src/passive_swimmer_ros/interfaces)')
JUMP_BACK = 10 ** 9     # ns: pose stamps this far behind the last one processed mean a restart
POLL = 0.02            # s: how often a running action goal looks at cancel requests and feedback
SHAPE_HISTORY = 2000   # joint states kept to pair with poses by stamp

USAGE = f"""usage: navigator [--ros-args -p NAME:=VALUE ... --params-file FILE -r OLD:=NEW]

ROS 2 node '{NODE_NAME}': swims the simulated swimmer to a goal with its gait library.
Goals: action ~/swim_to (passive_swimmer_interfaces/action/SwimTo) or /goal_pose (geometry_msgs/PoseStamped).
Follows pose and joint_states; publishes the chosen gait on gait (latched), ~/path, ~/plan (nav_msgs/Path),
~/markers (visualization_msgs/MarkerArray), ~/status (diagnostic_msgs/DiagnosticStatus).
Parameters:
{format_parameters(NAVIGATOR_PARAMS)}"""


def navigator_params_error(values: dict) -> str | None:
    try:
        load_library(values)
    except ValueError as exc:
        return str(exc)
    return None


def load_library(values: dict) -> GaitLibrary:
    path = str(values.get('library_file') or '').strip()
    if path:
        return GaitLibrary.load(path)
    lib = shipped_library(values['swimmer'])
    if lib is None:
        raise ValueError(f"no gait library shipped for swimmer {values['swimmer']}")
    return lib


def _duration(seconds: float):
    from builtin_interfaces.msg import Duration
    ns = int(round(max(0.0, float(seconds)) * 1e9))
    return Duration(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)


def _stamp_ns(header) -> int:
    return int(header.stamp.sec) * 10 ** 9 + int(header.stamp.nanosec)


def _pose_msg(frame: str, pose, stamp=None) -> PoseStamped:
    m = PoseStamped()
    m.header.frame_id = frame
    if stamp is not None:
        m.header.stamp = stamp
    m.pose.position.x, m.pose.position.y = float(pose[0]), float(pose[1])
    yaw = float(pose[2]) if len(pose) > 2 else 0.0
    m.pose.orientation.z, m.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return m


@dataclass
class Goal:
    spec: online.GoalSpec
    nav: online.OnlineNavigation
    source: str                         # 'action' | 'topic'
    number: int
    handle: object = None
    done: threading.Event = field(default_factory=threading.Event)
    code: int = online.NONE
    message: str = ''
    feedback: object = None             # the newest feedback not yet sent
    wall_start: float = field(default_factory=time.monotonic)
    final_stamp: int | None = None


class NavigatorNode(RunnableNode):
    def __init__(self, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, NAVIGATOR_PARAMS, cross_check=navigator_params_error,
                                   on_change=self._on_change)
        self._lock = threading.RLock()
        self._configure()
        self.goal: Goal | None = None
        self._goals = 0
        self.state, self.state_message = 'idle', 'waiting for a goal'
        self._seq = 0
        self._shapes: OrderedDict = OrderedDict()     # stamp ns -> (positions, velocities, efforts)
        self._pending: list = []                      # poses waiting for their joint state
        self._last_js = None
        self._last_processed = -1
        self.scale = online.TimeScale()
        self._frame_warned = False
        self.last_frame_pose = None
        self.last_pose_wall = None
        self._published_entry = None
        self._published_wall = None
        self._swum = None                             # (entry or None, stamp ns): the simulator's gait (its status)
        streams = MutuallyExclusiveCallbackGroup()
        self._goals_group = ReentrantCallbackGroup()
        self.pub_gait = self.create_publisher(JointTrajectory, 'gait', LATCHED_QOS)
        self.pub_goal = self.create_publisher(PoseStamped, '~/goal', LATCHED_QOS)
        self.pub_path = self.create_publisher(Path, '~/path', LATCHED_QOS)
        self.pub_plan = self.create_publisher(Path, '~/plan', LATCHED_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, '~/markers', LATCHED_QOS)
        self.pub_status = self.create_publisher(DiagnosticStatus, '~/status', LATCHED_QOS)
        self.sub_pose = self.create_subscription(PoseStamped, 'pose', self._on_pose, STREAM_QOS,
                                                 callback_group=streams)
        self.sub_js = self.create_subscription(JointState, 'joint_states', self._on_joint_state, STREAM_QOS,
                                               callback_group=streams)
        self.sub_goal = self.create_subscription(PoseStamped, '/goal_pose', self._on_goal_pose, INPUT_QOS,
                                                 callback_group=self._goals_group)
        self.cli_hold = self.create_client(Trigger, self.params.values['simulator_hold'],
                                           callback_group=self._goals_group)
        self.sub_sim = self.create_subscription(DiagnosticStatus, self.params.values['simulator_status'],
                                                self._on_simulator_status, LATCHED_QOS,
                                                callback_group=self._goals_group)
        self.timer = self.create_timer(0.5, self._watch, callback_group=self._goals_group)
        self.action_server = None
        if SwimTo is not None:
            self.action_server = ActionServer(
                self, SwimTo, '~/swim_to', self._execute, goal_callback=lambda _req: GoalResponse.ACCEPT,
                cancel_callback=lambda _h: CancelResponse.ACCEPT, callback_group=self._goals_group,
                goal_service_qos_profile=SERVICE_QOS, result_service_qos_profile=SERVICE_QOS,
                cancel_service_qos_profile=SERVICE_QOS)
        else:
            self.get_logger().warning(INTERFACES_MISSING)
        lib = self.library
        self.get_logger().info(
            f"ready: {'action ~/swim_to, ' if SwimTo is not None else ''}/goal_pose; library of {self.swimmer.name} "
            f"({len(lib.entries)} gaits, kappa in [-{lib.kappa_max:.3g}, {lib.kappa_max:.3g}] rad/BL), law "
            f"{resolve_law(self.params.values['law'], lib)}; following {self.sub_pose.topic_name} and "
            f"{self.sub_js.topic_name}, "
            f"gaits on {self.pub_gait.topic_name}")
        self._publish_status()

    # ------------------------------------------------------------------ configuration
    def _configure(self):
        p = self.params.values
        try:
            lib = load_library(p)
        except ValueError as exc:
            raise StartupError(str(exc)) from None
        with self._lock:
            self.library = lib
            self.swimmer = lib.swimmer()
            self.frame_pose = online.FramePose(self.swimmer, lib.frame)
            self.driven = list(self.swimmer.driven_joints)

    def _on_change(self, changed: dict):
        if {'swimmer', 'library_file'} & changed.keys():
            self._configure()
            self.get_logger().info(f'gait library now {self.swimmer.name}\'s (applies to the next goal)')

    # ------------------------------------------------------------------ goals
    def _spec(self, msg: PoseStamped, tolerance=0.0, use_heading=False, heading_tolerance=0.0, max_cycles=0):
        p = self.params.values
        o = msg.pose.orientation
        if not all(math.isfinite(v) for v in (o.x, o.y, o.z, o.w)):
            raise ValueError(f'orientation must be finite (got {[o.x, o.y, o.z, o.w]})')
        try:
            yaw = online.yaw_of(o.x, o.y, o.z, o.w)
        except ValueError:
            if use_heading:
                raise
            yaw = None              # an all-zero quaternion: no heading, which is fine without use_heading
        return online.goal_spec(msg.pose.position.x, msg.pose.position.y, yaw, msg.header.frame_id,
                                p['world_frame'], tolerance=tolerance, use_heading=use_heading,
                                heading_tolerance=heading_tolerance, max_cycles=max_cycles,
                                default_tolerance=p['tolerance'], default_heading_tolerance=p['heading_tolerance'],
                                default_max_cycles=p['max_cycles'])

    def _refuse(self, reason: str, source: str):
        self.get_logger().warning(f'goal refused ({source}): {reason}')
        with self._lock:
            running = self.goal is not None
            if not running:
                self.state, self.state_message = 'refused', f'goal refused: {reason}'
        self._publish_status(level=WARN, note=f'last goal refused: {reason}' if running else '')

    def _begin(self, spec: online.GoalSpec, source: str, handle=None) -> Goal:
        with self._lock:
            old = self.goal
            if old is not None:
                self._end(old, online.NOT_REACHED, 'preempted by a new goal', hold=False)
            self._goals += 1
            nav = online.OnlineNavigation(self.library, spec, self.params.values['law'])
            if self._swum is not None:
                nav.confirm(*self._swum)
            goal = Goal(spec, nav, source, self._goals, handle)
            self.goal = goal
            self.state = 'navigating'
            self.state_message = (f'goal {goal.number} ({source}): ({spec.x:g}, {spec.y:g})'
                                  + (f', heading {spec.heading:.3g} rad' if spec.heading is not None else '')
                                  + f', tolerance {spec.tolerance:g} BL')
            fresh = self.last_pose_wall is not None and time.monotonic() - self.last_pose_wall < 1.0
            if not fresh or self._published_entry is None:
                # nothing swims (or nothing we see, or the swimmer holds): start the first gait now, decide at
                # the first pose
                i = nav.first_entry(self.last_frame_pose)
                self._publish_gait(i)
                nav.current = i
        self.get_logger().info(f'navigating: {self.state_message}')
        self.pub_goal.publish(_pose_msg(self.params.values['world_frame'], (spec.x, spec.y, spec.heading or 0.0),
                                        self.get_clock().now().to_msg()))
        self._publish_markers(goal)
        self._publish_status()
        return goal

    def _end(self, goal: Goal, code: int, message: str, hold: bool = True):
        """Finish ``goal`` (lock held or not); idempotent.  With hold_at_end (and ``hold``: not for a
        preempted goal or a shutdown) the simulator is asked to stop swimming.
        """
        with self._lock:
            if goal.done.is_set():
                return
            goal.code, goal.message = code, message
            goal.final_stamp = self._last_processed if self._last_processed >= 0 else None
            if self.goal is goal:
                self.goal = None
                self.state = {online.NONE: 'reached', online.CANCELED: 'cancelled'}.get(code, 'failed')
                self.state_message = f'goal {goal.number}: {message}'
            goal.done.set()
            if hold and self.goal is None and self.params.values['hold_at_end']:
                self._hold_simulator()
        text = f'goal {goal.number} ({goal.source}): {message}'
        if code in (online.NONE, online.CANCELED):      # (one severity per call site: rclpy refuses to mix them)
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        self._publish_status(goal=goal)

    def _on_goal_pose(self, msg: PoseStamped):
        try:
            spec = self._spec(msg)
        except ValueError as exc:
            self._refuse(str(exc), '/goal_pose')
            return
        self._begin(spec, 'topic')

    def _execute(self, handle):
        req = handle.request
        try:
            spec = self._spec(req.pose, req.tolerance, req.use_heading, req.heading_tolerance, req.max_cycles)
        except ValueError as exc:
            self._refuse(str(exc), '~/swim_to')
            handle.abort()
            return SwimTo.Result(success=False, error_code=SwimTo.Result.INVALID_GOAL, error_msg=f'refused: {exc}')
        goal = self._begin(spec, 'action', handle)
        while not goal.done.wait(POLL):
            if handle.is_cancel_requested:
                self._end(goal, online.CANCELED, f'cancelled after {goal.nav.cycles} cycles')
            elif self.stop_event.is_set():
                self._end(goal, online.UNKNOWN, 'node shutting down', hold=False)
            else:
                self._send_feedback(goal)
        self._send_feedback(goal)
        result = self._result(goal)
        if goal.code == online.CANCELED and handle.is_cancel_requested:
            handle.canceled()
        elif goal.code == online.NONE:
            handle.succeed()
        else:
            handle.abort()
        return result

    def _send_feedback(self, goal: Goal):
        fb, goal.feedback = goal.feedback, None
        if fb is not None and goal.handle is not None:
            try:
                goal.handle.publish_feedback(fb)
            except Exception:  # noqa: BLE001 - goal finished / shutting down
                pass

    def _result(self, goal: Goal):
        nav = goal.nav
        r = SwimTo.Result()
        r.success = goal.code == online.NONE
        r.error_code = goal.code
        r.error_msg = '' if r.success else goal.message
        pose = nav.last_pose
        if pose is not None:
            r.final_pose = _pose_msg(self.params.values['world_frame'], pose)
            r.final_error = nav.distance(pose)
            r.heading_error = nav.heading_error(pose) if goal.spec.heading is not None else 0.0
        else:
            r.final_error = float('nan')
        end = goal.final_stamp
        r.navigation_time = _duration(nav.elapsed(end) if end is not None else nav.time_offset)
        r.energy, r.path_length = float(nav.energy), float(nav.path_length)
        r.cycles, r.gait_switches = int(nav.cycles), int(nav.switches)
        return r

    def _watch(self):
        """Timer: a goal whose simulator has gone quiet fails (no pose)."""
        with self._lock:
            goal = self.goal
        if goal is None:
            return
        last = max(goal.wall_start, self.last_pose_wall or 0.0)
        quiet = time.monotonic() - last
        if quiet > self.params.values['pose_timeout']:
            self._end(goal, online.NO_POSE, f'no pose from the simulator for {quiet:.1f} s (is it running, and '
                                            f'listening to {self.pub_gait.topic_name}?)')

    def _swum_entry(self, values: dict):
        """(library entry or None, stamp ns of its first whole cycle) of the simulator's gait from its status
        (its drive's coefficients and period, ``gait_start_stamp``), or None without them.
        """
        try:
            coef = np.atleast_2d(np.asarray(values['drive_coefficients'], float))
            period = float(values['gait_period'])
            since = int(round(float(values['gait_start_stamp']) * 1e9))
        except (KeyError, TypeError, ValueError):
            return None
        for i, e in enumerate(self.library.entries):
            want = np.stack([np.asarray(e.drives[j + 1], float) for j in self.driven])
            if want.shape == coef.shape and abs(e.period - period) <= 1e-9 * e.period and \
                    np.allclose(coef, want, rtol=1e-9, atol=1e-9):
                return i, since
        return None, since

    def _on_simulator_status(self, msg: DiagnosticStatus):
        """The simulator's gait (which library entry it swims, from when: the decisions wait for the
        one chosen); it refused our gait (WARN, 'gait rejected') or failed (ERROR): the goal fails.
        """
        swum = self._swum_entry(status_values(msg))
        with self._lock:
            if swum is not None:
                self._swum = swum
                if self.goal is not None:
                    self.goal.nav.confirm(*swum)
            goal = self.goal
            if goal is None or self._published_wall is None or self._published_wall < goal.wall_start:
                return
        text = ' '.join(str(msg.message).split())
        if msg.level == ERROR:
            self._end(goal, online.SIMULATOR_FAILED, f'the simulator failed: {text}')
        elif msg.level == WARN and 'gait rejected' in text:
            self._end(goal, online.SIMULATOR_FAILED, 'the simulator rejected the gait: '
                      + text[text.index('gait rejected'):])

    # ------------------------------------------------------------------ the swimmer's state
    def _on_joint_state(self, msg: JointState):
        stamp = _stamp_ns(msg.header)
        pos, vel, eff = (np.asarray(v, float) for v in (msg.position, msg.velocity, msg.effort))
        n = self.swimmer.joint_count
        if pos.size != n:
            return
        with self._lock:
            self._shapes[stamp] = pos
            while len(self._shapes) > SHAPE_HISTORY:
                self._shapes.popitem(last=False)
            j = self.driven[0]
            if vel.size == n:
                self.scale.add(stamp, pos[j], vel[j])
            last, self._last_js = self._last_js, (stamp, vel, eff)
            goal = self.goal
            if goal is not None and last is not None and vel.size == n and eff.size == n and stamp > last[0]:
                dt = (stamp - last[0]) * 1e-9 * (self.scale.value or 1.0)
                p0 = float(np.dot(last[2][self.driven], last[1][self.driven]))
                p1 = float(np.dot(eff[self.driven], vel[self.driven]))
                if goal.nav.start_stamp is not None and stamp > goal.nav.start_stamp:
                    goal.nav.add_power(0.5 * (p0 + p1), dt)
            self._process()

    def _on_pose(self, msg: PoseStamped):
        if msg.header.frame_id != self.params.values['world_frame'] and not self._frame_warned:
            self._frame_warned = True
            self.get_logger().warning(f"pose frame_id {msg.header.frame_id!r} is not world_frame "
                                      f"{self.params.values['world_frame']!r}: goals are taken in world_frame")
        q = msg.pose.orientation
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
        stamp = _stamp_ns(msg.header)
        with self._lock:
            if stamp < self._last_processed - JUMP_BACK:
                self._restart_stamps(stamp)
            self._pending.append((stamp, (msg.pose.position.x, msg.pose.position.y, yaw)))
            if len(self._pending) > 200:
                del self._pending[:-200]
            self.last_pose_wall = time.monotonic()
            self._process()

    def _restart_stamps(self, stamp: int):
        """The stamps went back (a restarted simulator, a bag played again): start the bookkeeping over
        (lock held); a running goal's decision window starts again at the next pose.
        """
        self.get_logger().warning(f'pose stamps went back by {(self._last_processed - stamp) * 1e-9:.3g} s (the '
                                  f'simulator restarted?): following the new stamps')
        if self.goal is not None:
            self.goal.nav.restart_stamps(self._last_processed)
        self._shapes.clear()
        self._pending.clear()
        self._last_processed = -1
        self._last_js = None
        self._swum = None
        self.scale = online.TimeScale()

    def _process(self):
        """Poses whose joint state has arrived, in stamp order (lock held)."""
        if not self._pending:
            return
        keep = []
        for stamp, pose in sorted(self._pending):
            if stamp <= self._last_processed:
                continue
            alpha = self._shapes.get(stamp)
            if alpha is None:
                keep.append((stamp, pose))
                continue
            self._last_processed = stamp
            self._at_pose(stamp, pose, alpha)
        self._pending = keep[-200:]

    def _at_pose(self, stamp: int, base_pose, alpha):
        goal = self.goal
        fp = self.frame_pose(base_pose, alpha)
        self.last_frame_pose = fp
        if goal is None:
            return
        scale = self.scale.value
        if scale is None:
            return                  # not yet a time scale: no decision
        nav = goal.nav
        nav.scale = scale
        if not nav.due(stamp):
            return
        d = nav.decide(stamp, fp)
        self.get_logger().debug(
            f'decision {nav.cycles} at stamp {stamp * 1e-9:.3f}: frame pose {np.round(nav.last_pose, 4).tolist()}, '
            f'bearing {nav.law.bearing(nav.last_pose, nav.target):+.3f} rad, entry {d.entry}'
            f"{' (new)' if d.switched else ''}, the simulator swims entry {nav.swum} (from stamp {nav.swum_since})")
        if d.switched:
            self._publish_gait(d.entry)
        self._publish_path(goal)
        self._publish_plan(goal)
        self._publish_markers(goal)
        if SwimTo is not None and goal.handle is not None:
            fb = SwimTo.Feedback()
            fb.current_pose = _pose_msg(self.params.values['world_frame'], nav.last_pose)
            fb.current_pose.header.stamp.sec, fb.current_pose.header.stamp.nanosec = divmod(stamp, 10 ** 9)
            fb.navigation_time = _duration(nav.elapsed(stamp))
            fb.estimated_time_remaining = _duration(nav.estimated_time_remaining(nav.last_pose))
            fb.distance_remaining = float(nav.distance(nav.last_pose))
            fb.cycles = int(nav.cycles)
            fb.kappa = float(self.library.entries[nav.current].kappa) if nav.current is not None else 0.0
            goal.feedback = fb
        if d.done:
            self._end(goal, d.code, d.message)
        else:
            self._publish_status()

    def _hold_simulator(self) -> None:
        """Ask the simulator to stop at its gait's next phase 0 (not waited for); the next goal's first gait
        is sent again even if it is the last one sent.
        """
        self._published_entry = None
        if self.cli_hold.service_is_ready():
            self.cli_hold.call_async(Trigger.Request())
            self.get_logger().info('hold: asked the simulator to stop at its next phase 0')
        else:
            self.get_logger().warning(f"hold: the simulator's {self.params.values['simulator_hold']} is not available")

    # ------------------------------------------------------------------ publishing
    def _publish_gait(self, i: int):
        if i == self._published_entry:
            return
        e = self.library.entries[i]
        names, t, r, r_dot = online.entry_samples(self.swimmer, e, self.params.values['waypoints'])
        self.pub_gait.publish(joint_trajectory(names, t, r, r_dot, e.period, self.get_clock().now().to_msg(),
                                               self.swimmer.name))
        self._published_entry = i
        self._published_wall = time.monotonic()
        self.get_logger().debug(f'gait: library entry {i} (kappa {e.kappa:+.4g} rad/BL, period {e.period:.4g} s)')

    def _path_msg(self, points) -> Path:
        frame = self.params.values['world_frame']
        msg = Path()
        msg.header.frame_id = frame
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.poses = [_pose_msg(frame, p) for p in points]
        return msg

    def _publish_path(self, goal: Goal):
        self.pub_path.publish(self._path_msg(goal.nav.boundaries))

    def _publish_plan(self, goal: Goal):
        plan = goal.nav.planned_path()
        self.pub_plan.publish(self._path_msg([(x, y, 0.0) for x, y in plan]))

    def _publish_markers(self, goal: Goal):
        frame = self.params.values['world_frame']
        stamp = self.get_clock().now().to_msg()
        spec, nav = goal.spec, goal.nav
        out = MarkerArray()

        def marker(ns, mid, kind, rgba):
            m = Marker()
            m.header.frame_id, m.header.stamp = frame, stamp
            m.ns, m.id, m.type, m.action = ns, mid, kind, Marker.ADD
            m.color.r, m.color.g, m.color.b, m.color.a = rgba
            m.pose.orientation.w = 1.0
            out.markers.append(m)
            return m
        heading = spec.heading if spec.heading is not None else 0.0
        arrow = marker('goal', 0, Marker.ARROW if spec.heading is not None else Marker.SPHERE, (0.9, 0.1, 0.1, 1.0))
        arrow.pose = _pose_msg(frame, (spec.x, spec.y, heading)).pose
        arrow.scale.x, arrow.scale.y, arrow.scale.z = ((0.15, 0.03, 0.03) if spec.heading is not None
                                                       else (0.04, 0.04, 0.04))
        disc = marker('goal', 1, Marker.CYLINDER, (0.9, 0.1, 0.1, 0.25))
        disc.pose.position.x, disc.pose.position.y = spec.x, spec.y
        disc.scale.x = disc.scale.y = 2 * spec.tolerance
        disc.scale.z = 0.002
        for ns, points, rgba in (('plan', nav.planned_path(), (0.2, 0.6, 1.0, 0.9)),
                                 ('path', [b[:2] for b in nav.boundaries], (0.1, 0.7, 0.2, 1.0))):
            line = marker(ns, 0, Marker.LINE_STRIP, rgba)
            line.scale.x = 0.005
            line.points = [Point(x=float(p[0]), y=float(p[1]), z=0.0) for p in points]
            if len(line.points) < 2:
                line.action = Marker.DELETE
        self.pub_markers.publish(out)

    def _publish_status(self, level=None, goal: Goal | None = None, note: str = ''):
        with self._lock:
            self._seq += 1
            g = goal or self.goal
            vals = {'sequence': self._seq, 'state': self.state, 'swimmer': self.swimmer.name,
                    'law': resolve_law(self.params.values['law'], self.library)}
            if g is not None:
                nav = g.nav
                vals.update({'goal': [g.spec.x, g.spec.y], 'goal_number': g.number, 'source': g.source,
                             'tolerance': g.spec.tolerance, 'cycles': nav.cycles, 'gait_switches': nav.switches,
                             'energy': nav.energy, 'path_length': nav.path_length})
                if g.spec.heading is not None:
                    vals['goal_heading'] = g.spec.heading
                if nav.last_pose is not None:
                    vals['current_pose'] = [float(v) for v in nav.last_pose]
                    vals['distance_remaining'] = nav.distance(nav.last_pose)
                    vals['navigation_time'] = nav.elapsed(self._last_processed)
                if nav.current is not None:
                    vals['kappa'] = float(self.library.entries[nav.current].kappa)
                if g.done.is_set():
                    vals['error_code'] = g.code
                    vals['result'] = g.message
            if self.scale.value is not None:
                vals['time_scale'] = self.scale.value
            if level is None:
                level = ERROR if self.state == 'failed' else OK
            message = self.state_message + (f'; {note}' if note else '')
        try:
            status = status_message(self.get_fully_qualified_name(), self.swimmer.name, level, message, vals)
            self.pub_status.publish(status)
            self.diagnostics.update_status(status)
        except Exception:  # noqa: BLE001 - shutting down
            pass

    # ------------------------------------------------------------------ shutdown
    def close(self):
        self.stop_event.set()
        with self._lock:
            goal = self.goal
        if goal is not None:
            self._end(goal, online.UNKNOWN, 'node shutting down', hold=False)


def main(args=None) -> int:
    return run_node(NODE_NAME, lambda _argv: NavigatorNode(), args, usage=USAGE)


if __name__ == '__main__':
    sys.exit(main())
