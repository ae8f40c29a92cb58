"""passive_swimmer_bringup end to end: optimizer, simulator (and recorder) as child processes."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from ros_helpers import ROOT, new_domain

from passive_swimmer_ros.nodes.environment import ros_environment

pytestmark = pytest.mark.ros
BRINGUP = [sys.executable, '-m', 'passive_swimmer_ros.nodes.bringup']


def test_bringup_optimizes_swims_records_and_summarises(tmp_path):
    out = tmp_path / 'run'
    domain = new_domain()
    t0 = time.monotonic()
    r = subprocess.run(BRINGUP + ['--output', str(out), '--domain-id', str(domain), '--cycles', '4', '--json'],
                       capture_output=True, text=True, timeout=180, env=ros_environment(domain), cwd=str(ROOT))
    wall = time.monotonic() - t0
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'Traceback' not in r.stderr, r.stderr
    s = json.loads(r.stdout)
    assert json.loads((out / 'summary.json').read_text())['simulation'] == s['simulation']
    sim, opt = s['simulation'], s['optimizer']
    assert sim['cycles'] == 4 and sim['mean_over_cycles'] == [2, 3, 4]
    assert abs(sim['mean_speed'] / opt['speed'] - 1) < 0.01           # whole cycles after the transient
    assert abs(sim['cycle_speeds'][-1] / opt['speed'] - 1) < 1e-4
    assert abs(sim['mean_average_power'] / opt['average_power'] - 1) < 0.01
    assert abs(sim['mean_efficiency'] / opt['efficiency'] - 1) < 0.01
    assert sim['predicted_speed'] == pytest.approx(opt['speed'], rel=1e-6)
    assert s['exit_codes'] == {k: 0 for k in s['exit_codes']}
    assert (out / 'logs' / 'swimmer_simulator.log').is_file()
    for log in (out / 'logs').glob('*.log'):
        assert 'Traceback' not in log.read_text(), log
    assert s['bag'] and s['bag']['finalised'], s['bag']
    assert (out / 'bag' / 'metadata.yaml').is_file()
    assert s['swim_gif']['path'] == str(out / 'swim.gif'), s['swim_gif']
    assert (out / 'swim.gif').read_bytes()[:6] == b'GIF89a'
    assert s['bag']['topics'].get('/joint_states', 0) >= 4 * opt['period'] * 100 - 1
    assert (out / 'bag' / 'metadata.yaml').stat().st_mode & 0o777 == (out / 'bag' / 'bag_0.mcap').stat().st_mode & 0o777
    assert wall < 120


def test_bringup_table_and_ctrl_c(tmp_path):
    domain = new_domain()
    p = subprocess.Popen(BRINGUP + ['--output', str(tmp_path / 'a'), '--domain-id', str(domain),
                                    '--objective', 'efficiency', '--real-time-factor', '1'],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_environment(domain),
                         cwd=str(ROOT), start_new_session=True)
    # interrupt while it swims (or optimizes): it stops its children and exits without a traceback
    time.sleep(6.0)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, out + err
    assert 'Traceback' not in err, err
    pids = [int(x) for x in re.findall(r'\(pid (\d+)\)', err)]
    assert len(pids) >= 2, err
    time.sleep(0.5)
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)

    r = subprocess.run(BRINGUP + ['--stiffness', '-1'], capture_output=True, text=True, timeout=60,
                       env=ros_environment(domain))
    assert r.returncode == 2 and 'Traceback' not in r.stderr
    assert 'argument --stiffness: stiffness must be a number >= 1e-06' in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_bringup_swims_a_saved_gait_without_the_optimizer(tmp_path):
    """--gait FILE: no optimizer starts; the simulator swims the file's drive, whose prediction is the
    in-process evaluation of the same drive (an independent path: no ROS, no gait message).
    """
    from passive_swimmer_ros.physics import evaluate_chain, make_swimmer
    gait = tmp_path / 'gait.json'
    drive = [0.0, 1.0, 0.0, 0.0, 0.3]
    gait.write_text(json.dumps({'period': 1.6, 'drive_coefficients': {'1': drive}}))
    out = tmp_path / 'run'
    domain = new_domain()
    t0 = time.monotonic()
    r = subprocess.run(BRINGUP + ['--gait', str(gait), '--output', str(out), '--domain-id', str(domain),
                                  '--cycles', '4', '--no-gif', '--json'],
                       capture_output=True, text=True, timeout=120, env=ros_environment(domain), cwd=str(ROOT))
    wall = time.monotonic() - t0
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads(r.stdout)
    assert 'gait_optimizer' not in s['exit_codes'] and s['exit_codes'] == {k: 0 for k in s['exit_codes']}
    assert s['gait_file'] == str(gait) and s['objective'] is None and s['optimization_wall_time'] == 0.0
    ev = evaluate_chain(make_swimmer('purcell'), drive, 1.6, waypoints=128)
    sim = s['simulation']
    assert sim['cycles'] == 4
    assert sim['predicted_forward_speed'] == pytest.approx(ev.forward_speed, rel=1e-6)
    assert sim['cycle_speeds'][-1] == pytest.approx(ev.speed, rel=2e-3)     # the transient has all but decayed
    assert s['bag'] and s['bag']['finalised'] and s['bag']['topics'].get('/bringup/gait') == 1
    assert wall < 60

    for argv, why in (([str(tmp_path / 'missing.json')], 'no such file'),
                      ([str(gait), '--goal', '1,1'], 'do not go together')):
        t0 = time.monotonic()
        r = subprocess.run(BRINGUP + ['--gait'] + argv, capture_output=True, text=True, timeout=60,
                           env=ros_environment(domain))
        assert r.returncode == 2 and why in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert time.monotonic() - t0 < 10
    gait.write_text(json.dumps({'period': 1.6, 'drive_coefficients': {'2': drive}}))
    r = subprocess.run(BRINGUP + ['--gait', str(gait)], capture_output=True, text=True, timeout=60,
                       env=ros_environment(domain))
    assert r.returncode == 2 and 'drives joint(s) 2' in r.stderr and len(r.stderr.strip().splitlines()) == 1
