"""swimmer_simulator node: a three-link swimmer with a passive elastic joint, following a gait.

Subscribes ``gait`` (trajectory_msgs/JointTrajectory, RELIABLE + TRANSIENT_LOCAL, so the
optimizer's latched ``~/optimal_gait`` reaches it whenever it starts).  The active joint alpha1
follows the gait periodically and smoothly (trigonometric interpolation of uniformly sampled
gaits, exact for the optimizer's Fourier gaits; a periodic cubic spline otherwise); a gait
arriving while another runs is blended in over ``transition_time``.

The state (alpha2, world pose x, y, theta of the middle link, energy through the driven joint)
is integrated exactly: the passive joint alpha2_dot = -(k alpha2 + M21 alpha1_dot) / M22 (the
physics' ``passive_alpha2_rate``) and the reconstruction g_dot = g xi, xi = -A(r) r_dot, with
an error-controlled integrator:

* ``collocation`` (default): Chebyshev collocation over adaptive chunks (N nodes, Newton with
  the exact Jacobian of the passive ODE, a posteriori error from the Chebyshev tail, chunk
  length adapted to meet ``tolerance``).  One vectorised physics call per Newton step is what
  makes the simulator fast.
* ``dop853``: scipy's solve_ivp DOP853 on the same right-hand side (rtol = ``tolerance``),
  the slow reference.

Publishes (relative names): joint_states (sensor_msgs/JointState, position, velocity, effort =
[tau1 actuator torque, tau2 = -k alpha2 spring torque]), pose (geometry_msgs/PoseStamped,
frame ``world``, the middle link), odom (nav_msgs/Odometry, body twist xi in the middle-link
frame), markers (visualization_msgs/MarkerArray, the three links), /clock when
``publish_clock``, and ``~/status`` (latched diagnostic_msgs/DiagnosticStatus: per-cycle
displacement, speed, power, efficiency, the physics' prediction for the gait).
"""
from __future__ import annotations

import json
import math
import sys
import threading
import time
from collections import deque

import numpy as np

NODE_NAME = 'swimmer_simulator'

from passive_swimmer_ros.physics.simulation import (  # noqa: E402  (ROS-free integration core)
    Drive, Gait, GaitError, SwimmerSim, gait_from_message, se2_between, se2_compose)


# ============================================================================================
# ROS node
# ============================================================================================

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.callback_groups import ReentrantCallbackGroup  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from passive_swimmer_ros.nodes.common import (LATCHED_QOS, MODEL_PARAMS, STREAM_QOS,  # noqa: E402
                                              CdrBatch, ParameterSet, ParamSpec, format_parameters,
                                              model_error, model_from, run_node, stamp_parts)

SIM_PARAMS = MODEL_PARAMS + (
    ParamSpec('rate', 100.0, 'Output rate of joint_states, pose, odom (and /clock) in simulated '
              'time (Hz).', 'double', lo=0.0, hi=10000.0, lo_open=True),
    ParamSpec('real_time_factor', 1.0, 'Simulated seconds per wall-clock second; 0 = as fast as '
              'possible.', 'double', lo=0.0, hi=1e6),
    ParamSpec('publish_clock', False, 'Publish rosgraph_msgs/Clock on /clock (stamps then start '
              'at 0 s).', 'bool'),
    ParamSpec('pose_rate', 0.0, 'Rate of pose and odom (Hz of simulated time, a divisor of rate; '
              '0 = every output, i.e. rate).', 'double', lo=0.0, hi=10000.0),
    ParamSpec('marker_rate', 10.0, 'Rate of the markers (Hz of simulated time, a divisor of rate; '
              '0 = no markers).', 'double', lo=0.0, hi=10000.0),
    ParamSpec('initial_pose', [0.0, 0.0, 0.0], 'World pose x, y, theta of the middle link when '
              'the first gait starts (or after ~/reset).', 'double_array', lo=-1e6, hi=1e6, length=3),
    ParamSpec('initial_shape', [0.0, 0.0], 'Initial joint angles alpha1, alpha2 (rad); alpha1 is '
              'ignored (it follows the drive from the gait\'s first point).', 'double_array',
              lo=-math.pi, hi=math.pi, length=2),
    ParamSpec('transition_time', 1.0, 'A new gait is blended in over this time (s, C2 smooth) '
              'from the running one.', 'double', lo=0.0, hi=1e4),
    ParamSpec('max_cycles', 0, 'Stop (hold, stop publishing) after this many whole cycles of the '
              'current gait; 0 = run forever.  A new gait or ~/reset restarts.', 'int', lo=0, hi=10 ** 9),
    ParamSpec('frame', 'com-mean', 'Body frame of the per-cycle displacement and speed in '
              '~/status (compare with the optimizer in the same frame).', 'string',
              choices=('middle', 'com-mean', 'min-perturbation')),
    ParamSpec('integrator', 'collocation', 'collocation (adaptive Chebyshev collocation, fast) or '
              'dop853 (scipy solve_ivp, slow reference).', 'string', choices=('collocation', 'dop853')),
    ParamSpec('tolerance', 1e-9, 'Integration error tolerance (rad; position per body length).',
              'double', lo=1e-13, hi=1e-3),
    ParamSpec('world_frame', 'world', 'frame_id of pose, odom and markers.', 'string'),
    ParamSpec('body_frame', 'middle_link', 'child_frame_id of odom (the middle link).', 'string'),
)

