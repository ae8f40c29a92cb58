"""The simulator's raw-CDR output: message templates, batch serialisation, publishing.

One output step is one row per topic (joint_states; pose and odom every ``pose_every`` steps;
markers every ``marker_every`` steps; /clock when a clock publisher is given).  Rows are filled
with numpy (:class:`~passive_swimmer_ros.nodes.cdr.CdrBatch`) and published as serialized bytes.

Lossless flat-out runs: :meth:`SimOutput.publish` can publish a batch in windows of at most
``ACK_WINDOW`` messages per topic and, after each window, wait until every reliable subscriber
has acknowledged it (``wait_acked``: rclpy ``Publisher.wait_for_all_acked``).  The publishers'
history (``qos.STREAM_QOS``, KEEP_LAST 1000) then never overwrites a message a subscriber has
not received, and the run goes as fast as the slowest subscriber takes messages.
"""
from __future__ import annotations

from collections import deque

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from passive_swimmer_ros.nodes.cdr import CdrBatch, raw_publisher, stamp_parts
from passive_swimmer_ros.physics.reconstruction import se2_compose

LINK_COLORS = ((0.20, 0.45, 0.90), (0.55, 0.55, 0.55), (0.95, 0.55, 0.10))  # first, inner, last link
LINK_WIDTH = 0.02
ACK_WINDOW = 250
"""Messages per topic between two acknowledgement waits (well under the publishers' depth 1000)."""
STAMP = {'sec': ('header.stamp.sec', 'i4'), 'nsec': ('header.stamp.nanosec', 'u4')}


def _yaw_quat(theta):
    return np.sin(np.asarray(theta) / 2), np.cos(np.asarray(theta) / 2)


