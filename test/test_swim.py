"""The simulator's swim state machine (sim/swim.py) without ROS: gaits, cycles, max_cycles, reset,
failure, parameter changes, pacing and the status it reports.
"""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from passive_swimmer_ros import parameters as P
from passive_swimmer_ros.physics import evaluate_chain, fourier
from passive_swimmer_ros.physics.gait_input import GaitError, gait_from_samples
from passive_swimmer_ros.sim.swim import (ERROR, OK, WARN, Hold, ParamsChanged, Reset, Swim, divisor_steps,
                                          simulator_params_error)

DRIVE = np.array([0.0, 1.0, 0.0, 0.0, 0.2])    # alpha1 = cos(2 pi t/T) + 0.2 sin(4 pi t/T)
PERIOD = 2.0


class Log:
    def __init__(self):
        self.lines = []

    def __getattr__(self, level):
        return lambda text: self.lines.append((level, text))

    def said(self, words: str) -> bool:
        return any(words in text for _, text in self.lines)


def gait_maker(coeffs=DRIVE, period=PERIOD, n=64):
    k = np.arange(n + 1)
    a, _ = fourier.evaluate_at(coeffs, k / n)
    return lambda sw: gait_from_samples(['alpha1'], k * period / n, a[:, None], swimmer=sw)


def new_swim(**params):
    values = {spec.name: spec.default for spec in P.SIMULATOR_PARAMS}
    values.update({'real_time_factor': 0.0, 'rate': 50.0, 'stiffness': 0.02, **params})
    assert simulator_params_error(values) is None
    statuses = []
    log = Log()
    swim = Swim(values, clock_ns=lambda: 123_000_000_000, log=log, on_status=statuses.append)
    return swim, statuses, log


def run(swim, until: float) -> int:
    """Drive the loop as the node does (without publishing) until simulated time ``until``."""
    batches = 0
    while swim.t_now() < until - 1e-9:
        swim.handle_requests()
        if swim.state != 'running':
            break
        times, due = swim.next_batch()
        if times is None:
            break
        swim.outputs(times)
        swim.advance(times)
        batches += 1
    return batches


def test_waits_for_a_gait_then_swims_whole_cycles_at_the_predicted_speed():
    swim, statuses, log = new_swim(max_cycles=6)
    level, message, values = swim.status()
    assert (level, message, values['state'], values['sequence']) == (OK, 'waiting', 'waiting', 1)
    swim.submit_gait('msg 1', gait_maker())
    swim.handle_requests()
    assert swim.state == 'running' and swim.gait.period == PERIOD and log.said('gait accepted')
    times, due = swim.next_batch()
    assert due is None and times[0] == 0.0 and np.allclose(np.diff(times), 1 / 50)      # flat out: no wait
    assert np.all(swim.stamps(times) == 123_000_000_000)          # no /clock: the time of publication
    run(swim, 7 * PERIOD)
    assert swim.state == 'finished' and swim.cycle.n == 6 and swim.next_batch() == (None, None)
    level, message, values = swim.status()
    ev = evaluate_chain(swim.sw, {1: DRIVE}, PERIOD, frame='com-mean')
    assert values['cycles_completed'] == 6 and values['predicted_speed'] == pytest.approx(ev.speed, rel=1e-9)
    assert values['last_cycle_speed'] == pytest.approx(ev.speed, rel=1e-4)        # settled onto the limit cycle
    assert values['mean_over_cycles'] == [2, 3, 4, 5, 6] and len(values['cycle_speeds']) == 6
    assert message.startswith('finished: cycle 6, mean speed') and log.said('finished 6 cycles')
    assert statuses and set(statuses) <= {OK}


def test_a_second_copy_and_the_same_gait_are_ignored_a_bad_one_rejected():
    swim, statuses, log = new_swim()
    swim.submit_gait('msg 1', gait_maker())
    swim.submit_gait('msg 1', gait_maker())                  # the other subscription's copy
    swim.submit_gait('msg 2', gait_maker())                  # another message, the same gait
    assert log.said('same gait received again')
    swim.handle_requests()
    first = swim.gait

    def bad(sw):
        raise GaitError('alpha1 must change')
    swim.submit_gait('msg 3', bad)
    swim.handle_requests()
    assert swim.gait is first and swim.state == 'running' and statuses[-1] == WARN
    level, message, _ = swim.status(WARN)
    assert level == WARN and 'gait rejected: alpha1 must change' in message
    assert log.said('alpha1 must change; keeping the previous gait')


