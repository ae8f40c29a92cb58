"""Navigation against a running simulator (no ROS): what the ``navigator`` node decides, cycle by cycle.

The offline navigator (navigate.py) owns its simulator and switches gaits exactly at cycle
boundaries.  Online, the swimmer is somebody else's process: the navigator sees the simulator's
``pose`` (base link) and ``joint_states`` (the shape, with stamps), publishes a library gait, and the
simulator joins it at the phase nearest its running drive and blends it in.  :class:`OnlineNavigation`
is the ROS-free part of that loop:

* **time**: the stamps of ``pose`` and ``joint_states`` are simulated time when the simulator
  publishes /clock (or at real_time_factor 1), otherwise wall time that advances
  1 / real_time_factor as fast (dds_profile.py).  :class:`TimeScale` measures simulated seconds
  per stamp second from the driven joint itself: its change between two joint states over its
  reported rate (alpha_dot is per simulated second), so no parameter of the simulator is needed;
* **cycles**: one decision per period of the gait being swum (simulated time), from the pose of
  the library's frame (base pose composed with the frame offset of the shape at that stamp);
* **the law**: PurePursuit or Lookahead (pursuit.py) with its feedback on the model: a window is
  measured as one cycle of the running entry only if it is one period long and, when the simulator
  reports its gait (:meth:`OnlineNavigation.confirm`, from its ``~/status``), that entry ran a whole
  cycle before the window opened (a gait is joined late when the simulator or the navigator is busy,
  and a window swum with the previous gait must not be taken for the new one); without reports, the
  second window after a switch;
* **a goal behind**: the side of the sharpest turn, once taken, is kept until the goal is no longer
  behind (:meth:`OnlineNavigation.turn`);
* **heading** (optional): the law steers a position; for a goal with a heading it steers to a
  point on the line through the goal along the heading, ``carrot`` (0.6) x the current distance
  behind the goal, which slides onto the goal as the swimmer nears, so it comes in along the line;
  a swimmer within the tolerance but off in heading swims on (round again) until both hold or
  ``max_cycles`` is up;
* the figures of a result: distance and heading error, time, energy (the driven joints' work
  tau . alpha_dot integrated over simulated time), path length of the frame's positions at the
  decisions, cycles and gait switches; the planned path (the chosen entry repeated, closed form).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from ..physics import fourier
from ..physics.frames import make_frame
from ..physics.reconstruction import se2_between, se2_compose
from .navigate import AUTO_LAW, DEFAULT_MAX_CYCLES, DEFAULT_TOLERANCE, check_goal, make_law, resolve_law
from .pursuit import PurePursuit

DEFAULT_HEADING_TOLERANCE = 0.3     # rad
MAX_TOLERANCE = 10.0                # BL
PLAN_CYCLES = 400                   # longest planned path drawn (cycles of the chosen entry)
PHASE_TOLERANCE = 0.01             # a window is measured only if it is one cycle to this fraction of a period

# outcomes (the SwimTo action's error codes use the same numbers)
NONE, UNKNOWN, INVALID_GOAL, NOT_REACHED, CANCELED, NO_POSE, SIMULATOR_FAILED = range(7)


def wrap(angle: float) -> float:
    """An angle in (-pi, pi]."""
    return float(math.atan2(math.sin(angle), math.cos(angle)))


def yaw_of(qx, qy, qz, qw) -> float:
    """Yaw of a quaternion (ValueError if it is not finite or has no length)."""
    q = np.array([qx, qy, qz, qw], float)
    n = float(np.linalg.norm(q))
    if not np.all(np.isfinite(q)) or n < 1e-9:
        raise ValueError(f'orientation must be a finite, non-zero quaternion (got {q.tolist()})')
    qx, qy, qz, qw = q / n
    return float(math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))


@dataclass(frozen=True)
class GoalSpec:
    x: float
    y: float
    heading: float | None           # None: position only
    tolerance: float
    heading_tolerance: float
    max_cycles: int


def goal_spec(x, y, yaw, frame_id: str, world_frame: str, *, tolerance=0.0, use_heading=False,
              heading_tolerance=0.0, max_cycles=0, default_tolerance=DEFAULT_TOLERANCE,
              default_heading_tolerance=DEFAULT_HEADING_TOLERANCE, default_max_cycles=DEFAULT_MAX_CYCLES) -> GoalSpec:
    """A checked goal (ValueError with the reason): finite, within 1e4 BL, in ``world_frame``
    (an empty frame_id means it), a tolerance in (0, 10) BL (0: the default), ...
    """
    frame_id = str(frame_id).strip().lstrip('/')
    if frame_id not in ('', world_frame):
        raise ValueError(f"goal frame_id must be the world frame {world_frame!r} or empty (got {frame_id!r}: "
                         f"no transform to other frames)")
    gx, gy = check_goal((x, y))
    tol = float(tolerance) if tolerance else float(default_tolerance)
    if not (math.isfinite(tol) and 0 < tol < MAX_TOLERANCE):
        raise ValueError(f'tolerance must be in (0, {MAX_TOLERANCE:g}) BL, or 0 for the default (got {tolerance!r})')
    htol = float(heading_tolerance) if heading_tolerance else float(default_heading_tolerance)
    if not (math.isfinite(htol) and 0 < htol <= math.pi):
        raise ValueError(f'heading_tolerance must be in (0, pi] rad, or 0 for the default (got {heading_tolerance!r})')
    cycles = int(max_cycles) if max_cycles else int(default_max_cycles)
    if not 1 <= cycles <= 10 ** 6:
        raise ValueError(f'max_cycles must be in 1..1000000, or 0 for the default (got {max_cycles!r})')
    heading = None
    if use_heading:
        if yaw is None or not math.isfinite(float(yaw)):
            raise ValueError(f'use_heading needs a finite goal heading (got {yaw!r})')
        heading = wrap(float(yaw))
    return GoalSpec(gx, gy, heading, tol, htol, cycles)


class TimeScale:
    """Simulated seconds per stamp second, from consecutive samples of a driven joint.

    (alpha_1 - alpha_0) / (mean alpha_dot x stamp step): alpha_dot is per simulated second.  The
    median of the last ``window`` steps whose angle changed by more than ``min_step`` rad (near a
    turning point of the stroke the quotient is ill-conditioned); flat-out batches (equal stamps)
    give no estimate.
    """

    def __init__(self, window: int = 31, min_step: float = 1e-3):
        self.ratios: deque = deque(maxlen=window)
        self.min_step = float(min_step)
        self._last = None

    def add(self, stamp_ns: int, angle: float, rate: float) -> None:
        last, self._last = self._last, (int(stamp_ns), float(angle), float(rate))
        if last is None:
            return
        ds = (int(stamp_ns) - last[0]) * 1e-9
        step = float(angle) - last[1]
        mean_rate = 0.5 * (float(rate) + last[2])
        if ds <= 0 or abs(step) < self.min_step or abs(mean_rate) < 1e-9 or not math.isfinite(step / mean_rate):
            return
        ratio = step / (mean_rate * ds)
        if ratio > 0:
            self.ratios.append(ratio)

    @property
    def value(self) -> float | None:
        if len(self.ratios) < 3:
            return None
        return float(np.median(self.ratios))


def entry_samples(swimmer, entry, waypoints: int = 64):
    """(joint names, t, r, r_dot) of one period of a library entry's driven joints, uniformly sampled
    (the endpoint t = T repeats the first point), as the simulator's ``gait`` takes it.
    """
    driven = list(swimmer.driven_joints)
    t, a, da = fourier.period_samples([entry.drives[j + 1] for j in driven], entry.period, waypoints, endpoint=True)
    return [swimmer.joint_names[j] for j in driven], t, a, da


@dataclass
class Decision:
    entry: int                  # library entry to swim from now
    switched: bool              # a different entry from the one running (publish it)
    done: bool = False
    code: int = NONE
    message: str = ''


@dataclass
class OnlineNavigation:
    """One goal: feed it the frame pose at decision times (:meth:`due`, :meth:`decide`)."""

    library: object
    goal: GoalSpec
    law_name: str = AUTO_LAW                # resolved in __post_init__ ('auto': the body's default law)
    law: PurePursuit = field(init=False)
    current: int | None = None
    window_stamp: int | None = None         # ns: start of the running decision window
    window_pose: np.ndarray | None = None
    start_stamp: int | None = None
    scale: float = 1.0
    cycles: int = 0
    switches: int = 0
    energy: float = 0.0
    path_length: float = 0.0
    boundaries: list = field(default_factory=list)
    _same: int = 0                          # windows in a row of the running entry
    _turn_side: int = 0                     # +1 / -1: the side of a sharp turn towards a goal behind (turn())
    last_pose: np.ndarray | None = None
    last_stamp: int | None = None           # ns: the stamp of the last decision
    time_offset: float = 0.0                # s swum before the stamps last started over
    carrot: float = 0.6                     # heading goals: aim this fraction of the distance behind the goal
    swum: int | None = None                 # the entry the simulator reports swimming (:meth:`confirm`)
    swum_since: int | None = None           # ns: the stamp of its first whole cycle
    confirmed: bool = False                 # the simulator reports its gait (then only confirmed windows are measured)

    def __post_init__(self):
        self.law_name = resolve_law(self.law_name, self.library)
        self.law = make_law(self.law_name, self.library, self.goal.tolerance)

    # ------------------------------------------------------------------ geometry
    @property
    def target(self) -> tuple:
        """The point the law steers to: the goal, or with a heading a point on the line through the goal
        along its heading, ``carrot`` x the distance behind it (it slides onto the goal as the swimmer nears).
        """
        g = self.goal
        if g.heading is None or self.last_pose is None:
            return (g.x, g.y)
        back = self.carrot * self.distance(self.last_pose)
        return (g.x - back * math.cos(g.heading), g.y - back * math.sin(g.heading))

    def distance(self, pose) -> float:
        return float(math.hypot(self.goal.x - pose[0], self.goal.y - pose[1]))

    def heading_error(self, pose) -> float:
        if self.goal.heading is None:
            return 0.0
        return abs(wrap(self.law.travel_heading(pose) - self.goal.heading))

    def first_entry(self, pose=None) -> int:
        """The entry to start with (the straight one while the pose is unknown)."""
        return self.law.straight if pose is None else self.law.choose(pose, self.target)

    def period(self) -> float:
        return float(self.library.entries[self.current if self.current is not None else self.law.straight].period)

    def due(self, stamp_ns: int) -> bool:
        """Is a decision due at this stamp (a whole period of the running gait since the last one)?"""
        if self.window_stamp is None:
            return True
        return (int(stamp_ns) - self.window_stamp) * 1e-9 * self.scale >= self.period() * (1 - 1e-6)

    def elapsed(self, stamp_ns: int) -> float:
        """Simulated seconds since the goal's first decision."""
        if self.start_stamp is None:
            return self.time_offset
        return self.time_offset + max(0.0, (int(stamp_ns) - self.start_stamp) * 1e-9 * self.scale)

    def restart_stamps(self, last_stamp: int) -> None:
        """The stamps start over (a restarted simulator): keep the time swum so far, open a new window."""
        self.time_offset = self.elapsed(last_stamp)
        self.start_stamp = self.window_stamp = self.window_pose = None
        self._same = 0
        self.swum = self.swum_since = None

    def confirm(self, entry: int | None, since_ns: int | None) -> None:
        """The simulator reports swimming library entry ``entry`` (None: a gait not in the library) in whole
        cycles from the stamp ``since_ns``.  From the first report on, a window is measured (the law's
        feedback) only if that entry was running for a whole cycle before the window opened: a gait
        published is joined later (a busy simulator or navigator: several periods later), and a window
        swum with another gait than the one chosen must not be taken for it.  The decisions keep their
        cadence (one per period of the gait chosen); only the measuring waits for the report.
        """
        self.confirmed = True
        self.swum = None if entry is None else int(entry)
        self.swum_since = None if since_ns is None else int(since_ns)

    def _settled(self) -> bool:
        """May the window just closed be measured as one cycle of the running entry?"""
        if self.current is None or self.window_stamp is None:
            return False
        T = self.period()
        if not self.confirmed:          # no report from the simulator: the second window after a switch, a cycle long
            return self._same >= 2 and abs(self._stamp_seconds(self.last_stamp - self.window_stamp) - T) <= \
                PHASE_TOLERANCE * T
        if self.swum != self.current or self.swum_since is None:
            return False
        settled_from = self.swum_since + int(round(T * 1e9 / max(self.scale, 1e-12)))
        if self.window_stamp < settled_from - 10 ** 6:       # (1 ms: stamps on the output grid)
            return False
        # one cycle long (a pose missed, e.g. a busy navigator dropping messages, makes a window longer than a
        # cycle, ending elsewhere in the stroke, whose turn is not the gait's)
        return abs(self._stamp_seconds(self.last_stamp - self.window_stamp) - T) <= PHASE_TOLERANCE * T

    def _stamp_seconds(self, d_ns: int) -> float:
        return int(d_ns) * 1e-9 * self.scale

    def estimated_time_remaining(self, pose) -> float:
        """Distance over the top speed plus the bearing over the fastest turn rate (the lower bound's yardstick)."""
        d = math.hypot(self.target[0] - pose[0], self.target[1] - pose[1])
        return d / self.library.top_speed + abs(self.law.bearing(pose, self.target)) / self.library.max_turn_rate

    # ------------------------------------------------------------------ a decision
    def decide(self, stamp_ns: int, pose) -> Decision:
        """At a decision time: the frame pose ``pose`` (world); closes the running window."""
        pose = np.array(pose, float)
        if self.boundaries:               # a continuous heading (the measured turn per window must not jump by 2 pi)
            pose[2] = self.boundaries[-1][2] + wrap(pose[2] - self.boundaries[-1][2])
        self.last_pose = pose
        self.last_stamp = int(stamp_ns)
        if self.start_stamp is None:
            self.start_stamp = int(stamp_ns)
        if self.window_stamp is not None:
            self.cycles += 1
            prev = self.boundaries[-1]
            self.path_length += float(math.hypot(pose[0] - prev[0], pose[1] - prev[1]))
            self._same += 1
            if self._settled():                 # a whole window of this entry, already settled: measure it
                self.law.observe(self.current, se2_between(self.window_pose, pose))
        self.boundaries.append(pose.copy())
        d = self.distance(pose)
        herr = self.heading_error(pose)
        if d <= self.goal.tolerance and herr <= self.goal.heading_tolerance:
            return Decision(self.current, False, True, NONE, f'reached: {d:.4f} BL from the goal' +
                            (f', heading off by {herr:.3f} rad' if self.goal.heading is not None else '') +
                            f' after {self.cycles} cycles')
        if self.cycles >= self.goal.max_cycles:
            why = (f'the heading is off by {herr:.3f} rad > {self.goal.heading_tolerance:g}'
                   if d <= self.goal.tolerance else f'{d:.4f} BL from the goal')
            return Decision(self.current, False, True, NOT_REACHED,
                            f'not reached: {why} after {self.cycles} cycles (max_cycles)')
        i = self.turn(pose)
        switched = i != self.current
        if switched:
            if self.current is not None:
                self.switches += 1
            self._same = 0
        self.current = i
        self.window_stamp, self.window_pose = int(stamp_ns), pose.copy()
        return Decision(i, switched)

    def turn(self, pose) -> int:
        """The law's choice, with one exception: a goal behind is turned towards on the side first chosen.

        Behind, the law takes the sharpest turn to the goal's side; with the goal nearly straight behind, the
        side flips with the heading's wobble, and a gait joined a cycle or more late (online it is) turns the
        wrong way as often as the right one: the swimmer wobbles about the heading away from the goal and
        swims off.  So once a sharp turn is taken for a goal behind, its side is kept until the goal is no
        longer behind (or the law leaves the sharp turn).
        """
        law = self.law
        kd, mode = law._desired(pose, self.target)
        x, _ = law.goal_in_travel_frame(pose, self.target)
        if mode != 'sharp' or x > 0:
            self._turn_side = 0
            return law.choose(pose, self.target)
        side = 1 if kd > 0 else -1
        if self._turn_side and side != self._turn_side:
            side = self._turn_side
        self._turn_side = side
        k = law.geo.curvature
        return int(np.argmax(k)) if side > 0 else int(np.argmin(k))

    def add_power(self, power: float, dt_sim: float) -> None:
        if math.isfinite(power) and dt_sim > 0:
            self.energy += float(power) * dt_sim

    # ------------------------------------------------------------------ the planned path
    def planned_path(self, pose=None, entry=None, cycles=PLAN_CYCLES) -> np.ndarray:
        """(K + 1, 2): the frame's positions if ``entry`` were repeated from ``pose`` (closed form,
        the law's per-entry geometry), up to the cycle nearest the target.
        """
        pose = self.last_pose if pose is None else np.asarray(pose, float)
        i = self.current if entry is None else entry
        if pose is None or i is None:
            return np.zeros((0, 2))
        geo = self.law.geo
        theta = 2 * np.arcsin(np.clip(0.5 * geo.curvature[i] * geo.chord[i], -1, 1))
        t = geo.chord[i] * np.exp(1j * (geo.tangent[i] + 0.5 * theta))
        k = np.arange(0, cycles + 1)
        w = np.exp(1j * theta)
        geom = (1 - w ** k) / (1 - w) if abs(theta) > 1e-12 else k + 0j
        z = complex(pose[0], pose[1]) + np.exp(1j * pose[2]) * t * geom
        target = complex(*self.target)
        last = int(np.argmin(np.abs(z - target)))
        z = z[:max(last, 1) + 1]
        return np.column_stack([z.real, z.imag])


class FramePose:
    """The library frame's world pose from the base link's pose and the shape (com-mean: the centroid)."""

    def __init__(self, swimmer, frame: str):
        self.frame = make_frame(swimmer, frame)

    def __call__(self, base_pose, alpha) -> np.ndarray:
        beta = self.frame.offset(np.asarray(alpha, float))[0]
        return se2_compose(np.asarray(base_pose, float), beta)
