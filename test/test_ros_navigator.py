"""navigator with a real swimmer_simulator on loopback: a near goal reached through the action
~/swim_to (feedback, result, path, plan, markers, the gaits it sent), bad goals refused with a
reason (action and /goal_pose), /goal_pose goals, preemption and cancel.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from ros_helpers import NodeProcess, RosClient, assert_clean_exit, new_domain

pytestmark = pytest.mark.ros

SIM = 'passive_swimmer_ros.nodes.swimmer_simulator'
NAV = 'passive_swimmer_ros.nodes.navigator'
RTF = 10.0


@pytest.fixture(scope='module')
def graph():
    domain = new_domain()
    sim = NodeProcess.module(SIM, domain, ros_args=['-p', f'real_time_factor:={RTF}', '-p', 'rate:=50.0',
                                                    '-p', 'marker_rate:=0.0'])
    nav = NodeProcess.module(NAV, domain)
    client = RosClient(domain)
    try:
        yield sim, nav, client
    finally:
        client.close()
        rcs = [p.stop() for p in (nav, sim)]
        for p, rc in zip((nav, sim), rcs):
            assert_clean_exit(p, rc)


def _values(status) -> dict:
    from passive_swimmer_ros.codec import read_values
    return read_values(status.values)


def _latest(statuses) -> dict:
    return max((_values(s) | {'_message': s.message} for s in statuses), key=lambda v: int(v['sequence']))


def _action(cl, nav):
    from rclpy.action import ActionClient

    from passive_swimmer_interfaces.action import SwimTo
    ac = ActionClient(cl.node, SwimTo, '/navigator/swim_to')
    cl.spin_until(ac.server_is_ready, 30, 'the swim_to action server', nav)
    return ac


def _goal(x, y, frame='world', yaw=0.0, **fields):
    from passive_swimmer_interfaces.action import SwimTo
    g = SwimTo.Goal(**fields)
    g.pose.header.frame_id = frame
    g.pose.pose.position.x, g.pose.pose.position.y = x, y
    g.pose.pose.orientation.z, g.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return g


def _send(cl, ac, goal, proc, feedback=None):
    handle = cl.wait_future(ac.send_goal_async(goal, feedback_callback=feedback), 20, 'goal response', proc)
    assert handle.accepted
    return handle


def _ahead(distance: float):
    """A goal ``distance`` BL ahead of the swimmer at rest at the origin (Purcell swims toward its driven end)."""
    from passive_swimmer_ros.navigation.library import shipped_library
    from passive_swimmer_ros.navigation.pursuit import PurePursuit
    h = PurePursuit(shipped_library('purcell')).travel_heading(np.zeros(3))
    return distance * math.cos(h), distance * math.sin(h)


def test_bad_goals_are_refused_with_a_reason(graph):
    from action_msgs.msg import GoalStatus
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped

    from passive_swimmer_interfaces.action import SwimTo
    sim, nav, cl = graph
    ac = _action(cl, nav)
    cases = ((_goal(float('nan'), 0.0), 'finite'), (_goal(0.1, float('inf')), 'finite'),
             (_goal(0.1, 0.0, frame='map'), 'frame_id'), (_goal(2e4, 0.0), '1e4'),
             (_goal(0.1, 0.0, tolerance=-1.0), 'tolerance'), (_goal(0.1, 0.0, tolerance=float('nan')), 'tolerance'))
    for goal, word in cases:
        out = cl.wait_future(_send(cl, ac, goal, nav).get_result_async(), 20, 'refusal', nav)
        assert out.status == GoalStatus.STATUS_ABORTED, word
        r = out.result
        assert not r.success and r.error_code == SwimTo.Result.INVALID_GOAL, (word, r)
        assert r.error_msg.startswith('refused:') and word in r.error_msg, (word, r.error_msg)
    # the same on /goal_pose: logged and on ~/status, and nothing starts
    status = cl.collect(DiagnosticStatus, '/navigator/status', latched=True)
    pub = cl.node.create_publisher(PoseStamped, '/goal_pose', 10)
    cl.spin_until(lambda: pub.get_subscription_count() >= 1, 20, 'navigator on /goal_pose', nav)
    cl.spin_until(lambda: status, 10, 'the latched ~/status', nav)
    seq = _latest(status)['sequence']
    bad = PoseStamped()
    bad.header.frame_id = 'world'
    bad.pose.position.x = float('nan')
    pub.publish(bad)
    cl.spin_until(lambda: _latest(status)['sequence'] > seq and _latest(status)['state'] == 'refused', 10,
                  'the refusal on ~/status', nav)
    assert 'finite' in _latest(status)['_message']
    assert 'goal refused (/goal_pose)' in nav.output()
    ac.destroy()
    cl.node.destroy_publisher(pub)
    assert nav.alive() and sim.alive()


def test_a_near_goal_is_reached_with_feedback_path_plan_and_markers(graph):
    from action_msgs.msg import GoalStatus
    from nav_msgs.msg import Path
    from trajectory_msgs.msg import JointTrajectory
    from visualization_msgs.msg import MarkerArray
    sim, nav, cl = graph
    path = cl.collect(Path, '/navigator/path', latched=True)
    plan = cl.collect(Path, '/navigator/plan', latched=True)
    markers = cl.collect(MarkerArray, '/navigator/markers', latched=True)
    gaits = cl.collect(JointTrajectory, '/gait', latched=True)
    ac = _action(cl, nav)
    gx, gy = _ahead(0.3)
    fb = []
    t0 = time.monotonic()
    handle = _send(cl, ac, _goal(gx, gy, tolerance=0.05), nav, feedback=lambda m: fb.append(m.feedback))
    try:
        out = cl.wait_future(handle.get_result_async(), 40, 'the goal reached', nav)
    except AssertionError as exc:
        raise AssertionError(f'{exc}\n--- simulator output ---\n{sim.output()[-3000:]}') from None
    wall = time.monotonic() - t0
    r = out.result
    assert out.status == GoalStatus.STATUS_SUCCEEDED, (r.error_code, r.error_msg, nav.output()[-2000:])
    assert r.success and r.error_code == 0 and r.final_error <= 0.05
    assert math.hypot(r.final_pose.pose.position.x - gx, r.final_pose.pose.position.y - gy) == \
        pytest.approx(r.final_error, abs=1e-9)
    t = r.navigation_time.sec + r.navigation_time.nanosec * 1e-9
    # at least the straight-line time at the library's top speed, at most a few times it
    assert 0.3 / 0.0144 * 0.6 < t < 0.3 / 0.0143 * 4, t
    assert r.cycles >= 5 and 0.2 < r.path_length < 0.8 and r.energy > 0
    # energy: about the library's power x time (the driven joint's work)
    assert r.energy == pytest.approx(0.2911 * t, rel=0.5)
    assert wall < t / RTF * 3 + 10, f'{wall:.1f} s of wall time for {t:.1f} s of swimming'
    # feedback once per cycle, the distance coming down to the result's
    assert len(fb) >= 3
    d = [f.distance_remaining for f in fb]
    assert d[0] > 0.2 and d[-1] == pytest.approx(r.final_error, abs=1e-5)
    assert all(f.current_pose.header.frame_id == 'world' for f in fb)
    assert max(f.estimated_time_remaining.sec for f in fb) > 0
    # the path of decisions, the plan, the markers, the gaits (tagged for the simulator's swimmer)
    cl.spin_until(lambda: path and len(path[-1].poses) == r.cycles + 1, 10, 'the full path', nav)
    assert path[-1].header.frame_id == 'world'
    last = path[-1].poses[-1].pose.position
    assert (last.x, last.y) == pytest.approx((r.final_pose.pose.position.x, r.final_pose.pose.position.y), abs=1e-9)
    assert plan and len(plan[-1].poses) >= 2
    ns = {(m.ns, m.id) for m in markers[-1].markers}
    assert {('goal', 0), ('goal', 1), ('plan', 0), ('path', 0)} <= ns
    assert gaits and all(g.header.frame_id == 'swimmer:purcell' and g.joint_names == ['alpha1'] for g in gaits)
    assert 'gait rejected' not in sim.output()
    # on from there with a heading, 0.2 BL further along the direction of travel: the law steers the
    # position only (docs/navigation.md), so the goal ends either way within max_cycles, with the heading error
    from passive_swimmer_ros.navigation.library import shipped_library
    from passive_swimmer_ros.navigation.online import yaw_of
    from passive_swimmer_ros.navigation.pursuit import PurePursuit
    from passive_swimmer_interfaces.action import SwimTo
    q = r.final_pose.pose.orientation
    x0, y0 = r.final_pose.pose.position.x, r.final_pose.pose.position.y
    h = PurePursuit(shipped_library('purcell')).travel_heading((x0, y0, yaw_of(q.x, q.y, q.z, q.w)))
    handle = _send(cl, ac, _goal(x0 + 0.2 * math.cos(h), y0 + 0.2 * math.sin(h), yaw=h, use_heading=True,
                                 heading_tolerance=0.5, max_cycles=30), nav)
    out = cl.wait_future(handle.get_result_async(), 40, 'the goal with a heading', nav)
    r = out.result
    if out.status == GoalStatus.STATUS_SUCCEEDED:
        assert r.final_error <= 0.05 and r.heading_error <= 0.5
    else:
        assert r.error_code == SwimTo.Result.NOT_REACHED and 'max_cycles' in r.error_msg and r.cycles == 30, r
    ac.destroy()


def test_goal_pose_goals_preemption_and_cancel_within_a_cycle(graph):
    from action_msgs.msg import GoalStatus
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped

    from passive_swimmer_interfaces.action import SwimTo
    sim, nav, cl = graph
    status = cl.collect(DiagnosticStatus, '/navigator/status', latched=True)
    pub = cl.node.create_publisher(PoseStamped, '/goal_pose', 10)
    cl.spin_until(lambda: pub.get_subscription_count() >= 1, 20, 'navigator on /goal_pose', nav)
    far = PoseStamped()
    far.header.frame_id = 'world'
    far.pose.position.x, far.pose.position.y = 3.0, 2.0
    far.pose.orientation.w = 1.0
    pub.publish(far)

    def navigating_topic():
        v = _latest(status) if status else {}
        return v.get('state') == 'navigating' and v.get('source') == 'topic' and v.get('cycles', 0) >= 1
    cl.spin_until(navigating_topic, 20, 'the /goal_pose goal running', nav)
    # an action goal preempts it; then cancel it: CANCELED at once
    ac = _action(cl, nav)
    fb = []
    handle = _send(cl, ac, _goal(-3.0, 2.0), nav, feedback=lambda m: fb.append(m.feedback))
    cl.spin_until(lambda: len(fb) >= 2, 20, 'feedback', nav)
    assert 'preempted by a new goal' in nav.output()
    t0 = time.monotonic()
    cancel = cl.wait_future(handle.cancel_goal_async(), 10, 'cancel response', nav)
    assert len(cancel.goals_canceling) == 1
    out = cl.wait_future(handle.get_result_async(), 10, 'cancelled result', nav)
    took = time.monotonic() - t0
    assert out.status == GoalStatus.STATUS_CANCELED, (out.status, out.result.error_msg)
    assert not out.result.success and out.result.error_code == SwimTo.Result.CANCELED
    assert out.result.error_msg.startswith('cancelled')
    assert took < 1.0, f'cancel took {took:.2f} s'
    cl.spin_until(lambda: _latest(status)['state'] == 'cancelled', 5, 'state cancelled', nav)
    ac.destroy()
    cl.node.destroy_publisher(pub)


def test_goal_pose_alone_reaches_a_goal_without_the_interface_package():
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped

    from test_ros_without_optional_packages import _hiding
    env = _hiding('passive_swimmer_interfaces')
    domain = new_domain()
    sim = NodeProcess.module(SIM, domain, env_extra=env, ros_args=['-p', f'real_time_factor:={RTF}',
                                                                   '-p', 'rate:=50.0', '-p', 'marker_rate:=0.0'])
    nav = NodeProcess.module(NAV, domain, env_extra=env)
    try:
        with RosClient(domain) as cl:
            status = cl.collect(DiagnosticStatus, '/navigator/status', latched=True)
            pub = cl.node.create_publisher(PoseStamped, '/goal_pose', 10)
            cl.spin_until(lambda: pub.get_subscription_count() >= 1 and status, 30, 'navigator up', nav)
            goal = PoseStamped()
            goal.header.frame_id = ''                       # empty: the world frame
            goal.pose.position.x, goal.pose.position.y = _ahead(0.15)
            goal.pose.orientation.w = 1.0
            pub.publish(goal)
            cl.spin_until(lambda: _latest(status)['state'] in ('reached', 'failed'), 40, 'the goal reached', nav)
            v = _latest(status)
    finally:
        rcs = [p.stop() for p in (nav, sim)]
    for p, rc in zip((nav, sim), rcs):
        assert_clean_exit(p, rc)
    assert v['state'] == 'reached', v
    assert v['distance_remaining'] <= 0.05 and v['source'] == 'topic' and v['cycles'] >= 2
    assert nav.output().count('passive_swimmer_interfaces is not installed') == 1
    assert 'the action ~/swim_to is skipped; goals on /goal_pose' in nav.output()


def test_hold_at_end_stops_the_swimmer_at_a_reached_goal_and_the_next_goal_swims_again():
    """hold_at_end: a reached goal calls the simulator's ~/hold (the driven joint comes to rest); a new
    goal sends its first gait again and the swimmer swims on.
    """
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    domain = new_domain()
    sim = NodeProcess.module(SIM, domain, ros_args=['-p', f'real_time_factor:={RTF}', '-p', 'rate:=50.0',
                                                    '-p', 'marker_rate:=0.0'])
    nav = NodeProcess.module(NAV, domain, ros_args=['-p', 'hold_at_end:=true'])
    try:
        with RosClient(domain) as cl:
            status = cl.collect(DiagnosticStatus, '/navigator/status', latched=True)
            sim_status = cl.collect(DiagnosticStatus, '/swimmer_simulator/status', latched=True)
            js = cl.collect(JointState, 'joint_states')
            pub = cl.node.create_publisher(PoseStamped, '/goal_pose', 10)
            cl.spin_until(lambda: pub.get_subscription_count() >= 1 and status, 30, 'navigator up', nav)

            def send(distance):
                goal = PoseStamped()
                goal.header.frame_id = 'world'
                goal.pose.position.x, goal.pose.position.y = _ahead(distance)
                goal.pose.orientation.w = 1.0
                pub.publish(goal)
            send(0.15)
            cl.spin_until(lambda: _latest(status)['state'] in ('reached', 'failed'), 60, 'the goal reached', nav)
            assert _latest(status)['state'] == 'reached', _latest(status)
            cl.spin_until(lambda: sim_status and _latest(sim_status).get('holding') is True
                          and 'next_gait_at' not in _latest(sim_status), 30, 'the simulator holding', sim)
            cl.spin_for(1.0)                                   # past the blend (0.1 s of wall time at RTF 10)
            n = len(js)
            cl.spin_for(0.5)
            held = np.array([m.position[0] for m in js[n:]])
            assert held.size > 10 and np.ptp(held) < 1e-9, np.ptp(held)
            send(0.3)                                          # the next goal: the first gait is sent again
            cl.spin_until(lambda: _latest(sim_status).get('holding') is False, 30, 'swimming again', sim)
            n = len(js)
            cl.spin_for(0.5)
            assert np.ptp([m.position[0] for m in js[n:]]) > 0.05
    finally:
        rcs = [p.stop() for p in (nav, sim)]
    for p, rc in zip((nav, sim), rcs):
        assert_clean_exit(p, rc)
    assert 'hold: asked the simulator to stop' in nav.output()


def test_a_goal_behind_is_reached_with_the_gait_the_simulator_reports():
    """0.3 BL straight behind (Purcell travels towards -x): a turn-about of about 50 cycles.  The navigator
    follows the simulator's status to know which gait runs from which stamp, measures only whole cycles of
    it, and keeps the side of its turn (it once learned turns from windows of other gaits and swam away).
    """
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    domain = new_domain()
    sim = NodeProcess.module(SIM, domain, ros_args=['-p', 'real_time_factor:=25.0', '-p', 'rate:=50.0',
                                                    '-p', 'marker_rate:=0.0'])
    nav = NodeProcess.module(NAV, domain)
    try:
        with RosClient(domain) as cl:
            status = cl.collect(DiagnosticStatus, '/navigator/status', latched=True)
            pub = cl.node.create_publisher(PoseStamped, '/goal_pose', 10)
            cl.spin_until(lambda: pub.get_subscription_count() >= 1 and status, 30, 'navigator up', nav)
            gx, gy = _ahead(-0.3)
            goal = PoseStamped()
            goal.header.frame_id = 'world'
            goal.pose.position.x, goal.pose.position.y = gx, gy
            goal.pose.orientation.w = 1.0
            t0 = time.monotonic()
            pub.publish(goal)
            cl.spin_until(lambda: _latest(status)['state'] in ('reached', 'failed'), 45, 'the goal reached', nav)
            wall = time.monotonic() - t0
            v = _latest(status)
    finally:
        rcs = [p.stop() for p in (nav, sim)]
    for p, rc in zip((nav, sim), rcs):
        assert_clean_exit(p, rc)
    assert v['state'] == 'reached', (v, nav.output()[-2000:])
    assert v['distance_remaining'] <= 0.05 and v['cycles'] <= 250, v
    assert 'gait rejected' not in sim.output()
    print(f"goal behind: {v['cycles']} cycles, {v['navigation_time']:.1f} s swum, {wall:.1f} s wall")


def test_bringup_swims_to_a_goal_and_records_it(tmp_path):
    import json
    import subprocess
    import sys

    from passive_swimmer_ros.nodes.environment import ros_environment
    out = tmp_path / 'run'
    gx, gy = _ahead(0.15)
    p = subprocess.run([sys.executable, '-m', 'passive_swimmer_ros.nodes.bringup', f'--goal={gx!r},{gy!r}',
                        '--real-time-factor', '20', '--rate', '50', '--no-gif', '--output', str(out)],
                       capture_output=True, text=True, timeout=120, env=ros_environment(new_domain()))
    assert p.returncode == 0, p.stdout + p.stderr
    assert 'swims to' in p.stdout and 'reached' in p.stdout
    s = json.loads((out / 'summary.json').read_text())
    assert s['reached'] and s['navigation']['distance_remaining'] <= 0.05
    assert set(s['exit_codes']) == {'swimmer_simulator', 'navigator', 'bag_recorder'}
    assert all(c == 0 for c in s['exit_codes'].values()), s['exit_codes']
    topics = s['bag']['topics']
    assert s['bag']['finalised'] and topics['/goal_pose'] == 1 and topics['/navigator/path'] >= 2
    assert topics['/gait'] >= 1 and topics['/joint_states'] > 100 and topics['/navigator/markers'] >= 1
    assert len(s['path']) == s['navigation']['cycles'] + 1
    # bad goals: one line, exit 2 (the bring-up's argument check)
    from passive_swimmer_ros.nodes import bringup
    for bad in ('--goal=nan,0', '--goal=1', '--goal=2e4,0', '--goal=1,2,3,4'):
        assert bringup.main([bad, '--output', str(tmp_path / 'bad')]) == 2, bad
    assert not (tmp_path / 'bad').exists()


def test_a_gait_the_simulator_rejects_ends_the_goal_with_its_reason():
    from action_msgs.msg import GoalStatus

    from passive_swimmer_interfaces.action import SwimTo
    domain = new_domain()
    sim = NodeProcess.module(SIM, domain, ros_args=['-p', 'swimmer:=tlink'])      # the navigator's library: purcell
    nav = NodeProcess.module(NAV, domain)
    try:
        with RosClient(domain) as cl:
            cl.spin_until(lambda: cl.node.count_subscribers('/gait') >= 2, 30, 'the simulator on /gait', sim)
            ac = _action(cl, nav)
            out = cl.wait_future(_send(cl, ac, _goal(0.3, 0.0), nav).get_result_async(), 30, 'the result', nav)
            ac.destroy()
    finally:
        rcs = [p.stop() for p in (nav, sim)]
    for p, rc in zip((nav, sim), rcs):
        assert_clean_exit(p, rc)
    assert out.status == GoalStatus.STATUS_ABORTED
    r = out.result
    assert r.error_code == SwimTo.Result.SIMULATOR_FAILED, (r.error_code, r.error_msg)
    assert 'rejected the gait' in r.error_msg and 'made for swimmer purcell' in r.error_msg, r.error_msg


def test_a_restarted_simulator_is_followed_from_its_new_stamps():
    from action_msgs.msg import GoalStatus
    domain = new_domain()
    sim_args = ['-p', f'real_time_factor:={RTF}', '-p', 'rate:=50.0', '-p', 'marker_rate:=0.0',
                '-p', 'publish_clock:=true']                       # stamps = simulated time from 0
    sim = NodeProcess.module(SIM, domain, ros_args=sim_args)
    nav = NodeProcess.module(NAV, domain)
    sim2 = None
    try:
        with RosClient(domain) as cl:
            cl.spin_until(lambda: cl.node.count_subscribers('/gait') >= 2, 30, 'the simulator on /gait', sim)
            ac = _action(cl, nav)
            fb = []
            handle = _send(cl, ac, _goal(*_ahead(3.0)), nav, feedback=lambda m: fb.append(m.feedback))
            cl.spin_until(lambda: len(fb) >= 3, 30, 'feedback', nav)
            assert sim.stop() == 0
            t_before = fb[-1].navigation_time.sec
            n_before = len(fb)
            sim2 = NodeProcess.module(SIM, domain, ros_args=sim_args)   # gets the latched gait, starts at t = 0

            def after_restart():
                """The feedback from the first stamp that went back on (the old simulator's last ones may come late)."""
                s = [f.current_pose.header.stamp.sec + 1e-9 * f.current_pose.header.stamp.nanosec for f in fb]
                back = [i for i in range(n_before, len(s)) if s[i] < s[i - 1] - 1.0]
                return fb[back[0]:] if back else []
            cl.spin_until(lambda: len(after_restart()) >= 2, 40, 'feedback from the new simulator', sim2)
            assert 'pose stamps went back' in nav.output()
            new = after_restart()
            assert new[-1].cycles > new[0].cycles >= fb[n_before - 1].cycles
            assert new[-1].navigation_time.sec >= t_before           # the time swum before the restart is kept
            cl.wait_future(handle.cancel_goal_async(), 10, 'cancel', nav)
            out = cl.wait_future(handle.get_result_async(), 10, 'result', nav)
            assert out.status == GoalStatus.STATUS_CANCELED
            ac.destroy()
    finally:
        procs = [p for p in (nav, sim, sim2) if p is not None]
        rcs = [p.stop() for p in procs]
    for p, rc in zip(procs, rcs):
        assert_clean_exit(p, rc)
