"""swimmer_simulator: the integrator against the physics, then the node through its topics."""
from __future__ import annotations

import signal
import time

import numpy as np
import pytest

from ros_helpers import NodeProcess, RosClient, assert_clean_exit, deep_qos, new_domain

from test_simulation import DRIVE, PERIOD, samples

from passive_swimmer_ros.physics import evaluate_chain, fourier, make_frame, make_swimmer
from passive_swimmer_ros.physics.reconstruction import se2_between, se2_compose

MODULE = 'passive_swimmer_ros.nodes.swimmer_simulator'


def trajectory(coeffs=DRIVE, period=PERIOD, n=100, names=('alpha1', 'alpha2')):
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    t, a = samples(coeffs, period, n)
    msg = JointTrajectory()
    msg.joint_names = list(names)
    for tk, ak in zip(t, a):
        ns = int(round(tk * 1e9))
        msg.points.append(JointTrajectoryPoint(positions=[float(ak)] + [0.0] * (len(names) - 1),
                                               time_from_start=Duration(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)))
    return msg


def values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def latest(statuses) -> dict:
    """Status messages may arrive out of order (latched history vs live): take the newest."""
    return max((values(s) for s in statuses), key=lambda v: int(v['sequence']))


def test_cdr_layout_rows_deserialize_with_rclpy():
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from passive_swimmer_ros.sim.cdr import CdrLayout, default_message, stamp_parts
    js = default_message('sensor_msgs/msg/JointState')
    js.name = ['alpha1', 'alpha2']
    js.position, js.velocity, js.effort = np.zeros(2), np.zeros(2), np.zeros(2)
    slots = {'sec': ('header.stamp.sec', 'i4'), 'nsec': ('header.stamp.nanosec', 'u4'),
             'p0': ('position[0]', 'f8'), 'p1': ('position[1]', 'f8'), 'e1': ('effort[1]', 'f8')}
    b = CdrLayout('sensor_msgs/msg/JointState', js, slots)
    rng = np.random.default_rng(3)
    sec, nsec = stamp_parts(np.array([0, 1_500_000_000, 12_345_678_901]))
    p0, p1, e1 = rng.normal(size=(3, 3))
    rows = b.fill(3, sec=sec, nsec=nsec, p0=p0, p1=p1, e1=e1)
    for i in range(3):
        m = deserialize_message(rows[i].tobytes(), JointState)
        assert (m.header.stamp.sec, m.header.stamp.nanosec) == (int(sec[i]), int(nsec[i]))
        assert m.position.tolist() == [p0[i], p1[i]] and m.effort[1] == e1[i] and m.name == ['alpha1', 'alpha2']


# ------------------------------------------------------------------ the node through its topics