class SimOutput:
    """Templates for one swimmer and frame names; :meth:`publish` sends one batch of outputs."""

    def __init__(self, swimmer, world_frame: str, body_frame: str):
        self.sw = swimmer
        js = JointState()
        J = swimmer.joint_count
        js.name = list(swimmer.joint_names)
        js.position = [0.0] * J
        js.velocity = [0.0] * J
        js.effort = [0.0] * J
        slots = dict(STAMP)
        for i in range(J):
            slots[f'p{i}'] = (f'position[{i}]', 'f8')
            slots[f'v{i}'] = (f'velocity[{i}]', 'f8')
            slots[f'e{i}'] = (f'effort[{i}]', 'f8')
        self.js = CdrBatch(js, slots)
        ps = PoseStamped()
        ps.header.frame_id = world_frame
        self.pose = CdrBatch(ps, {**STAMP, 'x': ('pose.position.x', 'f8'), 'y': ('pose.position.y', 'f8'),
                                  'qz': ('pose.orientation.z', 'f8'), 'qw': ('pose.orientation.w', 'f8')})
        od = Odometry()
        od.header.frame_id = world_frame
        od.child_frame_id = body_frame
        self.odom = CdrBatch(od, {**STAMP, 'x': ('pose.pose.position.x', 'f8'), 'y': ('pose.pose.position.y', 'f8'),
                                  'qz': ('pose.pose.orientation.z', 'f8'), 'qw': ('pose.pose.orientation.w', 'f8'),
                                  'vx': ('twist.twist.linear.x', 'f8'), 'vy': ('twist.twist.linear.y', 'f8'),
                                  'wz': ('twist.twist.angular.z', 'f8')})
        self.clock = CdrBatch(Clock(), {'sec': ('clock.sec', 'i4'), 'nsec': ('clock.nanosec', 'u4')})
        ma = MarkerArray()
        mslots = {}
        for i, length in enumerate(swimmer.link_lengths):
            m = Marker()
            m.header.frame_id = world_frame
            m.ns = 'links'
            m.id = i
            m.type = Marker.CUBE
            m.action = Marker.ADD
            m.scale.x, m.scale.y, m.scale.z = float(length), LINK_WIDTH, LINK_WIDTH
            m.color.r, m.color.g, m.color.b = LINK_COLORS[0 if i == 0 else 2 if i == swimmer.link_count - 1 else 1]
            m.color.a = 1.0
            ma.markers.append(m)
            mslots[f'sec{i}'] = (f'markers[{i}].header.stamp.sec', 'i4')
            mslots[f'nsec{i}'] = (f'markers[{i}].header.stamp.nanosec', 'u4')
            for key, path in (('x', 'pose.position.x'), ('y', 'pose.position.y'),
                              ('qz', 'pose.orientation.z'), ('qw', 'pose.orientation.w')):
                mslots[f'{key}{i}'] = (f'markers[{i}].{path}', 'f8')
        self.markers = CdrBatch(ma, mslots)

    def serialize(self, out: dict, stamps_ns: np.ndarray, k0: int, pose_every: int, marker_every: int,
                  clock: bool) -> dict:
        """Rows per topic for the outputs ``out`` (SwimmerSim.outputs) of steps k0, k0 + 1, ..."""
        n = out['t'].size
        sec, nsec = stamp_parts(stamps_ns)
        a, ad, tau = out['alpha'], out['alpha_dot'], out['tau']
        cols = {}
        for i in range(a.shape[1]):
            cols.update({f'p{i}': a[:, i], f'v{i}': ad[:, i], f'e{i}': tau[:, i]})
        rows = {'js': self.js.fill(n, sec=sec, nsec=nsec, **cols)}
        k = k0 + np.arange(n)
        pidx = np.nonzero(k % pose_every == 0)[0]
        x, y, th = out['pose'][pidx, 0], out['pose'][pidx, 1], out['pose'][pidx, 2]
        qz, qw = _yaw_quat(th)
        m = pidx.size
        rows['pose'] = self.pose.fill(m, sec=sec[pidx], nsec=nsec[pidx], x=x, y=y, qz=qz, qw=qw)
        xi = out['xi'][pidx]
        rows['odom'] = self.odom.fill(m, sec=sec[pidx], nsec=nsec[pidx], x=x, y=y, qz=qz, qw=qw,
                                      vx=xi[:, 0], vy=xi[:, 1], wz=xi[:, 2])
        rows['clock'] = self.clock.fill(n, sec=sec, nsec=nsec) if clock else None
        rows['markers'] = None
        if marker_every > 0:
            idx = np.nonzero(k % marker_every == 0)[0]
            if idx.size:
                links = self.sw.link_poses(a[idx])                     # (m, N, 3) base-link frame
                world = se2_compose(out['pose'][idx][:, None, :], links)   # (m, N links, 3)
                vals = {}
                for i in range(world.shape[1]):
                    mqz, mqw = _yaw_quat(world[:, i, 2])
                    vals.update({f'sec{i}': sec[idx], f'nsec{i}': nsec[idx], f'x{i}': world[:, i, 0],
                                 f'y{i}': world[:, i, 1], f'qz{i}': mqz, f'qw{i}': mqw})
                rows['markers'] = self.markers.fill(idx.size, **vals)
        return rows

    def publish(self, rows: dict, publishers: dict, wait_acked=None) -> int:
        """Publish the rows; returns the message count.

        Without ``wait_acked`` every topic is published in one go (in time order).  With it, the
        batch is cut into windows of at most ACK_WINDOW steps (every topic's rows of the same
        stretch of time together) and ``wait_acked(publisher)`` is called for each publisher
        after each window: it returns when the subscribers have acknowledged everything.
        """
        keys = [k for k in ('clock', 'js', 'pose', 'odom', 'markers')
                if rows.get(k) is not None and publishers.get(k) is not None and rows[k].shape[0]]
        if not keys:
            return 0
        windows = 1 if wait_acked is None else -(-max(rows[k].shape[0] for k in keys) // ACK_WINDOW)
        parts = {k: np.array_split(rows[k], windows) if windows > 1 else [rows[k]] for k in keys}
        count = 0
        for w in range(windows):
            for key in keys:
                arr = parts[key][w]
                if not arr.shape[0]:
                    continue
                fn = raw_publisher(publishers[key])
                if arr.shape[0] == 1:
                    fn(arr.tobytes())
                else:
                    b = arr.tobytes()
                    size = arr.shape[1]
                    deque(map(fn, [b[i:i + size] for i in range(0, len(b), size)]), maxlen=0)
                count += arr.shape[0]
            if wait_acked is not None:
                for key in keys:
                    wait_acked(publishers[key])
        return count