USAGE = f"""usage: swimmer_simulator [--ros-args -p NAME:=VALUE ... --params-file FILE -r gait:=TOPIC]

ROS 2 node '{NODE_NAME}': simulates the passive swimmer following the gait on `gait`
(trajectory_msgs/JointTrajectory, latched QoS; e.g. -r gait:=gait_optimizer/optimal_gait).
Publishes joint_states, pose, odom, markers, ~/status and /clock (publish_clock).
Service ~/reset (std_srvs/Trigger): back to the initial pose and shape, restart the gait.
Parameters:
{format_parameters(SIM_PARAMS)}"""

LINK_COLORS = ((0.20, 0.45, 0.90), (0.55, 0.55, 0.55), (0.95, 0.55, 0.10))  # driven, middle, passive
LINK_WIDTH = 0.02


def _raw_publish(publisher):
    """publisher.publish for serialized bytes without the per-call Python checks of rclpy.

    rclpy's Publisher.publish(bytes) ends in the pybind11 ``publish_raw``; calling it directly
    halves the cost per message (the simulator publishes ~300 messages per simulated second).
    The loop thread that uses it is joined before the publishers are destroyed.  Falls back to
    the public method if this rclpy version is laid out differently.
    """
    inner = getattr(publisher, '_Publisher__publisher', None)
    fn = getattr(inner, 'publish_raw', None)
    return fn if callable(fn) else publisher.publish


def _yaw_quat(theta):
    return np.sin(np.asarray(theta) / 2), np.cos(np.asarray(theta) / 2)


def _kv(k, v) -> KeyValue:
    if isinstance(v, float):
        s = repr(v)
    elif isinstance(v, (list, tuple, np.ndarray)):
        s = json.dumps([float(x) for x in np.ravel(v)])
    else:
        s = str(v)
    return KeyValue(key=k, value=s)


