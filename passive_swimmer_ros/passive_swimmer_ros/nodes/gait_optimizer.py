"""gait_optimizer node: serves the passive-swimmer gait optimizer over ROS 2.

Services (std_srvs/srv/Trigger), run with the node's current parameters:
  ~/optimize_speed, ~/optimize_efficiency, ~/optimize_fully_actuated
The optimization runs in a worker thread; the node keeps answering parameter requests and other
service calls meanwhile.  A call that arrives while an optimization runs is NOT queued: it gets
success=false and a message starting with 'busy:' at once.

Results, latched (RELIABLE, TRANSIENT_LOCAL, depth 1), replaced after each successful run:
  ~/optimal_gait          trajectory_msgs/JointTrajectory: one period, joints [alpha1, alpha2],
                          waypoints + 1 points at t_k = k T / waypoints (the last, t = T, repeats
                          the first), positions, velocities, time_from_start
  ~/fourier_coefficients  std_msgs/Float64MultiArray, a 2 x (2n+2) matrix: row = joint
                          (alpha1, alpha2), columns = period, c0, c1, s1, ..., cn, sn
  ~/summary               diagnostic_msgs/DiagnosticStatus: level OK / WARN / ERROR, message, and a
                          key/value for every reported figure (also published after a failure);
                          a run stopped by max_iterations publishes its best gait with level WARN,
                          ``converged`` false, and the service answers success=false
Progress: ~/progress std_msgs/String, one JSON object per optimizer iteration:
  {"objective", "iteration", "value", "message", "elapsed"}.
"""
from __future__ import annotations

import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.callback_groups import ReentrantCallbackGroup
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from passive_swimmer_ros.codec import dumps
from passive_swimmer_ros.nodes.diagnostics import ERROR, OK, WARN, status_message
from passive_swimmer_ros.nodes.qos import LATCHED_QOS, SERVICE_QOS, STREAM_QOS
from passive_swimmer_ros.nodes.ros_parameters import ParameterSet, format_parameters
from passive_swimmer_ros.nodes.runner import RunnableNode, run_node
from passive_swimmer_ros.optimize import optimize_gait
from passive_swimmer_ros.parameters import OPTIMIZER_PARAMS, SIMULATOR_PARAMS, find, model_error, node_swimmer

NODE_NAME = 'gait_optimizer'
# the optimizer's table and the swimmer as a definition file or preset (any chain), as in swimmer_simulator
NODE_PARAMS = OPTIMIZER_PARAMS + (find(SIMULATOR_PARAMS, 'swimmer_file'),)

OBJECTIVES = {'optimize_speed': 'speed', 'optimize_efficiency': 'efficiency',
              'optimize_fully_actuated': 'fully-actuated'}

USAGE = f"""usage: gait_optimizer [--ros-args -p NAME:=VALUE ... --params-file FILE -r OLD:=NEW]

ROS 2 node '{NODE_NAME}': optimal gaits of a three-link swimmer with a passive elastic joint.
Services (std_srvs/srv/Trigger): ~/optimize_speed, ~/optimize_efficiency, ~/optimize_fully_actuated
  (a call during a running optimization answers success=false 'busy: ...' at once).
Latched results: ~/optimal_gait (trajectory_msgs/JointTrajectory), ~/fourier_coefficients
  (std_msgs/Float64MultiArray), ~/summary (diagnostic_msgs/DiagnosticStatus).
Progress: ~/progress (std_msgs/String, JSON per iteration).
Parameters:
{format_parameters(NODE_PARAMS)}"""


