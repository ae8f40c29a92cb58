"""Ctrl-C while a node is still starting (importing numpy, scipy, rclpy): one line, no traceback."""
from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from ros_helpers import new_domain

from passive_swimmer_ros.nodes.environment import ros_environment

pytestmark = pytest.mark.ros


@pytest.mark.parametrize('delay', [0.15, 0.2, 0.25, 0.3, 0.4, 0.8])
def test_ctrl_c_during_start_up_prints_one_line(delay):
    """A Ctrl-C while the node imports (numpy, rclpy, messages) or starts: exit 0, no traceback, and
    at most the one start-up line.  Measured before the node deferred such signals: one in ~30 starts
    interrupted inside rclpy's import of its C extension, which then exited 1 claiming the library was
    missing, or swallowed the interrupt and ran on (CI timed out waiting for it).
    """
    env = ros_environment(new_domain())
    proc = subprocess.Popen([sys.executable, '-m', 'passive_swimmer_ros.nodes.gait_optimizer'], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    assert 'Traceback' not in out and 'KeyboardInterrupt' not in out, out
    lines = [line for line in out.splitlines() if line.strip()]
    assert proc.returncode == 0, out           # stopped as asked, whenever the signal came
    if 'interrupted during start-up' in out:
        assert lines == ['gait_optimizer: interrupted during start-up'], out


def test_sigint_on_sim_time_leaves_no_unretrieved_exception():
    """Nodes on sim time (the simulator publishing /clock at its output rate, the optimizer following
    it): rclpy's executor shutdown used to leave queued callbacks failing on its destroyed guard
    condition ("The following exception was never retrieved") -- the runner drains them first.
    """
    from trajectory_msgs.msg import JointTrajectory

    from passive_swimmer_ros.nodes.qos import LATCHED_QOS
    from ros_helpers import NodeProcess, RosClient, assert_clean_exit
    from test_ros_simulator import trajectory
    domain = new_domain()
    sim = NodeProcess.module('passive_swimmer_ros.nodes.swimmer_simulator', domain, ros_args=[
        '-p', 'use_sim_time:=true', '-p', 'publish_clock:=true', '-p', 'real_time_factor:=2.0'])
    opt = NodeProcess.module('passive_swimmer_ros.nodes.gait_optimizer', domain, ros_args=['-p', 'use_sim_time:=true'])
    try:
        with RosClient(domain) as cl:
            pub = cl.node.create_publisher(JointTrajectory, 'gait', LATCHED_QOS)
            cl.spin_until(lambda: pub.get_subscription_count() > 0 and cl.node.count_publishers('/clock'), 30,
                          'simulator up', sim)
            pub.publish(trajectory())
            cl.spin_for(3.0)
    finally:
        rcs = [p.stop(signal.SIGINT) for p in (sim, opt)]
    for p, rc in zip((sim, opt), rcs):
        assert_clean_exit(p, rc)
        assert 'never retrieved' not in p.output(), p.output()[-2000:]
