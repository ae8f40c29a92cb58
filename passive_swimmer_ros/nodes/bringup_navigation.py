"""passive_swimmer_bringup --goal X,Y[,HEADING]: simulator + navigator + recorder, one swim to a goal.

No optimizer: the navigator's gait library holds the gaits.  The simulator listens to the
navigator's ``gait`` (not remapped), publishes /clock (stamps = simulated time) and runs
``max_cycles`` 0 (the navigator decides when the swim is over).  The goal goes on /goal_pose
(recorded, as RViz's goal tool would send it); a goal with a heading goes through the action
``/navigator/swim_to`` with ``use_heading`` when the interface package is there.  The bring-up
follows ``/navigator/status`` until the goal ends (reached, failed, cancelled), stops the children
(simulator, navigator, recorder last) and writes the summary, the bag and the GIF with the goal
and the navigator's path drawn in.
"""
from __future__ import annotations

import math
import time

from passive_swimmer_ros.codec import dumps

NAV_TOPICS = ['/joint_states', '/pose', '/odom', '/markers', '/gait', '/goal_pose', '/navigator/goal',
              '/navigator/path', '/navigator/plan', '/navigator/markers', '/navigator/status',
              '/swimmer_simulator/status', '/rosout']
ENDED = ('reached', 'failed', 'cancelled')


def start_children(b) -> None:
    from passive_swimmer_ros.nodes.bringup import Child, _model_args
    a = b.args
    if not a.no_record:
        topics = '[' + ', '.join(f"'{t}'" for t in NAV_TOPICS) + ']'
        b.children['bag_recorder'] = Child('bag_recorder', 'passive_swimmer_ros.nodes.bag_recorder',
                                           ['-p', f'output:={b.bag_dir}', '-p', f'topics:={topics}'], b.env, b.logs)
    b.children['swimmer_simulator'] = Child(
        'swimmer_simulator', 'passive_swimmer_ros.nodes.swimmer_simulator',
        _model_args(a.swimmer, a.stiffness) + ['-p', f'real_time_factor:={float(a.real_time_factor)!r}',
                                               '-p', 'publish_clock:=true', '-p', f'rate:={float(a.rate)!r}',
                                               '-p', f'frame:={a.frame}'], b.env, b.logs)
    b.children['navigator'] = Child('navigator', 'passive_swimmer_ros.nodes.navigator',   # law: auto, the body's
                                    ['-p', f'swimmer:={a.swimmer}'], b.env, b.logs)
    pids = ', '.join(f'{n} (pid {c.proc.pid})' for n, c in b.children.items())
    b.say(f'started {pids} (ROS_DOMAIN_ID={b.domain}, loopback only); logs in {b.logs}')


def _send_action(b, x, y, heading):
    """The goal through /navigator/swim_to with use_heading; None when the interface is missing."""
    try:
        from rclpy.action import ActionClient

        from passive_swimmer_interfaces.action import SwimTo
    except ImportError:
        return None
    ac = ActionClient(b.node, SwimTo, '/navigator/swim_to')
    if not b.spin_until(ac.server_is_ready, 30, 'waiting for the navigator action'):
        return None
    goal = SwimTo.Goal(use_heading=True)
    goal.pose.header.frame_id = 'world'
    goal.pose.pose.position.x, goal.pose.pose.position.y = x, y
    goal.pose.pose.orientation.z, goal.pose.pose.orientation.w = math.sin(heading / 2), math.cos(heading / 2)
    return ac.send_goal_async(goal)


