"""swimmer_simulator node: a link swimmer with passive elastic joints, following a gait.

Subscribes ``gait`` (trajectory_msgs/JointTrajectory) twice: RELIABLE + TRANSIENT_LOCAL, so the
optimizer's latched ``~/optimal_gait`` reaches it whenever it starts, and RELIABLE + VOLATILE,
so an ordinary publisher (``ros2 topic pub``, default QoS) is heard too; a gait equal to the
running one is ignored.  A gait is validated before it is accepted (finite, periodic,
|alpha1| <= parameters.MAX_JOINT_ANGLE, period in parameters.PERIOD_RANGE).  The active joint alpha1
follows the gait periodically and smoothly (trigonometric interpolation of uniformly sampled
gaits, exact for the optimizer's Fourier gaits; a periodic cubic spline otherwise); a gait
arriving while another runs is blended in over ``transition_time``.

The state (alpha2, world pose x, y, theta of the middle link, energy through the driven joint)
is integrated exactly: the passive joint alpha2_dot = -(k alpha2 + M21 alpha1_dot) / M22 (the
physics' ``passive_rates``) and the reconstruction g_dot = g xi, xi = -A(r) r_dot, with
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
frame), markers (visualization_msgs/MarkerArray, one CUBE per link, in the link frames of /tf), /clock when
``publish_clock`` (no /clock publisher otherwise), and ``~/status`` (latched
diagnostic_msgs/DiagnosticStatus: per-cycle displacement, speed, power, efficiency, the
physics' prediction for the gait).  If the integrator fails or exceeds ``integration_budget``
wall seconds for one output batch, the swim stops: state ``failed``, status ERROR with the
reason; a new gait or ~/reset starts again from the initial pose.  ``~/hold`` (std_srvs/Trigger)
stops swimming: at the running gait's next phase 0 the driven joints come to rest (blended over
``transition_time``), the passive joints relax and the body coasts to rest, the outputs going on;
a gait (the last one sent again, too) or ~/reset swims again.

This module is the ROS plumbing (parameters, publishers, subscriptions, the services, the loop
thread that publishes); the swim itself -- gait switching, pacing, integration, cycles, the
status figures -- is the ROS-free :class:`passive_swimmer_ros.sim.swim.Swim`.
"""
from __future__ import annotations

import os
import sys
import threading

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from passive_swimmer_ros.nodes.diagnostics import ERROR, OK, WARN, status_message
from passive_swimmer_ros.nodes.optimize_interface import gait_swimmer
from passive_swimmer_ros.dds_profile import fast_ack_profile
from passive_swimmer_ros.nodes.qos import INPUT_QOS, LATCHED_QOS, STREAM_QOS
from passive_swimmer_ros.nodes.ros_parameters import ParameterSet, format_parameters
from passive_swimmer_ros.nodes.runner import RunnableNode, run_node
from passive_swimmer_ros.nodes.sim_output import TfRows, publish_rows, tf_available
from passive_swimmer_ros.parameters import SIMULATOR_PARAMS, joint_count_error, node_swimmer
from passive_swimmer_ros.physics.gait_input import Gait, GaitError, gait_from_samples
from passive_swimmer_ros.physics.simulation import IntegrationError
from passive_swimmer_ros.sim.rows import OutputRows
from passive_swimmer_ros.sim.swim import MODEL_KEYS, Hold, ParamsChanged, Reset, Swim, simulator_params_error

NODE_NAME = 'swimmer_simulator'
ACK_POLL = Duration(seconds=0.1)   # flat out: how often a wait for acknowledgements looks at the stop request
LEVELS = {'ok': OK, 'warn': WARN, 'error': ERROR}


def gait_from_message(msg: JointTrajectory, swimmer=None) -> Gait:
    """The drive of a trajectory_msgs/JointTrajectory for ``swimmer`` (raises GaitError with a reason)."""
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    return gait_from_samples(msg.joint_names, times, [p.positions for p in msg.points], swimmer=swimmer)


USAGE = f"""usage: swimmer_simulator [--ros-args -p NAME:=VALUE ... --params-file FILE -r gait:=TOPIC]

ROS 2 node '{NODE_NAME}': simulates the passive swimmer following the gait on `gait`
(trajectory_msgs/JointTrajectory, latched QoS; e.g. -r gait:=gait_optimizer/optimal_gait).
Publishes joint_states, pose, odom, markers, ~/status and /clock (publish_clock).
Service ~/reset (std_srvs/Trigger): back to the initial pose and shape, restart the gait.
Parameters:
{format_parameters(SIMULATOR_PARAMS)}"""