def test_a_new_gait_is_blended_in_and_its_cycles_counted_from_its_phase_0():
    swim, _, _ = new_swim(transition_time=0.5)
    swim.submit_gait('a', gait_maker())
    run(swim, 1.5 * PERIOD)
    t0 = swim.t_now()
    swim.submit_gait('b', gait_maker(0.5 * DRIVE, period=1.0))
    swim.handle_requests()
    assert swim.gait.period == 1.0 and swim.cycle.t_start >= t0 and swim.cycle.n == 0
    times, _ = swim.next_batch()
    assert times[0] == pytest.approx(t0 + 1 / 50)             # the grid goes on after the last output
    out = swim.outputs(np.array([t0, t0 + 1 / 50]))
    assert abs(out['alpha'][1, 0] - out['alpha'][0, 0]) < 0.1   # alpha1 continuous through the blend
    run(swim, t0 + 4.0)
    assert swim.cycle.n >= 2


def test_gait_switch_cycle_boundary_holds_a_new_gait_until_the_running_gaits_phase_0():
    """gait_switch cycle_boundary: a gait sent mid-cycle takes over at the running gait's next phase 0,
    from its own phase 0, blended (angles and rates continuous), the passive joint's state carried over
    and the output grid unchanged; until then the old drive runs exactly.
    """
    swim, _, log = new_swim(transition_time=0.5, gait_switch='cycle_boundary')
    T = 3.0                                 # the loop's batches (20 s flat out) end mid-cycle
    swim.submit_gait('a', gait_maker(period=T))
    run(swim, 1.3 * T)
    t0 = swim.t_now()
    t_b = T * np.ceil(t0 / T)
    assert t_b - t0 > 0.1
    swim.submit_gait('b', gait_maker(0.5 * DRIVE, period=1.0))
    swim.handle_requests()
    assert swim.gait.period == T and swim.pending.t_switch == pytest.approx(t_b)
    assert swim.status()[2]['next_gait_at'] == pytest.approx(t_b) and log.said('gait queued')
    run(swim, t_b - 0.05)
    assert swim.gait.period == T and swim.t_now() < t_b               # the batch stopped before the switch
    t = np.linspace(t0, t_b - 1e-3, 5)
    assert np.allclose(swim.outputs(t)['alpha'][:, 0], fourier.evaluate_at(DRIVE, t / T)[0], atol=1e-12)
    times, _ = swim.next_batch()                                         # the switch
    assert times[0] >= t_b - 1e-9 and swim.gait.period == 1.0 and swim.pending is None
    assert swim.cycle.t_start == pytest.approx(t_b, abs=1e-12) and swim.drive.t_start == pytest.approx(t_b)
    assert (swim.grid_t0 * 50) % 1 == pytest.approx(0, abs=1e-9)           # the output grid goes on
    out = swim.outputs(np.array([t_b - 1e-7, t_b + 1e-7]))
    assert abs(out['alpha'][1, 0] - out['alpha'][0, 0]) < 1e-6          # the driven angle and rate continuous
    assert abs(out['alpha_dot'][1, 0] - out['alpha_dot'][0, 0]) < 1e-4
    assert abs(out['alpha'][1, 1] - out['alpha'][0, 1]) < 1e-6          # the passive state carried over
    t = np.array([t_b + 0.6, t_b + 1.2])                                 # after the 0.5 s blend: the new gait
    assert np.allclose(swim.outputs(t)['alpha'][:, 0], fourier.evaluate_at(0.5 * DRIVE, (t - t_b) / 1.0)[0],
                       atol=1e-12)
    swim.outputs(times)
    swim.advance(times)
    swim.submit_gait('c', gait_maker(period=T))                           # held, then a reset starts it
    swim.handle_requests()
    assert swim.pending is not None
    swim.request(Reset())
    swim.handle_requests()
    assert swim.pending is None and swim.gait.period == T and swim.state == 'running'


def test_hold_stops_the_drive_at_phase_0_and_the_body_coasts_to_rest():
    """~/hold: the driven joint comes to rest at the running gait's next phase 0 (angle and rate
    continuous), the passive joint relaxes to 0 under its spring, the body stops; the gait sent again swims on.
    """
    swim, _, log = new_swim(transition_time=0.5)
    T = 3.0
    swim.submit_gait('a', gait_maker(period=T))
    run(swim, 1.3 * T)
    t0 = swim.t_now()
    t_b = T * np.ceil(t0 / T)
    swim.request(Hold())
    swim.handle_requests()
    assert swim.holding and swim.status()[2]['next_gait_at'] == pytest.approx(t_b) and log.said('hold: the drive')
    times, _ = swim.next_batch()
    assert times[-1] < t_b                                               # the batch stops at the switch
    swim.outputs(times)
    swim.advance(times)
    times, _ = swim.next_batch()                                         # the hold starts
    out = swim.outputs(np.array([t_b - 1e-7, t_b + 1e-7, t_b + 0.25]))
    a_b = fourier.evaluate_at(DRIVE, 0.0)[0]
    assert abs(out['alpha'][1, 0] - out['alpha'][0, 0]) < 1e-6 and abs(out['alpha'][0, 0] - a_b) < 1e-5
    assert abs(out['alpha_dot'][1, 0] - out['alpha_dot'][0, 0]) < 1e-4
    swim.outputs(times)
    swim.advance(times)
    run(swim, t_b + 120.0)
    late = swim.outputs(np.array([swim.t_now() - 1.0, swim.t_now()]))
    assert np.allclose(late['alpha'][:, 0], a_b, atol=1e-12)             # the driven joint still
    assert np.all(np.abs(late['alpha'][:, 1]) < 1e-3)                    # the spring relaxed the passive joint
    assert np.all(np.abs(late['xi']) < 1e-4)                             # the body at rest
    assert swim.status()[2]['holding'] and 'next_gait_at' not in swim.status()[2]
    swim.submit_gait('a again', gait_maker(period=T))                     # the same gait swims again
    swim.handle_requests()
    assert swim.gait.period == T and not swim.holding