@pytest.mark.ros
def test_topics_and_mean_speed_match_the_prediction_within_one_percent():
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray

    from passive_swimmer_ros.nodes.qos import LATCHED_QOS
    domain = new_domain()
    cycles = 5
    proc = NodeProcess.module(MODULE, domain, ros_args=[
        '-p', 'real_time_factor:=20.0', '-p', f'max_cycles:={cycles}', '-p', 'publish_clock:=true',
        '-p', 'initial_pose:=[1.0, 2.0, 0.5]', '-p', 'frame:=middle'])
    try:
        with RosClient(domain) as cl:
            # raw subscriptions (deserialized afterwards) so this client keeps up with the burst
            raw = {name: cl.collect(t, name, raw=True, qos=deep_qos()) for name, t in (
                ('joint_states', JointState), ('pose', PoseStamped), ('odom', Odometry), ('markers', MarkerArray),
                ('/clock', Clock))}
            js, pose = raw['joint_states'], raw['pose']
            status = cl.collect(DiagnosticStatus, '/swimmer_simulator/status', latched=True)
            pub = cl.node.create_publisher(JointTrajectory, 'gait', LATCHED_QOS)
            topics = ('/joint_states', '/pose', '/odom', '/markers', '/clock')
            cl.spin_until(lambda: status and pub.get_subscription_count() > 0 and
                          all(cl.node.count_publishers(t) > 0 for t in topics), 20, 'simulator up', proc)
            cl.spin_for(0.5)                     # let every endpoint pair match before it publishes
            pub.publish(trajectory())
            n_out = int(round(cycles * PERIOD * 100)) + 1
            cl.spin_until(lambda: status and latest(status)['state'] == 'finished' and 'predicted_speed'
                          in latest(status) and len(js) >= n_out and len(pose) >= n_out, 30,
                          'five cycles', proc)
            cl.spin_for(0.3)
            st = latest(status)
    finally:
        rc = proc.stop()
    assert_clean_exit(proc, rc)
    from rclpy.serialization import deserialize_message
    js, pose, odom, markers, clock = ([deserialize_message(b, t) for b in raw[name]] for name, t in (
        ('joint_states', JointState), ('pose', PoseStamped), ('odom', Odometry), ('markers', MarkerArray),
        ('/clock', Clock)))

    assert len(js) == len(pose) == len(odom) == n_out == len(clock)      # nothing lost, nothing extra
    stamp = lambda m: m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec  # noqa: E731
    t = np.array([stamp(m) for m in js])
    assert np.allclose(t, np.arange(n_out) / 100.0, atol=1e-9)           # sim time from 0 (publish_clock)
    assert np.allclose([c.clock.sec + 1e-9 * c.clock.nanosec for c in clock], t, atol=1e-9)
    assert js[0].name == ['alpha1', 'alpha2']
    q = np.array([m.position for m in js])
    qd = np.array([m.velocity for m in js])
    eff = np.array([m.effort for m in js])
    sw = make_swimmer('purcell')
    a1, da1 = fourier.evaluate_at(DRIVE, t / PERIOD)
    assert np.allclose(q[:, 0], a1, atol=1e-12) and np.allclose(qd[:, 0], da1 / PERIOD, atol=1e-12)
    assert q[0, 1] == 0.0                                                 # initial_shape alpha2
    assert np.allclose(eff[:, 1], -0.01 * q[:, 1])                        # spring torque
    assert np.allclose(eff[:, 0], sw.torques(q, qd)[:, 0], rtol=0, atol=1e-8 * np.abs(eff[:, 0]).max())
    P = np.array([[m.pose.position.x, m.pose.position.y, 2 * np.arctan2(m.pose.orientation.z, m.pose.orientation.w)]
                  for m in pose])
    assert pose[0].header.frame_id == 'world' and odom[0].child_frame_id == 'middle_link'
    assert np.allclose(P[0], [1.0, 2.0, 0.5])
    tw = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z] for m in odom])
    assert np.allclose(tw, sw.body_velocity(q, qd), rtol=0, atol=1e-8 * np.abs(tw).max())
    assert np.allclose(qd[:, 1], sw.passive_rates(q, qd[:, :1])[:, 0], rtol=0,
                       atol=1e-8 * np.abs(qd[:, 1]).max())
    # markers: 10 Hz, three links, each at the origin of its link's TF frame (test_ros_tf.py checks /tf)
    assert len(markers) == cycles * PERIOD * 10 + 1
    m0 = markers[10]
    assert [m.id for m in m0.markers] == [0, 1, 2]
    assert [m.header.frame_id for m in m0.markers] == ['link_1', 'link_2', 'link_3']
    assert all(m.pose.position.x == 0.0 and m.pose.orientation.w == 1.0 for m in m0.markers)

    # mean speed over whole cycles after the first, from the pose topic, vs the physics
    ev_mid = evaluate_chain(sw, DRIVE, PERIOD, frame='middle')
    ev_com = evaluate_chain(sw, DRIVE, PERIOD, frame='com-mean')
    frame = make_frame(sw, 'com-mean')
    speeds_mid, speeds_com = [], []
    for n in range(1, cycles):
        i0, i1 = int(round(n * PERIOD * 100)), int(round((n + 1) * PERIOD * 100))
        d = se2_between(P[i0], P[i1])
        speeds_mid.append(np.hypot(d[0], d[1]) / PERIOD)
        g0 = se2_compose(P[i0], frame.offset(q[i0])[0])
        g1 = se2_compose(P[i1], frame.offset(q[i1])[0])
        dc = se2_between(g0, g1)
        speeds_com.append(np.hypot(dc[0], dc[1]) / PERIOD)
    assert abs(np.mean(speeds_mid) / ev_mid.speed - 1) < 0.01
    assert abs(np.mean(speeds_com) / ev_com.speed - 1) < 0.01
    assert abs(speeds_mid[-1] / ev_mid.speed - 1) < 1e-6                 # limit cycle reached
    # the node's own per-cycle report agrees
    assert int(st['cycles_completed']) == cycles
    assert abs(float(st['speed_error_percent'])) < 1.0
    assert float(st['mean_speed']) == pytest.approx(np.mean(speeds_mid), rel=1e-9)
    assert float(st['predicted_speed']) == pytest.approx(ev_mid.speed, rel=1e-9)