class SwimmerSimulatorNode(RunnableNode):
    def __init__(self, node_name: str = NODE_NAME, **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = ParameterSet(self, SIMULATOR_PARAMS, cross_check=simulator_params_error,
                                   on_change=self._on_change)
        p = self.params.values
        self.swim = Swim(p, clock_ns=lambda: self.get_clock().now().nanoseconds,
                         external_clock=self._external_clock, should_stop=self.stop_event.is_set,
                         log=self.get_logger(), on_status=self._publish_status)
        group = ReentrantCallbackGroup()
        self.pub_js = self.create_publisher(JointState, 'joint_states', STREAM_QOS)
        self.pub_pose = self.create_publisher(PoseStamped, 'pose', STREAM_QOS)
        self.pub_odom = self.create_publisher(Odometry, 'odom', STREAM_QOS)
        self.pub_markers = self.create_publisher(MarkerArray, 'markers', STREAM_QOS)
        self.pub_clock = self.create_publisher(Clock, '/clock', STREAM_QOS) if p['publish_clock'] else None
        self.pub_status = self.create_publisher(DiagnosticStatus, '~/status', LATCHED_QOS)
        self.sub_gait = self.create_subscription(JointTrajectory, 'gait', self._on_gait, LATCHED_QOS,
                                                 callback_group=group)
        self.sub_gait_volatile = self.create_subscription(JointTrajectory, 'gait', self._on_gait, INPUT_QOS,
                                                          callback_group=group)
        self.srv_reset = self.create_service(Trigger, '~/reset', self._on_reset, callback_group=group)
        self.srv_hold = self.create_service(Trigger, '~/hold', self._on_hold, callback_group=group)
        self.pub_tf = self.pub_tf_static = self.tf_rows = None
        reason = tf_available()
        if reason is None:
            from tf2_msgs.msg import TFMessage
            self.pub_tf = self.create_publisher(TFMessage, '/tf', STREAM_QOS)
            self.pub_tf_static = self.create_publisher(TFMessage, '/tf_static', LATCHED_QOS)
        else:
            self.get_logger().warning(f'no /tf: tf2_msgs is not installed ({reason}); install ros-jazzy-tf2-msgs '
                                      'or run ./run setup, which builds it; markers carry world poses')
        self._make_output()
        self._thread = threading.Thread(target=self._loop_guarded, name='simulation', daemon=True)
        self._thread.start()
        sw = self.swim.sw
        self.get_logger().info(f"waiting for a gait on {self.sub_gait.topic_name} "
                               f"(swimmer {sw.name}, stiffness {sw.stiffness}, rate {p['rate']:g} Hz, "
                               f"real_time_factor {p['real_time_factor']:g})")
        self._publish_status()

    @property
    def sw(self):
        """The swimmer being simulated (the swim's)."""
        return self.swim.sw

    def _output_publishers(self) -> dict:
        return {'js': self.pub_js, 'pose': self.pub_pose, 'odom': self.pub_odom, 'markers': self.pub_markers,
                'clock': self.pub_clock, 'tf': self.pub_tf}

    def _make_output(self) -> None:
        """Row layouts for the swimmer and frame names; with /tf the markers sit in the link frames,
        and the fixed transforms go to /tf_static.
        """
        p = self.params.values
        if self.pub_tf is None:
            self.output = OutputRows(self.sw, p['world_frame'], p['body_frame'])
            return
        self.tf_rows = TfRows(self.sw, p['world_frame'], p['body_frame'])
        self.output = OutputRows(self.sw, p['world_frame'], p['body_frame'], link_frames=self.tf_rows.frames)
        from geometry_msgs.msg import TransformStamped
        from tf2_msgs.msg import TFMessage
        msg = TFMessage()
        stamp = self.get_clock().now().to_msg()
        for parent, child, (x, y, theta) in self.tf_rows.static_transforms():
            t = TransformStamped()
            t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
            t.transform.translation.x, t.transform.translation.y = float(x), float(y)
            t.transform.rotation.z, t.transform.rotation.w = float(np.sin(theta / 2)), float(np.cos(theta / 2))
            msg.transforms.append(t)
        self.pub_tf_static.publish(msg)

    # ------------------------------------------------------------------ callbacks
    def _on_gait(self, msg: JointTrajectory):
        # Both subscriptions deliver a latched publisher's message: the second copy is ignored.
        key = (msg.header.frame_id, tuple(msg.joint_names),
               tuple((p.time_from_start.sec, p.time_from_start.nanosec, tuple(p.positions)) for p in msg.points))
        self.swim.submit_gait(key, lambda sw: gait_from_message(msg, self._gait_swimmer(msg, sw)))

    def _gait_swimmer(self, msg: JointTrajectory, sw):
        """The swimmer to follow ``msg`` with: ours, unless the gait names another swimmer
        (header.frame_id ``swimmer:<name>``): refused (GaitError), or adopted with adopt_gait_swimmer.
        """
        made_for = gait_swimmer(msg)
        if made_for is None or made_for == sw.name:
            return sw
        if not self.params.values.get('adopt_gait_swimmer', False):
            raise GaitError(f'the gait was made for swimmer {made_for}, this simulator runs {sw.name} (set '
                            f'swimmer:={made_for}, or adopt_gait_swimmer:=true to switch model with the gait)')
        from rclpy.parameter import Parameter
        change = [Parameter('swimmer', value=made_for), Parameter('swimmer_file', value='')]
        values = dict(self.params.values, swimmer=made_for, swimmer_file='')
        try:
            if joint_count_error(values, node_swimmer(values)):     # the old shape has the old joint count
                change.append(Parameter('initial_shape', Parameter.Type.DOUBLE_ARRAY, []))
        except ValueError:
            pass                                                    # refused below with the reason
        result = self.set_parameters_atomically(change)
        if not result.successful:
            raise GaitError(f'the gait was made for swimmer {made_for}; switching to it failed: {result.reason}')
        self.get_logger().info(f'adopt_gait_swimmer: switched model {sw.name} -> {made_for} for this gait')
        return node_swimmer(self.params.values)

    def _on_reset(self, request, response):
        self.swim.request(Reset())
        response.success = True
        response.message = ('reset: back to the initial pose and shape' +
                            ('; the gait restarts' if self.swim.gait is not None else '; waiting for a gait'))
        return response

    def _on_hold(self, request, response):
        running = self.swim.state == 'running' and self.swim.gait is not None
        self.swim.request(Hold())
        response.success = running
        response.message = ('hold: the drive stops at the running gait\'s next phase 0 (the body coasts to rest; '
                            'a gait or ~/reset swims again)' if running else
                            f'hold: nothing to stop ({self.swim.state})')
        return response

    def _on_change(self, changed: dict):
        self.swim.request(ParamsChanged(dict(changed)))

    def _external_clock(self) -> bool:
        use_sim = self.get_parameter('use_sim_time').value
        return bool(use_sim) and not self.params.values['publish_clock']

    def _apply_params(self, changed: dict):
        """The node's part of a parameter change (on the loop thread, the swimmer already rebuilt)."""
        p = self.params.values
        if (MODEL_KEYS | {'world_frame', 'body_frame'}) & changed.keys():
            self._make_output()
        if 'publish_clock' in changed:
            if p['publish_clock'] and self.pub_clock is None:
                self.pub_clock = self.create_publisher(Clock, '/clock', STREAM_QOS)
            elif not p['publish_clock'] and self.pub_clock is not None:
                self.destroy_publisher(self.pub_clock)
                self.pub_clock = None
            self.swim.publish_clock = self.pub_clock is not None

    # ------------------------------------------------------------------ loop thread
    def _loop_guarded(self):
        while not self.stop_event.is_set():
            try:
                self._loop()
            except IntegrationError as exc:
                if self.stop_event.is_set():
                    return
                self.swim.fail(str(exc))
            except Exception as exc:  # noqa: BLE001 - reported on ~/status; the node keeps serving
                if self.stop_event.is_set() or not self.context.ok():
                    return           # shutdown: rclpy invalidated the context under us
                self.swim.fail(f'{type(exc).__name__}: {exc}')

    def _loop(self):
        swim = self.swim
        while not self.stop_event.is_set():
            swim.handle_requests(self._apply_params)
            if swim.state != 'running':
                swim.wait(0.2)
                continue
            times, due = swim.next_batch()
            if times is None:
                swim.wait(min(0.05, 1.0 / self.params.values['rate']))
                continue
            out = swim.outputs(times)
            pose_every, marker_every = swim.output_steps()
            stamps = swim.stamps(times)
            rows = self.output.serialize(out, stamps, swim.k_next, pose_every, marker_every,
                                         self.pub_clock is not None)
            if self.tf_rows is not None and rows['index_pose'].size:
                rows['tf'] = self.tf_rows.serialize(out, stamps, rows['index_pose'])
            if due is not None and not swim.sleep_until(due):
                continue          # a request came first: re-plan with it applied (batch discarded)
            flat_out = due is None and not self._external_clock()
            swim.published += publish_rows(rows, self._output_publishers(),
                                           self._wait_acked if flat_out else None)
            swim.advance(times)

    def _wait_acked(self, publisher) -> None:
        """Flat out: block until every reliable subscriber of ``publisher`` has acknowledged all it
        was sent (so the publisher's KEEP_LAST history never drops a message one of them has not
        received); returns at once with nobody listening, and on a stop request.
        """
        while not self.stop_event.is_set():
            if publisher.get_subscription_count() == 0 or publisher.wait_for_all_acked(ACK_POLL):
                return

    # ------------------------------------------------------------------ status
    def _publish_status(self, level: str = 'ok'):
        """~/status and /diagnostics: the swim's status (sim.swim.Swim.status), values through the codec."""
        level, msg, vals = self.swim.status(level)
        try:
            status = status_message(self.get_fully_qualified_name(), self.sw.name, LEVELS[level], msg, vals)
            self.pub_status.publish(status)
            self.diagnostics.update_status(status)
        except Exception:  # noqa: BLE001 - shutting down
            pass

    def close(self):
        self.stop_event.set()
        self.swim.wake()
        self._thread.join(timeout=1.0)


def main(args=None) -> int:
    # prompt acknowledgements for the flat-out pacing (dds_profile.fast_ack_profile); a profile file
    # the user chose is kept
    os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE', fast_ack_profile())
    return run_node(NODE_NAME, lambda _argv: SwimmerSimulatorNode(), args, usage=USAGE)


if __name__ == '__main__':
    sys.exit(main())
