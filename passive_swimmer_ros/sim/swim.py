"""The simulator's swim as a state machine (no ROS): what ``swimmer_simulator`` runs between its
subscriptions and its publishers.

:class:`Swim` owns the simulation state -- the swimmer, the integrator (``physics.simulation``),
the running gait and its blend (``physics.gait_input``), the per-cycle log (``sim.cycles``),
the output grid, the real-time pacing (``sim.pacing``) and the state ``waiting | running |
finished | failed`` -- and changes it only on its own thread, from the requests the callbacks
queue (:class:`NewGait`, :class:`PredictionReady`, :class:`GaitRejected`, :class:`Reset`,
:class:`ParamsChanged`).  The node's loop asks it for the next batch of output times
(:meth:`Swim.next_batch`), their state (:meth:`Swim.outputs`) and stamps, waits until they are due
(:meth:`Swim.sleep_until`), publishes them and reports them done (:meth:`Swim.advance`).

It talks to the node through plain callables: ``clock_ns`` (the node's ROS time, also an external
/clock), ``external_clock`` (use_sim_time without our own /clock), ``should_stop``, a logger with
``debug/info/warning/error`` and ``on_status(level)`` (publish :meth:`Swim.status` now; level
``'ok' | 'warn' | 'error'``).  ``params`` is the node's live dict of SIMULATOR_PARAMS values.

The checks of a whole parameter set (:func:`simulator_params_error`) are here too.
"""
from __future__ import annotations

import logging
import re
import threading
import time
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from passive_swimmer_ros.sim.cycles import Boundary, CycleLog
from passive_swimmer_ros.parameters import MODEL_PARAMS, joint_count_error, node_swimmer
from passive_swimmer_ros.physics import evaluate_chain, make_frame
from passive_swimmer_ros.physics.gait_input import Drive, Gait, GaitError
from passive_swimmer_ros.physics.reconstruction import se2_compose
from passive_swimmer_ros.physics.simulation import SwimmerSim
from passive_swimmer_ros.sim.pacing import Pacer

FRAME_ID = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$')
MODEL_KEYS = frozenset({s.name for s in MODEL_PARAMS} | {'swimmer_file'})
"""Parameters whose change rebuilds the swimmer."""
OK, WARN, ERROR = 'ok', 'warn', 'error'


def divisor_steps(rate: float, sub_rate: float, name: str) -> tuple[int, str | None]:
    """Output steps between two messages of a topic at ``sub_rate`` (0: every step / none)."""
    if sub_rate <= 0:
        return 0, None
    every = rate / sub_rate
    steps = int(round(every))
    if steps < 1 or abs(every - steps) > 1e-9 * every:
        return 0, (f'{name} {sub_rate:g} Hz must divide rate {rate:g} Hz (rate / {name} = {every:.6g} is not '
                   f'a whole number >= 1)')
    return steps, None


def simulator_params_error(values: dict) -> str | None:
    """Cross-parameter checks: rates that divide ``rate``, frame names, the swimmer model, one
    value per joint.
    """
    for name in ('pose_rate', 'marker_rate'):
        _, err = divisor_steps(values['rate'], values[name], name)
        if err:
            return err
    for name in ('world_frame', 'body_frame'):
        if not FRAME_ID.match(values[name]):
            return (f'{name} must be a frame name (letters, digits, _ and / between names, no leading '
                    f'/ or spaces; got {values[name]!r})')
    if values['world_frame'] == values['body_frame']:
        return f"world_frame and body_frame must differ (both {values['world_frame']!r})"
    try:
        sw = node_swimmer(values)
    except ValueError as exc:
        return f'swimmer model refused: {exc}'
    if not sw.passive_joints:
        return f'swimmer {sw.name}: no passive joint to simulate (every joint driven)'
    err = joint_count_error(values, sw)
    if err:
        return err
    try:
        make_frame(sw, values['frame'])
    except ValueError as exc:
        return f'frame {values["frame"]}: {exc}'
    return None


# Requests from the callbacks to the loop thread (which owns the simulation state)
@dataclass(frozen=True)
class NewGait:
    gait: Gait