@pytest.mark.ros
def test_bad_gaits_are_rejected_and_the_previous_gait_keeps_running():
    from diagnostic_msgs.msg import DiagnosticStatus
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from passive_swimmer_ros.nodes.qos import LATCHED_QOS
    domain = new_domain()
    proc = NodeProcess.module(MODULE, domain, ros_args=['--params-file', 'config/swimmer_simulator.yaml',
                                                        '-p', 'real_time_factor:=4.0', '-p', 'publish_clock:=true',
                                                        '-p', 'transition_time:=0.5'])
    try:
        with RosClient(domain) as cl:
            status = cl.collect(DiagnosticStatus, '/swimmer_simulator/status', latched=True)
            js = cl.collect(JointState, 'joint_states')
            pub = cl.node.create_publisher(JointTrajectory, 'gait', LATCHED_QOS)
            cl.spin_until(lambda: pub.get_subscription_count() > 0, 20, 'simulator subscribed', proc)
            pub.publish(trajectory())
            cl.spin_until(lambda: status and latest(status)['state'] == 'running', 10, 'running', proc)
            empty = JointTrajectory(joint_names=['alpha1'])
            wrong = trajectory(names=('a', 'b'))
            ramp = trajectory()
            for i, p in enumerate(ramp.points):
                p.positions = [0.01 * i, 0.0]
            back = trajectory()
            back.points[5].time_from_start = back.points[3].time_from_start
            for bad in (empty, wrong, ramp, back):
                n = proc.output().count('gait rejected')     # counted before publishing: no race
                pub.publish(bad)
                cl.spin_until(lambda n=n: proc.output().count('gait rejected') > n, 15, 'the rejection', proc)
            cl.spin_for(0.3)
            st = latest(status)
            assert st['state'] == 'running' and float(st['gait_period']) == PERIOD
            log = proc.output()
            for word in ('at least 4 points', 'joint names', 'not periodic', 'increase strictly'):
                assert word in log, word
            assert log.count('gait rejected') == 4
            # a good new gait is blended in smoothly
            n_before = len(js)
            pub.publish(trajectory(np.array([0.2, 0.6, 0.3]), 3.0))
            cl.spin_until(lambda: float(latest(status).get('gait_period', 0)) == 3.0, 10, 'new gait', proc)
            cl.spin_for(1.0)
            assert proc.alive()
            n_switch = len(js)
            # parameters: refused with a reason, accepted ones change the model on the fly
            node = 'swimmer_simulator'
            for bad, word in (({'stiffness': -1.0}, 'stiffness'), ({'swimmer': 'eel'}, 'purcell'),
                              ({'initial_shape': [0.0, 9.0]}, 'initial_shape'), ({'integrator': 'euler'}, 'dop853'),
                              ({'max_cycles': -2}, 'max_cycles')):
                (r,) = cl.set_parameters(node, proc=proc, **bad)
                assert not r.successful and word in r.reason, (bad, r.reason)
            assert cl.set_parameters(node, proc=proc, stiffness=0.02)[0].successful
            cl.spin_until(lambda: latest(status).get('predicted_speed') and
                          'stiffness=0.02' in proc.output(), 10, 'new model', proc)
            # ~/reset: back to the initial pose, the gait restarts
            from std_srvs.srv import Trigger
            from geometry_msgs.msg import PoseStamped
            poses = cl.collect(PoseStamped, 'pose')
            cl.spin_for(0.3)
            r = cl.call(Trigger, '/swimmer_simulator/reset', proc=proc)
            assert r.success and 'reset' in r.message
            assert max(np.hypot(m.pose.position.x, m.pose.position.y) for m in poses) > 5e-3
            cl.spin_until(lambda: any(np.hypot(m.pose.position.x, m.pose.position.y) < 1e-3
                                      for m in poses[-20:]), 10, 'pose back at the origin', proc)
            assert int(latest(status)['cycles_completed']) == 0
            # ~/hold: the drive stops at the next phase 0, the outputs go on, alpha1 still
            r = cl.call(Trigger, '/swimmer_simulator/hold', proc=proc)
            assert r.success and 'next phase 0' in r.message, r.message
            cl.spin_until(lambda: latest(status).get('holding') in (True, 'true', 'True')
                          and 'next_gait_at' not in latest(status), 15, 'holding', proc)
            cl.spin_for(1.5)                                       # past the 0.5 s blend (simulated, rtf 4)
            n_hold = len(js)
            cl.spin_for(0.5)
            held = np.array([m.position[0] for m in js[n_hold:]])
            assert held.size > 10 and np.ptp(held) < 1e-9, np.ptp(held)
    finally:
        rc = proc.stop(signal.SIGTERM)
    assert_clean_exit(proc, rc)
    q = np.array([m.position[0] for m in js])
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in js])
    assert np.all(np.diff(t) > 0)
    q = q[:n_switch]
    assert np.max(np.abs(np.diff(q))) < 0.035, 'alpha1 continuous across the gait change'
    assert 'at phase' in proc.output()
    assert n_switch > n_before