class SwimmerSimulatorNode(Node):
    def __init__(self, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, SIM_PARAMS, cross_check=model_error, on_change=self._on_change)
        p = self.params.values
        self.sw = model_from(p)
        self._lock = threading.Lock()
        self._requests: deque = deque()
        self._wake = threading.Event()
        self._stop = threading.Event()
        group = ReentrantCallbackGroup()
        self.pub_js = self.create_publisher(JointState, 'joint_states', STREAM_QOS)
        self.pub_pose = self.create_publisher(PoseStamped, 'pose', STREAM_QOS)
        self.pub_odom = self.create_publisher(Odometry, 'odom', STREAM_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, 'markers', STREAM_QOS)
        self.pub_clock = self.create_publisher(Clock, '/clock', STREAM_QOS)
        self.pub_status = self.create_publisher(DiagnosticStatus, '~/status', LATCHED_QOS)
        self.sub_gait = self.create_subscription(JointTrajectory, 'gait', self._on_gait, LATCHED_QOS,
                                                 callback_group=group)
        self.srv_reset = self.create_service(Trigger, '~/reset', self._on_reset, callback_group=group)
        self._build_templates()
        # simulation state (owned by the loop thread)
        self.sim: SwimmerSim | None = None
        self.gait: Gait | None = None
        self.drive: Drive | None = None
        self.prediction: dict = {}
        self.cycle: dict = {}
        self.state = 'waiting'
        self.last_reason = ''
        self.origin_ns = 0
        self.t_last = None           # time of the last published output
        self.k_next = 0              # next output index on the grid t_k = grid_t0 + k / rate
        self.grid_t0 = 0.0
        self.anchor = None           # (sim time, wall monotonic) for real-time pacing
        self.published = 0
        self.wall_start = None
        self.sim_start = 0.0
        self._warned_clock = False
        self._thread = threading.Thread(target=self._loop_guarded, name='simulation', daemon=True)
        self._thread.start()
        self.get_logger().info(f"waiting for a gait on {self.sub_gait.topic_name} "
                               f"(swimmer {p['swimmer']}, stiffness {p['stiffness']:g}, rate {p['rate']:g} Hz, "
                               f"real_time_factor {p['real_time_factor']:g})")
        self._publish_status()

    # ------------------------------------------------------------------ templates
    def _build_templates(self):
        p = self.params.values
        names = list(self.sw.joint_names)
        js = JointState()
        js.name = names
        js.position = [0.0, 0.0]
        js.velocity = [0.0, 0.0]
        js.effort = [0.0, 0.0]
        slots = {'sec': ('header.stamp.sec', 'i4'), 'nsec': ('header.stamp.nanosec', 'u4')}
        for i in range(2):
            slots[f'p{i}'] = (f'position[{i}]', 'f8')
            slots[f'v{i}'] = (f'velocity[{i}]', 'f8')
            slots[f'e{i}'] = (f'effort[{i}]', 'f8')
        self.cdr_js = CdrBatch(js, slots)
        ps = PoseStamped()
        ps.header.frame_id = p['world_frame']
        self.cdr_pose = CdrBatch(ps, {'sec': ('header.stamp.sec', 'i4'), 'nsec': ('header.stamp.nanosec', 'u4'),
                                      'x': ('pose.position.x', 'f8'), 'y': ('pose.position.y', 'f8'),
                                      'qz': ('pose.orientation.z', 'f8'), 'qw': ('pose.orientation.w', 'f8')})
        od = Odometry()
        od.header.frame_id = p['world_frame']
        od.child_frame_id = p['body_frame']
        self.cdr_odom = CdrBatch(od, {'sec': ('header.stamp.sec', 'i4'), 'nsec': ('header.stamp.nanosec', 'u4'),
                                      'x': ('pose.pose.position.x', 'f8'), 'y': ('pose.pose.position.y', 'f8'),
                                      'qz': ('pose.pose.orientation.z', 'f8'),
                                      'qw': ('pose.pose.orientation.w', 'f8'),
                                      'vx': ('twist.twist.linear.x', 'f8'), 'vy': ('twist.twist.linear.y', 'f8'),
                                      'wz': ('twist.twist.angular.z', 'f8')})
        self.cdr_clock = CdrBatch(Clock(), {'sec': ('clock.sec', 'i4'), 'nsec': ('clock.nanosec', 'u4')})
        ma = MarkerArray()
        mslots = {}
        for i, length in enumerate(self.sw.link_lengths):
            m = Marker()
            m.header.frame_id = p['world_frame']
            m.ns = 'links'
            m.id = i
            m.type = Marker.CUBE
            m.action = Marker.ADD
            m.scale.x, m.scale.y, m.scale.z = float(length), LINK_WIDTH, LINK_WIDTH
            m.color.r, m.color.g, m.color.b = LINK_COLORS[i]
            m.color.a = 1.0
            ma.markers.append(m)
            for key, path in (('sec', 'header.stamp.sec'), ('nsec', 'header.stamp.nanosec')):
                mslots[f'{key}{i}'] = (f'markers[{i}].{path}', 'i4' if key == 'sec' else 'u4')
            for key, path in (('x', 'pose.position.x'), ('y', 'pose.position.y'),
                              ('qz', 'pose.orientation.z'), ('qw', 'pose.orientation.w')):
                mslots[f'{key}{i}'] = (f'markers[{i}].{path}', 'f8')
        self.cdr_markers = CdrBatch(ma, mslots)

    # ------------------------------------------------------------------ callbacks
    def _on_gait(self, msg: JointTrajectory):
        try:
            gait = gait_from_message(msg)
        except GaitError as exc:
            self.get_logger().error(f'gait rejected: {exc}; keeping the previous gait')
            self._request('rejected', str(exc))
            return
        if self.gait is not None and gait.period == self.gait.period and \
                np.array_equal(gait.positions, self.gait.positions):
            self.get_logger().info('same gait received again: ignored')
            return
        if gait.ignored:
            self.get_logger().info(f"gait joints {gait.ignored} ignored: the passive joint follows its "
                                   f"own dynamics")
        self._request('gait', gait)
        self._request('prediction', (gait, self._predict(gait)))

    def _predict(self, gait: Gait) -> dict:
        """The physics' exact limit-cycle figures for this gait (frame of ~/status)."""
        try:
            from passive_swimmer_ros.physics import evaluate_gait
            with self._lock:
                sw, frame = self.sw, self.params.values['frame']
            ev = evaluate_gait(sw, gait.coefficients, gait.period, frame=frame)
            d = ev.to_dict()
            return {'speed': d['speed'], 'average_power': d['average_power'],
                    'efficiency': d['efficiency'], 'displacement': d['displacement'],
                    'displacement_middle': d['displacement_middle'], 'energy': d['energy_driven_joint'],
                    'frame': frame, 'exact': gait.kind == 'fourier'}
        except Exception as exc:  # noqa: BLE001 - a prediction failure must not stop the simulation
            self.get_logger().warning(f'no prediction for this gait: {exc}')
            return {}

    def _on_reset(self, request, response):
        self._request('reset', None)
        response.success = True
        response.message = ('reset: back to the initial pose and shape' +
                            ('; the gait restarts' if self.gait is not None else '; waiting for a gait'))
        return response

    def _on_change(self, changed: dict):
        self._request('params', dict(changed))

    def _request(self, kind, payload):
        self._requests.append((kind, payload))
        self._wake.set()

    # ------------------------------------------------------------------ loop thread
    def _loop_guarded(self):
        try:
            self._loop()
        except Exception as exc:  # noqa: BLE001
            if self._stop.is_set() or not self.context.ok():
                return           # Ctrl-C / shutdown: rclpy invalidated the context under us
            else:
                import traceback
                self.get_logger().fatal(f'simulation loop failed: {exc}\n{traceback.format_exc()}')
                self.state = 'failed'
                self.last_reason = f'simulation failed: {exc}'
                self._publish_status(level=DiagnosticStatus.ERROR)

    def _loop(self):
        while not self._stop.is_set():
            self._handle_requests()
            if self.state != 'running':
                self._wake.wait(0.2)
                self._wake.clear()
                continue
            times, due = self._next_batch()
            if times is None:
                self._wake.wait(min(0.05, 1.0 / self.params.values['rate']))
                self._wake.clear()
                continue
            out = self.sim.outputs(times)
            batch = self._serialize(out)
            if due is not None:
                delay = due - time.monotonic()
                if delay > 0 and self._wake.wait(delay):
                    self._wake.clear()
                    if self._requests or self._stop.is_set():
                        continue          # re-plan with the request applied (batch discarded)
                    delay = due - time.monotonic()
                    if delay > 0:
                        time.sleep(delay)
            self._publish(batch)
            self.t_last = float(times[-1])
            self.k_next += len(times)
            self._cycles(self.t_last)

    def _next_batch(self):
        """Output times to publish next, and the wall time they are due (None = now)."""
        p = self.params.values
        rate = p['rate']
        rtf = p['real_time_factor']
        external = self._external_clock()
        if external:
            now_ns = self.get_clock().now().nanoseconds
            if now_ns == 0:
                if not self._warned_clock:
                    self.get_logger().warning('use_sim_time is true and publish_clock false: '
                                              'waiting for /clock')
                    self._warned_clock = True
                return None, None
            if self.origin_ns is None:
                self.origin_ns = now_ns
            t_target = (now_ns - self.origin_ns) * 1e-9
            max_n = 1000
        elif rtf > 0:
            max_n = max(1, int(round(0.002 * rate * rtf)))
        else:
            max_n = 2000
        k = self.k_next + np.arange(max_n)
        times = self.grid_t0 + k / rate
        if self.t_finish is not None:
            times = times[times <= self.t_finish + 1e-9]
        if external:
            times = times[times <= t_target]
        if times.size == 0:
            if self.t_finish is not None and (self.t_last or 0.0) + 1.0 / rate > self.t_finish + 1e-9:
                self._cycles(self.t_finish)
            return None, None
        due = None
        if not external and rtf > 0:
            if self.anchor is None:
                self.anchor = (float(times[0]), time.monotonic())
            due = self.anchor[1] + (float(times[0]) - self.anchor[0]) / rtf
        return times, due

    def _external_clock(self) -> bool:
        use_sim = self.get_parameter('use_sim_time').value if self.has_parameter('use_sim_time') else False
        return bool(use_sim) and not self.params.values['publish_clock']

    def _stamps(self, times):
        return stamp_parts(self.origin_ns + np.round(np.asarray(times) * 1e9).astype(np.int64))

    def _serialize(self, out):
        n = out['t'].size
        sec, nsec = self._stamps(out['t'])
        a, ad, tau = out['alpha'], out['alpha_dot'], out['tau']
        js = self.cdr_js.fill(n, sec=sec, nsec=nsec, p0=a[:, 0], p1=a[:, 1], v0=ad[:, 0], v1=ad[:, 1],
                              e0=tau[:, 0], e1=tau[:, 1])
        prate = self.params.values['pose_rate']
        every = max(1, int(round(self.params.values['rate'] / prate))) if prate > 0 else 1
        pidx = np.nonzero((self.k_next + np.arange(n)) % every == 0)[0] if every > 1 else np.arange(n)
        x, y, th = out['pose'][pidx, 0], out['pose'][pidx, 1], out['pose'][pidx, 2]
        qz, qw = _yaw_quat(th)
        m = pidx.size
        pose = self.cdr_pose.fill(m, sec=sec[pidx], nsec=nsec[pidx], x=x, y=y, qz=qz, qw=qw)
        xi = out['xi'][pidx]
        odom = self.cdr_odom.fill(m, sec=sec[pidx], nsec=nsec[pidx], x=x, y=y, qz=qz, qw=qw,
                                  vx=xi[:, 0], vy=xi[:, 1], wz=xi[:, 2])
        pose_rows = None if every == 1 else set(pidx.tolist())
        clock = self.cdr_clock.fill(n, sec=sec, nsec=nsec) if self.params.values['publish_clock'] else None
        markers = None
        mrate = self.params.values['marker_rate']
        if mrate > 0:
            every = max(1, int(round(self.params.values['rate'] / mrate)))
            idx = np.nonzero((self.k_next + np.arange(n)) % every == 0)[0]
            if idx.size:
                links = self.sw.link_poses(a[idx])                     # (m, 3, 3) middle-link frame
                g = out['pose'][idx]
                world = se2_compose(g[:, None, :], links)              # (m, 3 links, 3)
                vals = {}
                for i in range(3):
                    mqz, mqw = _yaw_quat(world[:, i, 2])
                    vals.update({f'sec{i}': sec[idx], f'nsec{i}': nsec[idx], f'x{i}': world[:, i, 0],
                                 f'y{i}': world[:, i, 1], f'qz{i}': mqz, f'qw{i}': mqw})
                markers = (set(idx.tolist()), self.cdr_markers.fill(idx.size, **vals))
        return n, js, (pose_rows, pose), odom, clock, markers

    def _publish(self, batch):
        """Publish a batch of serialized rows.  One output step = one row per topic; a batch of
        several steps (flat out) goes topic by topic, each topic in time order."""
        n, js, (pose_rows, pose), odom, clock, markers = batch
        pj, pp, po, pc, pm = (_raw_publish(p) for p in (self.pub_js, self.pub_pose, self.pub_odom,
                                                          self.pub_clock, self.pub_markers))

        def rows(arr, size):
            b = arr.tobytes()
            return [b[i:i + size] for i in range(0, len(b), size)]
        count = 0
        if n == 1:
            if clock is not None:
                pc(clock.tobytes())
                count += 1
            pj(js.tobytes())
            count += 1
            if pose.shape[0]:
                pp(pose.tobytes())
                po(odom.tobytes())
                count += 2
            if markers is not None:
                pm(markers[1].tobytes())
                count += 1
        else:
            for fn, arr, size in ((pc, clock, self.cdr_clock.size), (pj, js, self.cdr_js.size),
                                  (pp, pose, self.cdr_pose.size), (po, odom, self.cdr_odom.size),
                                  (pm, markers[1] if markers is not None else None, self.cdr_markers.size)):
                if arr is not None and arr.shape[0]:
                    r = rows(arr, size)
                    deque(map(fn, r), maxlen=0)
                    count += len(r)
        self.published += count

    # ------------------------------------------------------------------ requests
    def _handle_requests(self):
        while self._requests:
            kind, payload = self._requests.popleft()
            if kind == 'gait':
                self._start_gait(payload)
            elif kind == 'prediction':
                gait, pred = payload
                if gait is self.gait:
                    self.prediction = pred
                    self._publish_status()
            elif kind == 'rejected':
                self.last_reason = f'gait rejected: {payload}'
                self._publish_status(level=DiagnosticStatus.WARN)
            elif kind == 'reset':
                self._reset()
            elif kind == 'params':
                self._apply_params(payload)

    def _t_now(self) -> float:
        return self.t_last if self.t_last is not None else 0.0

    def _new_sim(self):
        p = self.params.values
        return SwimmerSim(self.sw, pose=p['initial_pose'], alpha2=p['initial_shape'][1],
                          tolerance=p['tolerance'], integrator=p['integrator'])

    def _start_gait(self, gait: Gait):
        p = self.params.values
        first = self.sim is None
        resumed = self.state != 'running'
        if first:
            self.sim = self._new_sim()
            clock_now = self.get_clock().now().nanoseconds
            self.origin_ns = 0 if p['publish_clock'] else clock_now
            if self._external_clock() and clock_now == 0:
                self.origin_ns = None          # set when /clock first arrives
            t0 = 0.0
            self.grid_t0, self.k_next = 0.0, 0
            self.drive = Drive(gait, t0)
            self.wall_start, self.sim_start = time.monotonic(), 0.0
        else:
            t0 = self._t_now()
            if self.state == 'finished' or self.drive is None:
                self.drive = Drive(gait, t0)
            else:
                self.drive = Drive.joining(gait, t0, self.drive.simplify(t0), p['transition_time'])
            self.grid_t0, self.k_next = t0 + 1.0 / p['rate'], 0
            self.wall_start, self.sim_start = time.monotonic(), t0
        self.sim.start(self.drive, t0)
        self.gait = gait
        self.prediction = {}
        if first:       # real time: output t is due when the wall clock reaches its stamp
            self.anchor = (t0, time.monotonic() - (self.get_clock().now().nanoseconds - clock_now) * 1e-9)
        elif resumed:   # after a pause the stamps lag the wall clock; pace from now
            self.anchor = None
        t_cycles = self.drive.first_boundary(t0)
        self._begin_cycles(t_cycles)
        self.state = 'running'
        self.last_reason = ''
        phase = ((t0 - self.drive.t_start) / gait.period) % 1.0
        self.get_logger().info(f'gait accepted: period {gait.period:.6g} s, {gait.times.size} samples '
                               f'({gait.kind}), joining at t = {t0:.6g} s at phase {phase:.3f}; whole cycles '
                               f'from t = {t_cycles:.6g} s')
        self._publish_status()

    def _reset(self):
        if self.sim is None:
            return
        t0 = self._t_now()
        p = self.params.values
        self.sim = self._new_sim()
        if self.gait is not None:
            self.drive = Drive(self.gait, t0)
            self.sim.start(self.drive, t0)
            self.grid_t0, self.k_next = t0 + 1.0 / p['rate'], 0
            self.anchor = None
            self.wall_start, self.sim_start = time.monotonic(), t0
            self._begin_cycles(t0)
            self.state = 'running'
        self.get_logger().info('reset to the initial pose and shape')
        self._publish_status()

    def _apply_params(self, changed: dict):
        model_keys = {s.name for s in MODEL_PARAMS}
        p = self.params.values
        if model_keys & changed.keys():
            with self._lock:
                self.sw = model_from(p)
            if self.sim is not None:
                self.sim.set_swimmer(self.sw, self._t_now())
                self._begin_cycles(self._t_now()) if self.state == 'running' else None
            if self.gait is not None:
                self.prediction = self._predict(self.gait)
            self._build_templates()
        if 'rate' in changed and self.sim is not None:
            self.grid_t0, self.k_next = self._t_now() + 1.0 / p['rate'], 0
        if {'rate', 'real_time_factor'} & changed.keys():
            self.anchor = None
            self.wall_start, self.sim_start = time.monotonic(), self._t_now()
        if {'world_frame', 'body_frame'} & changed.keys():
            self._build_templates()
        if self.sim is not None:
            self.sim.tol = p['tolerance']
            self.sim.integrator = p['integrator']
        if 'max_cycles' in changed and self.state in ('running', 'finished') and self.gait is not None:
            n = p['max_cycles']
            self.t_finish = (self.cycle['t_start'] + n * self.gait.period) if n > 0 else None
            if self.state == 'finished' and (n == 0 or self.cycle['n'] < n):
                self.state = 'running'
        if 'frame' in changed and self.gait is not None:
            self.prediction = self._predict(self.gait)
            if self.state == 'running':
                self._begin_cycles(self._t_now())
        self._publish_status()

    # ------------------------------------------------------------------ cycles
    t_finish = None

    def _frame_pose(self, pose, r):
        key = (self.sw, self.params.values['frame'])
        if getattr(self, '_frame_key', None) != key:
            from passive_swimmer_ros.physics import make_frame
            self._frame_obj, self._frame_key = make_frame(*key), key
        try:
            beta, _ = self._frame_obj.offset(np.asarray(r, float))
        except ValueError as exc:      # e.g. min-perturbation frame outside its grid
            if not getattr(self, '_frame_warned', False):
                self.get_logger().warning(f"frame {key[1]}: {exc}; per-cycle figures use the middle-link frame")
                self._frame_warned = True
            beta = np.zeros(np.shape(pose))
        return se2_compose(pose, beta)

    def _boundary(self, t):
        return self._boundaries(np.array([t]))[0]

    def _boundaries(self, t):
        """State at cycle boundaries t (array): pose, shape, energy, pose in the status frame."""
        y = self.sim.state(t)
        a1, _ = self.drive(t)
        r = np.stack([a1, y[:, 0]], axis=-1)
        fp = self._frame_pose(y[:, 1:4], r)
        return [{'t': float(t[i]), 'pose': y[i, 1:4], 'r': r[i], 'E': y[i, 4], 'frame_pose': fp[i]}
                for i in range(t.size)]

    def _begin_cycles(self, t0):
        n_max = self.params.values['max_cycles']
        self.cycle = {'t_start': t0, 'n': 0, 'last': self._boundary(t0), 'history': []}
        self.t_finish = (t0 + n_max * self.gait.period) if n_max > 0 else None

    def _cycles(self, t_now):
        T = self.gait.period
        changed = False
        n0 = self.cycle['n']
        n1 = int(math.floor((t_now + 1e-9 - self.cycle['t_start']) / T))
        bounds = self._boundaries(self.cycle['t_start'] + np.arange(n0 + 1, n1 + 1) * T) if n1 > n0 else []
        for b in bounds:
            n = self.cycle['n'] + 1
            a = self.cycle['last']
            d = se2_between(a['frame_pose'], b['frame_pose'])
            dm = se2_between(a['pose'], b['pose'])
            E = b['E'] - a['E']
            rec = {'cycle': n, 'displacement': d.tolist(), 'displacement_middle': dm.tolist(),
                   'speed': float(np.hypot(d[0], d[1]) / T), 'energy': float(E),
                   'average_power': float(E / T), 'efficiency': float(abs(d[0]) / E) if E > 0 else 0.0,
                   'alpha2_drift': float(abs(b['r'][1] - a['r'][1]))}
            self.cycle['history'].append(rec)
            self.cycle['last'] = b
            self.cycle['n'] = n
            changed = True
            now = time.monotonic()
            log = self.get_logger().info if now - getattr(self, '_last_cycle_log', 0.0) > 0.5 or n <= 3 \
                else self.get_logger().debug
            self._last_cycle_log = now
            log(f"cycle {n}: speed {rec['speed']:.6g}, power {rec['average_power']:.6g}, "
                                   f"efficiency {rec['efficiency']:.6g}, alpha2 drift {rec['alpha2_drift']:.2e}")
        n_max = self.params.values['max_cycles']
        if n_max > 0 and self.cycle['n'] >= n_max and self.state == 'running':
            self.state = 'finished'
            self.get_logger().info(f'finished {n_max} cycles: holding (a new gait or ~/reset restarts)')
            changed = True
        if changed:
            # status: on every state change, else at most 5 per wall second (flat-out runs
            # complete hundreds of cycles per second)
            now = time.monotonic()
            if self.state != 'running' or self.cycle['n'] <= 3 or now - getattr(self, '_last_status', 0.0) > 0.2:
                self._last_status = now
                self._publish_status()
        self.sim.forget_before(t_now - 1.5 * T)

    # ------------------------------------------------------------------ status
    def _publish_status(self, level=DiagnosticStatus.OK):
        st = DiagnosticStatus()
        st.name = self.get_fully_qualified_name()
        st.hardware_id = self.params.values['swimmer']
        st.level = level
        self._status_seq = getattr(self, '_status_seq', 0) + 1
        vals = [_kv('sequence', self._status_seq), _kv('state', self.state),
                _kv('sim_time', float(self._t_now())),
                _kv('messages_published', self.published), _kv('frame', self.params.values['frame'])]
        msg = self.state
        if self.gait is not None and self.cycle:
            T = self.gait.period
            hist = self.cycle['history']
            vals += [_kv('gait_period', float(T)), _kv('gait_kind', self.gait.kind),
                     _kv('gait_samples', int(self.gait.times.size)),
                     _kv('gait_start', float(self.cycle['t_start'])),
                     _kv('gait_start_stamp', float(((self.origin_ns or 0) + round(self.cycle['t_start'] * 1e9)) * 1e-9)),
                     _kv('cycles_completed', int(self.cycle['n'])),
                     _kv('alpha1_coefficients', self.gait.coefficients)]
            if self.wall_start is not None:
                now = time.monotonic()
                wall = now - self.wall_start
                vals.append(_kv('wall_time', float(wall)))
                if wall > 0:
                    vals.append(_kv('achieved_real_time_factor', float((self._t_now() - self.sim_start) / wall)))
                prev = getattr(self, '_rtf_mark', None)
                if prev is not None and now - prev[1] > 0.05 and self._t_now() > prev[0]:
                    vals.append(_kv('recent_real_time_factor', float((self._t_now() - prev[0]) / (now - prev[1]))))
                self._rtf_mark = (self._t_now(), now)
            if hist:
                last = hist[-1]
                for k, v in last.items():
                    if k != 'cycle':
                        vals.append(_kv('last_cycle_' + k, v if not isinstance(v, list) else v))
                settled = hist[1:] if len(hist) > 1 else hist
                mean = {k: float(np.mean([h[k] for h in settled])) for k in ('speed', 'average_power', 'efficiency')}
                vals += [_kv('mean_speed', mean['speed']), _kv('mean_average_power', mean['average_power']),
                         _kv('mean_efficiency', mean['efficiency']),
                         _kv('mean_over_cycles', json.dumps([h['cycle'] for h in settled])),
                         _kv('cycle_speeds', [h['speed'] for h in hist])]
                msg = f"{self.state}: cycle {self.cycle['n']}, mean speed {mean['speed']:.6g}"
            if self.prediction:
                pr = self.prediction
                vals += [_kv('predicted_speed', float(pr['speed'])),
                         _kv('predicted_average_power', float(pr['average_power'])),
                         _kv('predicted_efficiency', float(pr['efficiency'])),
                         _kv('predicted_displacement', pr['displacement']),
                         _kv('predicted_displacement_middle', pr['displacement_middle']),
                         _kv('predicted_exact', str(pr['exact']).lower())]
                if hist:
                    err = (mean['speed'] - pr['speed']) / pr['speed'] * 100 if pr['speed'] else float('nan')
                    vals.append(_kv('speed_error_percent', float(err)))
                    msg += f" (predicted {pr['speed']:.6g}, {err:+.4f} %)"
        if self.last_reason:
            msg += f'; {self.last_reason}'
        st.message = msg
        st.values = vals
        try:
            self.pub_status.publish(st)
        except Exception:  # noqa: BLE001 - shutting down
            pass

    # ------------------------------------------------------------------ shutdown
    def close(self):
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=5.0)


def main(args=None) -> int:
    return run_node(lambda _argv: SwimmerSimulatorNode(), NODE_NAME, USAGE, args)


if __name__ == '__main__':
    sys.exit(main())