@dataclass(frozen=True)
class PredictionReady:
    gait: Gait
    prediction: dict


@dataclass(frozen=True)
class GaitRejected:
    reason: str


@dataclass(frozen=True)
class Reset:
    pass


@dataclass(frozen=True)
class ParamsChanged:
    changed: dict


@dataclass(frozen=True)
class Hold:
    pass


@dataclass(frozen=True)
class Held:
    """A gait held until ``t_switch`` (the running gait's next phase 0); ``hold``: a hold's still drive."""

    gait: Gait
    t_switch: float
    prediction: dict = field(default_factory=dict)
    hold: bool = False


HOLD_PERIOD = 1.0   # s: the "period" of the still drive a hold swims (its cycles are counted like any gait's)


def still_gait(swimmer, angles) -> Gait:
    """A drive that holds the driven joints at ``angles`` (one per driven joint): a constant Fourier series
    (not a message: gait_from_samples refuses a drive that does not move).
    """
    a = np.asarray(angles, float).reshape(-1)
    n = 8
    times = np.arange(n) * HOLD_PERIOD / n
    if a.size == 1:
        return Gait(HOLD_PERIOD, times, np.full(n, a[0]), 'fourier', a.copy(), driven=tuple(swimmer.driven_joints))
    return Gait(HOLD_PERIOD, times, np.tile(a, (n, 1)), 'fourier', a[:, None].copy(),
                driven=tuple(swimmer.driven_joints))


def predict(sw, gait: Gait, frame: str) -> dict:
    """The physics' exact limit-cycle figures for this gait in ``frame`` (raises on failure)."""
    d = evaluate_chain(sw, gait.drive_coefficients(), gait.period, frame=frame).to_dict()
    return {'speed': d['speed'], 'forward_speed': d['forward_speed'], 'net_speed': d['net_speed'],
            'average_power': d['average_power'], 'efficiency': d['efficiency'],
            'displacement': d['displacement'], 'displacement_middle': d['displacement_middle'],
            'energy': d['energy_driven'], 'frame': frame, 'exact': gait.kind == 'fourier'}