@pytest.mark.ros
def test_real_time_rate_and_external_clock():
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from passive_swimmer_ros.nodes.qos import LATCHED_QOS, STREAM_QOS
    domain = new_domain()
    proc = NodeProcess.module(MODULE, domain, ros_args=['-p', 'pose_rate:=25.0'])  # real time, 100 Hz
    ext = NodeProcess.module(MODULE, domain, ros_args=['-r', '__node:=follower', '-r', 'joint_states:=follower/js',
                                                       '-p', 'use_sim_time:=true', '-p', 'real_time_factor:=0.0'])
    try:
        with RosClient(domain) as cl:
            from geometry_msgs.msg import PoseStamped
            js = cl.collect(JointState, 'joint_states')
            poses = cl.collect(PoseStamped, 'pose')
            fjs = cl.collect(JointState, 'follower/js')
            pub = cl.node.create_publisher(JointTrajectory, 'gait', LATCHED_QOS)
            clk = cl.node.create_publisher(Clock, '/clock', STREAM_QOS)
            cl.spin_until(lambda: pub.get_subscription_count() >= 2, 20, 'both subscribed', proc)
            cl.spin_until(lambda: clk.get_subscription_count() >= 1, 20, 'follower on /clock', ext)
            for _ in range(5):
                clk.publish(Clock(clock=_time(100.0)))
                cl.spin_for(0.1)
            pub.publish(trajectory())
            cl.spin_until(lambda: len(js) > 5, 10, 'real-time output', proc)
            t0, n0 = time.monotonic(), len(js)
            for k in range(1, 11):            # the follower advances with /clock only
                clk.publish(Clock(clock=_time(100.0 + 0.05 * k)))
                cl.spin_for(0.1)
            wall, n = time.monotonic() - t0, len(js) - n0
            fstamp = lambda: fjs[-1].header.stamp.sec + 1e-9 * fjs[-1].header.stamp.nanosec  # noqa: E731
            cl.spin_until(lambda: fjs and fstamp() >= 100.5 - 1e-6, 15, 'follower at /clock 100.5', ext)
            cl.spin_for(0.3)
    finally:
        rcs = [p.stop() for p in (proc, ext)]
    for p, rc in zip((proc, ext), rcs):
        assert_clean_exit(p, rc)
    rate = n / wall
    assert 80 < rate < 120, f'{rate:.1f} Hz'
    own = [m for m in poses if m.header.stamp.sec < 1000 or abs(m.header.stamp.sec - js[-1].header.stamp.sec) < 100]
    pst = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in own if m.header.stamp.sec > 1000])
    assert np.allclose(np.diff(pst), 0.04, atol=1e-6), 'pose_rate 25 Hz'
    st = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in js])
    assert np.allclose(np.diff(st), 0.01, atol=1e-6)
    assert abs(st[-1] - time.time()) < 5.0        # real-time stamps are wall-clock ROS time
    ft = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in fjs])
    assert fjs, ext.output()
    assert ft[0] >= 100.0 - 1e-9 and abs(ft[-1] - 100.5) < 1e-6
    assert np.allclose(np.diff(ft), 0.01, atol=1e-6)


def _time(t):
    from builtin_interfaces.msg import Time
    ns = int(round(t * 1e9))
    return Time(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)


@pytest.mark.ros
def test_ctrl_c_while_simulating_flat_out_exits_cleanly():
    from trajectory_msgs.msg import JointTrajectory

    from passive_swimmer_ros.nodes.qos import LATCHED_QOS
    domain = new_domain()
    proc = NodeProcess.module(MODULE, domain, ros_args=['-p', 'real_time_factor:=0.0'])
    with RosClient(domain) as cl:
        pub = cl.node.create_publisher(JointTrajectory, 'gait', LATCHED_QOS)
        cl.spin_until(lambda: pub.get_subscription_count() > 0, 20, 'simulator subscribed', proc)
        pub.publish(trajectory())
        cl.spin_until(lambda: 'gait accepted' in proc.output(), 10, 'gait accepted', proc)
        cl.spin_for(0.5)
    rc = proc.stop(signal.SIGINT, timeout=10)
    assert_clean_exit(proc, rc)