def run_goal(b) -> dict:
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from passive_swimmer_ros.navigation.library import shipped_library
    from passive_swimmer_ros.navigation.pursuit import PurePursuit
    from passive_swimmer_ros.nodes.bringup import BringupError, _status_values
    from passive_swimmer_ros.nodes.qos import LATCHED_QOS
    a = b.args
    x, y = float(a.goal[0]), float(a.goal[1])
    heading = float(a.goal[2]) if len(a.goal) > 2 else None
    t_start = time.monotonic()
    start_children(b)
    b.init_ros()
    status, sim_status, paths = [], [], []
    b.node.create_subscription(DiagnosticStatus, '/navigator/status', status.append, LATCHED_QOS)
    b.node.create_subscription(DiagnosticStatus, '/swimmer_simulator/status', sim_status.append, LATCHED_QOS)
    b.node.create_subscription(Path, '/navigator/path', paths.append, LATCHED_QOS)
    pub = b.node.create_publisher(PoseStamped, '/goal_pose', LATCHED_QOS)
    if not b.spin_until(lambda: status and sim_status and pub.get_subscription_count() >= 1, 60, 'starting'):
        raise BringupError('the navigator or the simulator did not come up within 60 s')
    if 'bag_recorder' in b.children:
        def recording():
            return any(i.node_name == 'bag_recorder' for i in b.node.get_subscriptions_info_by_topic('/joint_states'))
        if not b.spin_until(recording, 30, 'starting the recorder'):
            b.say('bag recorder is not subscribed to /joint_states after 30 s: recording may be incomplete')
    lib = shipped_library(a.swimmer)
    expect = PurePursuit(lib).lower_bound((0.0, 0.0, 0.0), (x, y))
    b.say(f"swimming to ({x:g}, {y:g}){f', heading {heading:g} rad' if heading is not None else ''} "
          f'(at least {expect:.0f} s of swimming at real-time factor {a.real_time_factor:g}) ...')
    sent = _send_action(b, x, y, heading) if heading is not None else None
    if sent is None:
        msg = PoseStamped()
        msg.header.frame_id = 'world'
        msg.header.stamp = b.node.get_clock().now().to_msg()
        msg.pose.position.x, msg.pose.position.y = x, y
        h = heading or 0.0
        msg.pose.orientation.z, msg.pose.orientation.w = math.sin(h / 2), math.cos(h / 2)
        pub.publish(msg)
        if heading is not None:
            b.say('the heading is recorded on /goal_pose, not controlled (no passive_swimmer_interfaces)')

    def latest():
        return _status_values(max(status, key=lambda s: int(_status_values(s).get('sequence', 0))))

    def ended():
        v = latest()
        return v.get('state') in ENDED and int(v.get('goal_number', 0)) >= 1
    rtf = a.real_time_factor if a.real_time_factor > 0 else 20.0
    last_say = [time.monotonic()]

    def progress():
        if time.monotonic() - last_say[0] > 2.0:
            v = latest()
            if 'distance_remaining' in v:
                b.say(f"  cycle {v.get('cycles')}: {v['distance_remaining']:.3f} BL to go, "
                      f"{v.get('navigation_time', 0.0):.1f} s")
            last_say[0] = time.monotonic()
        return ended()
    if not b.spin_until(progress, expect * 10 / rtf + 120, 'navigating'):
        raise BringupError('the navigator did not finish the goal in time (see logs/navigator.log)')
    nav = latest()
    b.last_navigation_time = float(nav.get('navigation_time', 10.0))
    b.spin_until(lambda: False, 0.5, 'flushing')
    path = [(p.pose.position.x, p.pose.position.y) for p in paths[-1].poses] if paths else []
    b.close_ros()
    b.node = None
    codes = b.stop_children()
    bag = b._bag_info()
    gif = _gif(b, bag, (x, y), float(nav.get('tolerance', 0.05)), path)
    summary = {'swimmer': a.swimmer, 'goal': list(a.goal), 'stiffness': a.stiffness, 'real_time_factor':
               a.real_time_factor, 'rate': a.rate, 'domain_id': b.domain,
               'navigation': {k: v for k, v in nav.items() if k != 'sequence'},
               'reached': nav.get('state') == 'reached', 'lower_bound_time': expect, 'path': path,
               'wall_time': time.monotonic() - t_start, 'bag': bag, 'swim_gif': gif, 'output': str(b.out),
               'summary_json': str(b.out / 'summary.json'), 'logs': str(b.logs), 'exit_codes': codes}
    (b.out / 'summary.json').write_text(dumps(summary, indent=2) + '\n')
    return summary


def _gif(b, bag, goal, tolerance, path):
    """swim.gif of the whole swim (sped up to fit the frame budget), the goal and the path drawn in."""
    from passive_swimmer_ros.nodes.bringup import GIF_DPI, GIF_FPS, GIF_MAX_FRAMES
    if bag is None or not bag.get('finalised') or b.args.no_gif:
        return None
    from passive_swimmer_ros.analysis.animation import motion_from_bag, render_gif
    from passive_swimmer_ros.physics import make_swimmer
    out = b.out / 'swim.gif'
    try:
        sw = make_swimmer(b.args.swimmer, stiffness=b.args.stiffness)
        span = float(b.last_navigation_time) + 2.0
        speedup = max(1.0, span / (GIF_MAX_FRAMES / GIF_FPS))
        motion = motion_from_bag(bag['path'], swimmer=sw, fps=GIF_FPS, speedup=speedup, max_frames=GIF_MAX_FRAMES)
        b.say(f'rendering {out} ({len(motion.t)} frames at {speedup:.2g}x; --no-gif skips it)')
        render_gif(motion, out, fps=GIF_FPS, dpi=GIF_DPI, goal=goal, goal_tolerance=tolerance, goal_path=path,
                   progress=lambda m: b.say(f'swim.gif: {m}'))
    except (OSError, ValueError, RuntimeError) as exc:
        return {'path': None, 'error': ' '.join(str(exc).split())}
    return {'path': str(out), 'error': None}


def print_goal_table(s: dict) -> None:
    v = s['navigation']
    goal = ', '.join(f'{g:g}' for g in s['goal'])
    print(f"passive swimmer bring-up: {s['swimmer']} swims to ({goal}) with its gait library "
          f"(stiffness {s['stiffness']:g})")
    state, result = str(v.get('state', '?')), str(v.get('result', ''))
    print(f'  {result}' if result.startswith(state) else f'  {state}: {result}')   # the result names its state
    t = v.get('navigation_time', float('nan'))
    print(f"  time {t:.1f} s (lower bound {s['lower_bound_time']:.1f} s), {v.get('cycles', 0)} cycles, "
          f"{v.get('gait_switches', 0)} gait switches, path {v.get('path_length', float('nan')):.3f} BL, "
          f"energy {v.get('energy', float('nan')):.4g}, "
          f"final distance {v.get('distance_remaining', float('nan')):.4f} BL")
    from passive_swimmer_ros.nodes.bringup import print_outputs
    print_outputs(s)