class Swim:
    """The simulator's state machine (module docstring); every method but :meth:`request`,
    :meth:`submit_gait`, :meth:`predict` and :meth:`wake` runs on the loop thread.
    """

    def __init__(self, params: dict, *, clock_ns: Callable[[], int], external_clock: Callable[[], bool] = lambda: False,
                 should_stop: Callable[[], bool] = lambda: False, log=None,
                 on_status: Callable[[str], None] | None = None):
        self.params = params
        self.clock_ns = clock_ns
        self.external_clock = external_clock
        self.should_stop = should_stop
        self.log = log if log is not None else logging.getLogger('passive_swimmer_ros.swim')
        self.on_status = on_status or (lambda level: None)
        self.sw = node_swimmer(params)
        self.publish_clock = bool(params['publish_clock'])  # our /clock publisher exists: stamps = sim time
        self.lock = threading.Lock()        # guards sw for the callback threads
        self._requests: deque = deque()
        self._wake = threading.Event()
        # gait de-duplication (callback threads): the last accepted message's drive
        self._gait_lock = threading.Lock()
        self._last_gait: Gait | None = None
        self._last_message: tuple | None = None
        # simulation state (owned by the loop thread)
        self.sim: SwimmerSim | None = None
        self.gait: Gait | None = None
        self.drive: Drive | None = None
        self.prediction: dict = {}
        self.pending: Held | None = None    # a gait held for a cycle boundary
        self._holding = False               # the running gait is a hold's still drive
        self.cycle: CycleLog | None = None
        self.state = 'waiting'
        self.last_reason = ''
        self.origin_ns: int | None = 0
        self.t_last: float | None = None   # time of the last published output
        self.t_finish: float | None = None
        self.k_next = 0              # next output index on the grid t_k = grid_t0 + k / rate
        self.grid_t0 = 0.0
        self.pacer = Pacer()
        self.published = 0
        self.wall_start: float | None = None
        self.sim_start = 0.0
        self._warned_clock = False
        self._frame_key = None
        self._frame_obj = None
        self._frame_warned = False
        self._last_cycle_log = 0.0
        self._last_status = 0.0
        self._status_seq = 0
        self._rtf_mark: tuple[float, float] | None = None

    # ------------------------------------------------------------------ requests (any thread)
    def request(self, request) -> None:
        self._requests.append(request)
        self._wake.set()

    def wake(self) -> None:
        self._wake.set()

    def submit_gait(self, key, make: Callable) -> None:
        """A gait message arrived: ``key`` identifies the message (a second copy is ignored) and
        ``make(swimmer)`` builds its Gait (raises GaitError with a reason).  Queues the new gait
        and its prediction, or the rejection; the same gait as the running one is ignored.
        """
        with self._gait_lock:
            if key == self._last_message:
                return
            self._last_message = key
            running = self._last_gait
            try:
                with self.lock:
                    sw = self.sw
                gait = make(sw)
            except GaitError as exc:
                keep = '; keeping the previous gait' if running is not None else '; still waiting for a gait'
                self.log.error(f'gait rejected: {exc}{keep}')
                self.request(GaitRejected(str(exc)))
                return
            if running is not None and gait.period == running.period and \
                    np.array_equal(gait.positions, running.positions):
                self.log.info('same gait received again: ignored')
                return
            self._last_gait = gait
        if gait.ignored:
            self.log.info(f"gait joints {gait.ignored} ignored: the passive joint follows its own dynamics")
        self.request(NewGait(gait))
        self.request(PredictionReady(gait, self.predict(gait)))

    def predict(self, gait: Gait) -> dict:
        """:func:`predict` for the current swimmer and status frame ({} with a warning on failure)."""
        try:
            with self.lock:
                sw, frame = self.sw, self.params['frame']
            return predict(sw, gait, frame)
        except Exception as exc:  # noqa: BLE001 - a prediction failure must not stop the simulation
            self.log.warning(f'no prediction for this gait: {exc}')
            return {}

    # ------------------------------------------------------------------ the loop thread
    def handle_requests(self, on_params: Callable[[dict], None] | None = None) -> None:
        """Apply the queued requests in order; ``on_params(changed)`` first does the node's part of
        a parameter change (publishers, row layouts).
        """
        while self._requests:
            req = self._requests.popleft()
            if isinstance(req, NewGait):
                if self._defer(req.gait):
                    continue
                self.pending = None
                self._start_gait(req.gait)
            elif isinstance(req, PredictionReady):
                if req.gait is self.gait:
                    self.prediction = req.prediction
                    self.on_status(OK)
                elif self.pending is not None and req.gait is self.pending.gait:
                    self.pending = replace(self.pending, prediction=req.prediction)
            elif isinstance(req, GaitRejected):
                self.last_reason = f'gait rejected: {req.reason}'
                self.on_status(WARN)
            elif isinstance(req, Reset):
                self.reset()
            elif isinstance(req, Hold):
                self.hold()
            elif isinstance(req, ParamsChanged):
                self.apply_params(req.changed, on_params)

    def _defer(self, gait: Gait) -> bool:
        """gait_switch cycle_boundary: hold a gait that would take over a running one until the running
        gait's next phase 0 (next_batch starts it there); True if held.
        """
        if self.params.get('gait_switch') != 'cycle_boundary' or self.state != 'running' or self.drive is None \
                or self.sim is None:
            return False
        t_switch = self.drive.first_boundary(self.t_now())
        self.pending = Held(gait, t_switch)
        self.log.info(f'gait queued: it takes over at t = {t_switch:.6g} s, the running gait\'s next phase 0')
        return True

    def hold(self) -> None:
        """Stop swimming: at the running gait's next phase 0 the driven joints come to rest at that phase's
        angles (blended over transition_time); the passive joints relax under their springs, the body
        coasts to rest and the outputs go on.  A new gait (the last one sent again, too) or ~/reset swims again.
        """
        if self.state != 'running' or self.drive is None or self.sim is None or self.holding:
            self.log.info(f'hold: nothing to stop ({"already holding" if self.holding else self.state})')
            return
        t_switch = self.drive.first_boundary(self.t_now())
        angles = self.drive(np.array([t_switch]))[0][0]
        with self._gait_lock:                       # the gait that ran may be sent again to swim on
            self._last_gait = self._last_message = None
        self.pending = Held(still_gait(self.sw, angles), t_switch, hold=True)
        self.log.info(f'hold: the drive stops at t = {t_switch:.6g} s (the running gait\'s next phase 0)')
        self.on_status(OK)

    @property
    def holding(self) -> bool:
        """A hold is running or held for the next phase 0."""
        return self._holding or (self.pending is not None and self.pending.hold)

    def _switch_due(self, times):
        """The output times before a held gait's switch; the gait is started once no output before it is left."""
        held = self.pending
        if times[0] < held.t_switch - 1e-9:
            return times[times < held.t_switch - 1e-9]
        self.pending = None
        self._start_gait(held.gait, at=held.t_switch)
        self._holding = held.hold
        self.prediction = held.prediction
        return times

    def wait(self, timeout: float) -> None:
        """Sleep until a request (or ``timeout`` s)."""
        self._wake.wait(timeout)
        self._wake.clear()

    def sleep_until(self, due: float) -> bool:
        """Sleep until the monotonic time ``due``; False if a request or a stop came first (the
        batch is then planned again with it applied).
        """
        delay = due - time.monotonic()
        if delay > 0 and self._wake.wait(delay):
            self._wake.clear()
            if self._requests or self.should_stop():
                return False
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        return True

    def fail(self, reason: str) -> None:
        """The swim stops; a new gait or ~/reset starts again from the initial pose."""
        self.log.error(f'simulation failed: {reason}; swim stopped (send a gait or call ~/reset)')
        self.state = 'failed'
        self.last_reason = f'simulation failed: {reason}'
        self.sim = None
        self._adopt_pending()
        self.on_status(ERROR)

    def _adopt_pending(self) -> None:
        """A gait held for a cycle boundary becomes the current gait (a reset or a failure ends the cycle);
        a held hold is dropped.
        """
        if self.pending is not None and not self.pending.hold:
            self.gait, self.prediction = self.pending.gait, self.pending.prediction
        self.pending = None

    def t_now(self) -> float:
        return self.t_last if self.t_last is not None else 0.0

    def next_batch(self):
        """Output times to publish next, and the wall (monotonic) time they are due (None = now);
        (None, None) when nothing is due.
        """
        p = self.params
        rate = p['rate']
        rtf = p['real_time_factor']
        external = self.external_clock()
        if external:
            now_ns = self.clock_ns()
            if now_ns == 0:
                if not self._warned_clock:
                    self.log.warning('use_sim_time is true and publish_clock false: waiting for /clock')
                    self._warned_clock = True
                return None, None
            if self.origin_ns is None:
                self.origin_ns = now_ns
            t_target = (now_ns - self.origin_ns) * 1e-9
        k = self.k_next + np.arange(Pacer.batch_size(rate, rtf, external))
        times = self.grid_t0 + k / rate
        if self.pending is not None:
            times = self._switch_due(times)
        if self.t_finish is not None:
            times = times[times <= self.t_finish + 1e-9]
        if external:
            times = times[times <= t_target]
        if times.size == 0:
            if self.t_finish is not None and (self.t_last or 0.0) + 1.0 / rate > self.t_finish + 1e-9:
                self._cycles(self.t_finish)
            return None, None
        return times, (None if external else self.pacer.due(times[0], rtf, self.clock_ns()))

    def outputs(self, times) -> dict:
        """The integrator's state at the output times (physics.simulation.SwimmerSim.outputs)."""
        return self.sim.outputs(times)

    def stamps(self, times) -> np.ndarray:
        """Header stamps (ns): simulation time with /clock (ours or an external one); otherwise
        the wall ROS time at which each output is due, so stamps never lead the wall clock.
        """
        rtf = self.params['real_time_factor']
        if self.publish_clock or self.external_clock():
            return (self.origin_ns or 0) + np.round(np.asarray(times) * 1e9).astype(np.int64)
        if rtf > 0 and self.pacer.anchor is not None:
            return self.pacer.stamps_ns(times, rtf)
        return np.full(np.shape(times), self.clock_ns(), dtype=np.int64)   # flat out

    def output_steps(self) -> tuple[int, int]:
        """Output steps between two pose / odom messages (>= 1) and two marker arrays (0: none)."""
        p = self.params
        return (divisor_steps(p['rate'], p['pose_rate'], 'pose_rate')[0] or 1,
                divisor_steps(p['rate'], p['marker_rate'], 'marker_rate')[0])

    def advance(self, times) -> None:
        """The outputs at ``times`` are published: move the grid on, log the cycles they complete."""
        self.t_last = float(times[-1])
        self.k_next += len(times)
        self._cycles(self.t_last)

    def _new_sim(self):
        p = self.params
        shape = p['initial_shape']
        return SwimmerSim(self.sw, pose=p['initial_pose'],
                          passive=[shape[j] if j < len(shape) else 0.0 for j in self.sw.passive_joints],
                          tolerance=p['tolerance'], integrator=p['integrator'],
                          budget=p['integration_budget'], should_stop=self.should_stop)

    def _start_gait(self, gait: Gait, at: float | None = None):
        """Run ``gait`` from now (or, held for a cycle boundary, from its phase 0 at ``at``, the output grid
        going on unchanged).
        """
        p = self.params
        first = self.sim is None and self.t_last is None
        resumed = self.state != 'running'
        if self.sim is None and not first:     # after a failure: from the initial state, at t now
            self.sim = self._new_sim()
            self.drive = None
        if first:
            self.sim = self._new_sim()
            clock_now = self.clock_ns()
            self.origin_ns = 0 if p['publish_clock'] else clock_now
            if self.external_clock() and clock_now == 0:
                self.origin_ns = None          # set when /clock first arrives
            t0 = 0.0
            self.grid_t0, self.k_next = 0.0, 0
            self.drive = Drive(gait, t0)
            self.wall_start, self.sim_start = time.monotonic(), 0.0
        elif at is not None:
            t0 = float(at)
            self.drive = Drive(gait, t0, previous=self.drive.simplify(t0), transition=p['transition_time'])
            self.wall_start, self.sim_start = time.monotonic(), self.t_now()
        else:
            t0 = self.t_now()
            if self.state == 'finished' or self.drive is None:
                self.drive = Drive(gait, t0)
            else:
                self.drive = Drive.joining(gait, t0, self.drive.simplify(t0), p['transition_time'])
            self.grid_t0, self.k_next = t0 + 1.0 / p['rate'], 0
            self.wall_start, self.sim_start = time.monotonic(), t0
        self.sim.start(self.drive, t0)
        self.gait = gait
        self._holding = False
        self.prediction = {}
        if first:       # real time: output t is due when the wall clock reaches its stamp
            self.pacer.anchor_at(t0, time.monotonic() - (self.clock_ns() - clock_now) * 1e-9, clock_now)
        elif resumed:   # after a pause the stamps lag the wall clock; pace from now
            self.pacer.reset()
        t_cycles = self.drive.first_boundary(t0)
        self._begin_cycles(t_cycles)
        self.state = 'running'
        self.last_reason = ''
        phase = ((t0 - self.drive.t_start) / gait.period) % 1.0
        self.log.info(f'gait accepted: period {gait.period:.6g} s, {gait.times.size} samples '
                      f'({gait.kind}), joining at t = {t0:.6g} s at phase {phase:.3f}; whole cycles '
                      f'from t = {t_cycles:.6g} s')
        self.on_status(OK)

    def reset(self):
        """Back to the initial pose and shape; the current gait restarts at phase 0 (time runs on)."""
        if self.sim is None and self.gait is None:
            return
        t0 = self.t_now()
        p = self.params
        self._adopt_pending()
        self.sim = self._new_sim()
        if self.gait is not None:
            self.drive = Drive(self.gait, t0)
            self.sim.start(self.drive, t0)
            self.grid_t0, self.k_next = t0 + 1.0 / p['rate'], 0
            self.pacer.reset()
            self.wall_start, self.sim_start = time.monotonic(), t0
            self._begin_cycles(t0)
            self.state = 'running'
        self.log.info('reset to the initial pose and shape')
        self.on_status(OK)

    def apply_params(self, changed: dict, on_params: Callable[[dict], None] | None = None):
        """A parameter change (``params`` already holds the new values): a model change applies
        from the current time; ``on_params(changed)`` does the node's part once the swimmer is rebuilt.
        """
        p = self.params
        if MODEL_KEYS & changed.keys():
            with self.lock:
                self.sw = node_swimmer(p)
            if self.sim is not None:
                self.sim.set_swimmer(self.sw, self.t_now())
                if self.state == 'running':
                    self._begin_cycles(self.t_now())
            if self.gait is not None:
                self.prediction = self.predict(self.gait)
        if on_params is not None:
            on_params(changed)
        if 'rate' in changed and self.sim is not None:
            self.grid_t0, self.k_next = self.t_now() + 1.0 / p['rate'], 0
        if {'rate', 'real_time_factor'} & changed.keys():
            self.pacer.reset()
            self.wall_start, self.sim_start = time.monotonic(), self.t_now()
        if self.sim is not None:
            self.sim.tol = p['tolerance']
            self.sim.integrator = p['integrator']
            self.sim.budget = p['integration_budget']
        if 'max_cycles' in changed and self.state in ('running', 'finished') and self.gait is not None:
            n = p['max_cycles']
            self.t_finish = (self.cycle.t_start + n * self.gait.period) if n > 0 else None
            if self.state == 'finished' and (n == 0 or self.cycle.n < n):
                self.state = 'running'
        if 'frame' in changed and self.gait is not None:
            self.prediction = self.predict(self.gait)
            if self.state == 'running':
                self._begin_cycles(self.t_now())
        self.on_status(OK)

    # ------------------------------------------------------------------ cycles
    def _frame_pose(self, pose, r):
        key = (self.sw, self.params['frame'])
        if self._frame_key != key:
            self._frame_obj, self._frame_key = make_frame(*key), key
        try:
            beta, _ = self._frame_obj.offset(np.asarray(r, float))
        except ValueError as exc:      # e.g. min-perturbation frame outside its grid
            if not self._frame_warned:
                self.log.warning(f"frame {key[1]}: {exc}; per-cycle figures use the middle-link frame")
                self._frame_warned = True
            beta = np.zeros(np.shape(pose))
        return se2_compose(pose, beta)

    def _boundary(self, t):
        return self._boundaries(np.array([t]))[0]

    def _boundaries(self, t):
        """State at cycle boundaries t (array): pose, shape, energy, pose in the status frame."""
        out = self.sim.outputs(t)
        r = out['alpha']
        fp = self._frame_pose(out['pose'], r)
        return [Boundary(t=float(t[i]), pose=out['pose'][i], frame_pose=fp[i], alpha=r[i],
                         energy=float(out['energy'][i])) for i in range(t.size)]

    def _begin_cycles(self, t0):
        n_max = self.params['max_cycles']
        self.cycle = CycleLog(t0, self.gait.period, self._boundary(t0))
        self.t_finish = (t0 + n_max * self.gait.period) if n_max > 0 else None

    def _cycles(self, t_now):
        T = self.gait.period
        changed = False
        due = self.cycle.pending(t_now)
        for b in (self._boundaries(due) if due.size else []):
            rec = self.cycle.add(b)
            n = rec['cycle']
            changed = True
            now = time.monotonic()
            info = now - self._last_cycle_log > 0.5 or n <= 3     # at most 2 INFO lines per wall second
            log = self.log.info if info else self.log.debug
            if info:
                self._last_cycle_log = now
            log(f"cycle {n}: forward speed {rec['forward_speed']:.6g} (net {rec['net_speed']:.6g}), "
                f"power {rec['average_power']:.6g}, "
                f"efficiency {rec['efficiency']:.6g}, alpha2 drift {rec['alpha2_drift']:.2e}")
        n_max = self.params['max_cycles']
        if n_max > 0 and self.cycle.n >= n_max and self.state == 'running':
            self.state = 'finished'
            self.log.info(f'finished {n_max} cycles: holding (a new gait or ~/reset restarts)')
            changed = True
        if changed:
            # status: on every state change, else at most 5 per wall second (flat-out runs
            # complete hundreds of cycles per second)
            now = time.monotonic()
            if self.state != 'running' or self.cycle.n <= 3 or now - self._last_status > 0.2:
                self._last_status = now
                self.on_status(OK)
        self.sim.forget_before(t_now - 1.5 * T)

    # ------------------------------------------------------------------ status
    def status(self, level: str = OK) -> tuple[str, str, dict]:
        """(level, message, values) of ``~/status``: the keys of codec.SIMULATOR_STATUS_KEYS and more.

        Each call is one status (its ``sequence`` counts them); ERROR while the swim is failed.
        """
        if self.state == 'failed':
            level = ERROR                 # until a new gait or ~/reset
        self._status_seq += 1
        vals = {'sequence': self._status_seq, 'state': self.state, 'sim_time': float(self.t_now()),
                'messages_published': self.published, 'frame': self.params['frame']}
        msg = self.state
        if self.gait is not None and self.cycle is not None:
            T = self.gait.period
            hist = self.cycle.records
            vals.update({'gait_period': float(T), 'gait_kind': self.gait.kind,
                         'gait_samples': int(self.gait.times.size), 'gait_start': self.cycle.t_start,
                         'gait_start_stamp': float(self.stamps([self.cycle.t_start])[0]) * 1e-9,
                         'cycles_completed': self.cycle.n,
                         'drive_coefficients': np.atleast_2d(self.gait.coefficients)})   # a row per driven joint
            if self.pending is not None:
                vals['next_gait_at'] = float(self.pending.t_switch)     # a gait (or a hold) is held for this time
            vals['holding'] = self.holding
            if self.wall_start is not None:
                now = time.monotonic()
                wall = now - self.wall_start
                vals['wall_time'] = float(wall)
                if wall > 0:
                    vals['achieved_real_time_factor'] = float((self.t_now() - self.sim_start) / wall)
                prev = self._rtf_mark
                if prev is not None and now - prev[1] > 0.05 and self.t_now() > prev[0]:
                    vals['recent_real_time_factor'] = float((self.t_now() - prev[0]) / (now - prev[1]))
                self._rtf_mark = (self.t_now(), now)
            if hist:
                vals.update({'last_cycle_' + k: v for k, v in hist[-1].items() if k != 'cycle'})
                mean = self.cycle.means()
                vals.update({'mean_speed': mean['speed'], 'mean_forward_speed': mean['forward_speed'],
                             'mean_net_speed': mean['net_speed'], 'mean_average_power': mean['average_power'],
                             'mean_efficiency': mean['efficiency'],
                             'mean_over_cycles': [c.index for c in self.cycle.settled()],
                             'cycle_speeds': [c.speed for c in self.cycle.cycles]})
                msg = f"{self.state}: cycle {self.cycle.n}, mean speed {mean['speed']:.6g}"
            if self.prediction:
                pr = self.prediction
                vals.update({'predicted_speed': float(pr['speed']),
                             'predicted_forward_speed': float(pr['forward_speed']),
                             'predicted_net_speed': float(pr['net_speed']),
                             'predicted_average_power': float(pr['average_power']),
                             'predicted_efficiency': float(pr['efficiency']),
                             'predicted_displacement': pr['displacement'],
                             'predicted_displacement_middle': pr['displacement_middle'],
                             'predicted_exact': bool(pr['exact'])})
                if hist:
                    err = (mean['speed'] - pr['speed']) / pr['speed'] * 100 if pr['speed'] else float('nan')
                    vals['speed_error_percent'] = float(err)
                    msg += f" (predicted {pr['speed']:.6g}, {err:+.4f} %)"
        if self.last_reason:
            msg += f'; {self.last_reason}'
        return level, msg, vals