def test_reset_restarts_from_the_initial_pose_and_shape():
    swim, _, log = new_swim(initial_pose=[1.0, 2.0, 0.5], initial_shape=[0.0, 0.3])
    swim.submit_gait('a', gait_maker())
    swim.handle_requests()
    out = swim.outputs(np.array([0.0]))
    assert np.allclose(out['pose'][0], [1.0, 2.0, 0.5]) and out['alpha'][0, 1] == pytest.approx(0.3)
    run(swim, 2.5 * PERIOD)
    t = swim.t_now()
    swim.request(Reset())
    swim.handle_requests()
    out = swim.outputs(np.array([t]))
    assert np.allclose(out['pose'][0], [1.0, 2.0, 0.5]) and out['alpha'][0, 1] == pytest.approx(0.3)
    assert swim.cycle.t_start == t and swim.cycle.n == 0 and log.said('reset to the initial pose')


def test_a_failure_stops_the_swim_until_a_new_gait():
    swim, statuses, log = new_swim()
    swim.submit_gait('a', gait_maker())
    run(swim, PERIOD)
    swim.fail('integration exceeded its wall-time budget of 1e-06 s')
    assert swim.state == 'failed' and swim.sim is None and statuses[-1] == ERROR
    level, message, _ = swim.status()
    assert level == ERROR and 'simulation failed: integration exceeded' in message
    swim.submit_gait('b', gait_maker(0.8 * DRIVE))
    swim.handle_requests()
    assert swim.state == 'running' and swim.status()[0] == OK
    assert np.allclose(swim.outputs(np.array([swim.t_now()]))['pose'][0], 0.0)   # from the initial pose again


def test_parameter_changes_apply_from_the_current_time():
    swim, _, _ = new_swim(max_cycles=2)
    swim.submit_gait('a', gait_maker())
    run(swim, 3 * PERIOD)
    assert swim.state == 'finished'
    swim.params.update(max_cycles=0, rate=20.0, swimmer='tlink')
    seen = []
    swim.request(ParamsChanged({'max_cycles': 0, 'rate': 20.0, 'swimmer': 'tlink'}))
    swim.handle_requests(seen.append)
    assert seen == [{'max_cycles': 0, 'rate': 20.0, 'swimmer': 'tlink'}]
    assert swim.state == 'running' and swim.t_finish is None and swim.sw.kind == 'tlink'
    times, _ = swim.next_batch()
    assert np.allclose(np.diff(times), 1 / 20) and times[0] == pytest.approx(swim.t_now() + 1 / 20)
    assert swim.prediction['speed'] == pytest.approx(
        evaluate_chain(swim.sw, {1: DRIVE}, PERIOD, frame='com-mean').speed, rel=1e-9)


def test_real_time_pacing_and_a_request_interrupting_the_wait():
    swim, _, _ = new_swim(real_time_factor=1.0)
    swim.submit_gait('a', gait_maker())
    swim.handle_requests()
    times, due = swim.next_batch()
    assert due is not None and abs(due - time.monotonic()) < 0.5
    swim.advance(times)
    later = swim.next_batch()[1]
    assert later - due == pytest.approx(times.size / 50, abs=1e-6)
    swim.wait(0.0)                                           # the wake-ups of the requests above are taken
    threading.Timer(0.05, swim.request, args=(Reset(),)).start()
    began = time.monotonic()
    assert swim.sleep_until(time.monotonic() + 5.0) is False and time.monotonic() - began < 2.0
    assert swim.sleep_until(time.monotonic() + 0.01) is True


def test_sim_time_stamps_with_our_clock_and_divisor_rates():
    swim, _, _ = new_swim(publish_clock=True)
    swim.submit_gait('a', gait_maker())
    swim.handle_requests()
    assert swim.stamps(np.array([0.0, 1.5])).tolist() == [0, 1_500_000_000]
    assert divisor_steps(100.0, 10.0, 'pose_rate') == (10, None)
    assert divisor_steps(100.0, 30.0, 'pose_rate')[1].startswith('pose_rate 30 Hz must divide rate 100 Hz')
    assert swim.output_steps() == (1, 5)                       # pose every output, markers at 10 Hz of 50
