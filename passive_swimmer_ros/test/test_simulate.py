"""`passive-swimmer simulate`: a swim written straight to a bag without DDS, read back like a recorded one."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from passive_swimmer_ros.optimize import optimize_gait
from passive_swimmer_ros.physics import evaluate_gait, make_swimmer
from passive_swimmer_ros.physics.drive import gait_from_samples
from passive_swimmer_ros.sim.offline import simulate_to_bag


@pytest.fixture(scope='module')
def speed_run(tmp_path_factory):
    sw = make_swimmer('purcell')
    res = optimize_gait(sw, 'speed')
    t, r, _ = res.sample(100)
    gait = gait_from_samples(list(sw.joint_names), t, r)
    bag = tmp_path_factory.mktemp('sim') / 'bag'
    run = simulate_to_bag(sw, gait, 8, bag, optimization=res, params={'swimmer': 'purcell', 'stiffness': 0.01})
    return sw, res, run


def test_bag_reads_with_rosbags_every_message_in_order(speed_run):
    from rosbags.highlevel import AnyReader
    sw, res, run = speed_run
    n = int(np.floor(8 * res.period * 100 + 1e-9)) + 1
    assert run.message_counts['/joint_states'] == n and run.message_counts['/pose'] == n
    assert run.message_counts['/markers'] == len(range(0, n, 10)) and run.message_counts['/clock'] == n
    with AnyReader([run.bag]) as reader:
        counts, stamps, last = {}, [], -1
        for conn, t, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == '/joint_states':
                msg = reader.deserialize(raw, conn.msgtype)
                stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
                assert list(msg.name) == ['alpha1', 'alpha2']
            assert t >= last
            last = t
    assert counts == run.message_counts
    assert stamps == [round(k / 100 * 1e9) for k in range(n)]
    with AnyReader([run.bag / f'{run.bag.name}_0.mcap']) as reader:      # the .mcap file alone too
        assert sum(1 for _ in reader.messages()) == run.message_count


def test_analyze_reads_it_like_a_recorded_bag_and_agrees_with_the_physics(speed_run):
    from passive_swimmer_ros.analysis.recorded import analyze_bag
    sw, res, run = speed_run
    result = analyze_bag(run.bag)
    d = result.to_dict()
    pred = evaluate_gait(sw, res.alpha1_coefficients, res.period, frame='middle')
    cycles = d['cycles']
    assert len(cycles) >= 6
    # the last cycles are on the limit cycle: the exact speed (middle-link frame) to 1e-4
    assert cycles[-1]['speed'] == pytest.approx(pred.speed, rel=1e-4)


def test_same_bytes_as_the_node_publishes(speed_run):
    pytest.importorskip('rclpy')
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray

    from passive_swimmer_ros.nodes.sim_output import SimOutput
    from passive_swimmer_ros.sim.rows import OutputRows
    sw = make_swimmer('tlink', stiffness=0.02)
    rng = np.random.default_rng(1)
    n = 40
    out = {'t': np.arange(n) / 100, 'alpha': rng.normal(size=(n, 2)), 'alpha_dot': rng.normal(size=(n, 2)),
           'tau': rng.normal(size=(n, 2)), 'pose': rng.normal(size=(n, 3)), 'xi': rng.normal(size=(n, 3))}
    stamps = np.arange(n, dtype=np.int64) * 10_000_000 + 123
    a = SimOutput(sw, 'world', 'middle_link').serialize(out, stamps, 7, 1, 10, True)
    b = OutputRows(sw, 'world', 'middle_link').serialize(out, stamps, 7, 1, 10, True)
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock
    types = {'js': JointState, 'pose': PoseStamped, 'odom': Odometry, 'clock': Clock, 'markers': MarkerArray}
    for key, cls in types.items():
        # same layout and length; the same message field by field (rclpy leaves its alignment
        # padding bytes unset, rosbags writes zeros, so raw bytes may differ only there)
        assert a[key].shape == b[key].shape and a[key].shape[0] > 0, key
        for ra, rb in zip(a[key], b[key]):
            assert deserialize_message(ra.tobytes(), cls) == deserialize_message(rb.tobytes(), cls), key
    js = deserialize_message(b['js'][3].tobytes(), JointState)
    assert list(js.position) == out['alpha'][3].tolist() and js.header.stamp.nanosec == 30_000_123
    ma = deserialize_message(b['markers'][0].tobytes(), MarkerArray)
    assert len(ma.markers) == 3 and ma.markers[2].scale.x == pytest.approx(1 / 3)


def _cli(*args):
    return subprocess.run([sys.executable, '-m', 'passive_swimmer_ros.cli', 'simulate', *args],
                          capture_output=True, text=True, timeout=300)


def test_cli_gait_file_and_bad_input(tmp_path):
    gait = tmp_path / 'gait.json'
    gait.write_text(json.dumps({'period': 1.6, 'alpha1_coefficients': [0.0, 1.0, 0.0, 0.0, 0.3]}))
    p = _cli('--swimmer', 'tlink', '--gait', str(gait), '--cycles', '3', '--bag', str(tmp_path / 'b'), '--json')
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out['message_counts']['/joint_states'] == 481 and out['message_counts']['/gait'] == 1
    assert (tmp_path / 'b' / 'metadata.yaml').exists()
    for args, word in ((['--gait', str(gait), '--cycles', '0'], 'cycles'),
                       (['--gait', str(tmp_path / 'missing.json'), '--cycles', '2'], 'missing.json'),
                       (['--objective', 'speed', '--gait', str(gait), '--cycles', '2'], 'not allowed'),
                       (['--gait', str(gait), '--cycles', '2', '--stiffness', '-1'], 'stiffness'),
                       (['--gait', str(gait), '--cycles', '2', '--pose-rate', '30'], 'pose_rate'),
                       (['--gait', str(gait), '--cycles', '2', '--bag', str(tmp_path / 'b')], 'not empty')):
        if '--bag' not in args:
            args = args + ['--bag', str(tmp_path / 'new')]
        p = _cli(*args)
        assert p.returncode == 2, (args, p.stdout, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and word in lines[0], (args, p.stderr)
    assert not (tmp_path / 'new').exists()