def _duration(t: float) -> Duration:
    ns = int(round(t * 1e9))
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _flatten(d: dict) -> dict:
    """Nested figures one level flat (a nested key keeps its name unless it clashes)."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            for kk, vv in _flatten(v).items():
                out[kk if (kk not in d and kk not in out) else f'{k}.{kk}'] = vv
        else:
            out[k] = v
    return out


def _article(word: str) -> str:
    return ('an ' if word[:1] in 'aeiou' else 'a ') + word


def trajectory_message(joint_names, t, r, r_dot, period, stamp) -> JointTrajectory:
    """One period as a JointTrajectory; the endpoint t = T (= first point) is always included."""
    t = np.asarray(t, float)
    r = np.asarray(r, float)
    r_dot = np.asarray(r_dot, float)
    if t[-1] < period * (1 - 1e-9):
        t = np.append(t, period)
        r = np.vstack([r, r[:1]])
        r_dot = np.vstack([r_dot, r_dot[:1]])
    msg = JointTrajectory()
    msg.header.stamp = stamp
    msg.joint_names = list(joint_names)
    for tk, rk, vk in zip(t, r, r_dot):
        msg.points.append(JointTrajectoryPoint(positions=[float(x) for x in rk],
                                               velocities=[float(x) for x in vk],
                                               time_from_start=_duration(float(tk))))
    return msg


def coefficients_message(alpha1, alpha2, period, joint_names) -> Float64MultiArray:
    return coefficient_rows_message([alpha1, alpha2], period, joint_names)


def coefficient_rows_message(rows, period, joint_names) -> Float64MultiArray:
    """One row per joint (alpha1..alpha{N-1}): period, c0, c1, s1, ... (zero-padded to one order)."""
    rows = [[float(x) for x in r] for r in rows]
    n = max(len(r) for r in rows)
    rows = [r + [0.0] * (n - len(r)) for r in rows]
    order = (n - 1) // 2
    labels = ['period', 'c0'] + [f'{p}{i}' for i in range(1, order + 1) for p in ('c', 's')]
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label='joint:' + ','.join(joint_names), size=len(rows), stride=len(rows) * (n + 1)),
        MultiArrayDimension(label=','.join(labels), size=n + 1, stride=n + 1),
    ]
    msg.layout.data_offset = 0
    msg.data = [v for r in rows for v in [float(period)] + r]
    return msg


def optimizer_params_error(values: dict) -> str | None:
    """Cross-parameter checks: the swimmer model and waypoints >= 4 fourier_order + 4."""
    need = 4 * values['fourier_order'] + 4
    if values['waypoints'] < need:
        return (f"waypoints must be >= 4 fourier_order + 4 = {need} for fourier_order "
                f"{values['fourier_order']} (got {values['waypoints']})")
    if str(values.get('swimmer_file') or '').strip():
        try:
            node_swimmer(values)
        except ValueError as exc:
            return f'swimmer model refused: {exc}'
        return None
    return model_error(values)


class GaitOptimizerNode(RunnableNode):
    def __init__(self, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, NODE_PARAMS, cross_check=optimizer_params_error)
        self._services_group = ReentrantCallbackGroup()
        self._lock = threading.Lock()
        self._busy: dict = {}
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix='optimizer')
        self.pub_gait = self.create_publisher(JointTrajectory, '~/optimal_gait', LATCHED_QOS)
        self.pub_coeffs = self.create_publisher(Float64MultiArray, '~/fourier_coefficients', LATCHED_QOS)
        self.pub_summary = self.create_publisher(DiagnosticStatus, '~/summary', LATCHED_QOS)
        self.pub_progress = self.create_publisher(String, '~/progress', STREAM_QOS)
        self._trigger_services = []  # (not self._services: that is rclpy.Node's own list)
        for srv, objective in OBJECTIVES.items():
            self._trigger_services.append(self.create_service(
                Trigger, '~/' + srv, self._make_callback(objective), qos_profile=SERVICE_QOS,
                callback_group=self._services_group))
        self.get_logger().info(
            f'ready: services {", ".join("~/" + s for s in OBJECTIVES)}; swimmer '
            f'{self.params.values["swimmer"]}, stiffness {self.params.values["stiffness"]:g}')

    # ---------------------------------------------------------------- services
    def _make_callback(self, objective: str):
        def callback(request, response):
            return self._serve(objective, response)
        return callback

    def _serve(self, objective: str, response):
        if not self._lock.acquire(blocking=False):
            b = dict(self._busy)
            elapsed = time.monotonic() - b.get('start', time.monotonic())
            response.success = False
            response.message = (f"busy: {_article(b.get('objective', 'previous'))} optimization has been running for "
                                f"{elapsed:.1f} s (iteration {b.get('iteration', 0)}); this request was "
                                f"not queued - call again when it has finished (~/summary updates)")
            self.get_logger().warning(f'{objective} request refused: optimizer busy')
            return response
        try:
            self._busy = {'objective': objective, 'start': time.monotonic(), 'iteration': 0}
            params = self.params.snapshot()
            try:
                sw = node_swimmer(params)
            except ValueError as exc:
                response.success = False
                response.message = f'bad swimmer model: {exc}'
                return response
            self.get_logger().info(f'{objective} optimization started: {self._describe(params)}')
            future = self._pool.submit(self._optimize, sw, objective, params)
            ok, message = future.result()   # this executor thread waits; the others keep serving
            response.success = ok
            response.message = message
            if self.context.ok():
                (self.get_logger().info if ok else self.get_logger().error)(f'{objective}: {message}')
            return response
        finally:
            self._busy = {}
            self._lock.release()

    @staticmethod
    def _describe(p: dict) -> str:
        return (f"swimmer {p.get('swimmer_file') or p['swimmer']}, stiffness {p['stiffness']:g}, "
                f"drag_ratio {p['drag_ratio']:g}, "
                f"fourier_order {p['fourier_order']}, joint_limit {p['joint_limit']:g} rad, "
                f"frame {p['frame']}")

    def _progress(self, objective: str, start: float):
        def progress(it, value, message=''):
            self._busy['iteration'] = int(it)
            payload = {'objective': objective, 'iteration': int(it), 'value': float(value),
                       'message': str(message), 'elapsed': round(time.monotonic() - start, 4)}
            try:
                self.pub_progress.publish(String(data=dumps(payload)))
            except Exception:  # noqa: BLE001 - context shutting down
                pass
        return progress

    def _optimize(self, sw, objective: str, params: dict) -> tuple[bool, str]:
        """Worker thread: run the optimizer, publish the results; never raises."""
        start = time.monotonic()
        try:
            res = optimize_gait(sw, objective=objective, fourier_order=params['fourier_order'],
                                joint_limit=params['joint_limit'], frame=params['frame'],
                                waypoints=params['waypoints'], max_iterations=params['max_iterations'],
                                progress=self._progress(objective, start), should_stop=self.stop_event.is_set)
        except ValueError as exc:
            msg = f'refused: {exc}'
            self._publish_failure(objective, params, msg)
            return False, msg
        except Exception as exc:  # noqa: BLE001 - a bug in the optimizer must not kill the node
            self.get_logger().error(f'optimizer raised {type(exc).__name__}: {exc}')
            msg = f'optimizer error: {type(exc).__name__}: {exc}'
            self._publish_failure(objective, params, msg)
            return False, msg
        if self.stop_event.is_set():
            return False, 'cancelled: node shutting down'
        if not res.success:
            self._publish_summary(objective, params, res, f'failed: {res.message}', ERROR)
            return False, f'failed: {res.message}'
        level = OK if res.converged else WARN
        message = res.message if res.converged else f'not converged: {res.message}'
        self._publish_result(objective, params, res, message, level)
        if not res.converged:
            return False, (f'{message}; the best gait found is published (~/summary level WARN, '
                           f'converged false): raise max_iterations for an optimum')
        return True, message

    # ---------------------------------------------------------------- publishing
    def _publish_result(self, objective, params, res, message, level):
        stamp = self.get_clock().now().to_msg()
        joint_names = list(res.evaluation.swimmer.joint_names)
        t, r, r_dot = res.sample(params['waypoints'])
        self.pub_gait.publish(trajectory_message(joint_names, t, r, r_dot, float(res.period), stamp))
        rows = ([res.alpha1_coefficients, res.alpha2_coefficients] if len(joint_names) == 2
                else list(res.evaluation.coefficients))
        self.pub_coeffs.publish(coefficient_rows_message(rows, res.period, joint_names))
        self._publish_summary(objective, params, res, message, level)

    def _publish_summary(self, objective, params, res, message, level):
        """~/summary: the run's figures (codec.OPTIMIZER_SUMMARY_KEYS), then the parameters."""
        values = {'objective': objective}
        if res is not None:
            values.update(_flatten(res.to_dict()))
            values['period'] = res.period
            values['alpha1_coefficients'] = res.alpha1_coefficients
            values['alpha2_coefficients'] = res.alpha2_coefficients
        for k, v in params.items():
            values.setdefault(k, v)
        values = {k: v for k, v in values.items() if v is not None}
        self.pub_summary.publish(status_message(self.get_fully_qualified_name(), str(params['swimmer']),
                                                level, message, values))

    def _publish_failure(self, objective, params, message):
        self._publish_summary(objective, params, None, message, ERROR)

    # ---------------------------------------------------------------- shutdown
    def close(self):
        self.stop_event.set()
        self._pool.shutdown(wait=True, cancel_futures=True)


def main(args=None) -> int:
    return run_node(NODE_NAME, lambda _argv: GaitOptimizerNode(), args, usage=USAGE)


if __name__ == '__main__':
    sys.exit(main())
