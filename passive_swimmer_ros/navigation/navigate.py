"""Swim to a goal offline: the pursuit law picks a library gait every cycle, the exact simulator
swims it (navigation/swim.py), and the simulator's topics go straight to a bag (no ROS, no DDS).

The topics are those of ``passive-swimmer simulate`` (sim/offline.py: ``/joint_states``,
``/pose``, ``/odom``, ``/markers``, ``/clock``, the node's CDR rows of sim/rows.py) plus the goal
as ``/goal_pose`` (geometry_msgs/PoseStamped, latched: what RViz's and Foxglove's goal tools
publish) and the path swum as ``/navigator/path`` (nav_msgs/Path of the cycle boundaries,
latched, written at the end).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .pursuit import Lookahead, PurePursuit, settled
from .swim import DEFAULT_BLEND, SwitchingSwim

DEFAULT_TOLERANCE = 0.05      # BL: goal reached when the body's centroid at a cycle boundary is this close
DEFAULT_MAX_CYCLES = 3000
LAWS = ('pursuit', 'lookahead')
AUTO_LAW = 'auto'             # the law the library's body is measured to need (DEFAULT_LAWS)
DEFAULT_LAWS = {'tlink': 'lookahead'}
"""Body kind -> feedback law for ``law='auto'`` (others: pursuit).  Pure pursuit orbits most T-link goals, whose
entries start along tangents up to 1.1 rad apart; the lookahead reaches them (docs/navigation.md)."""


def resolve_law(law: str, library) -> str:
    """``law`` itself, or for 'auto' the default of the body the library was built for (DEFAULT_LAWS)."""
    if law == AUTO_LAW:
        return DEFAULT_LAWS.get(library.swimmer_definition.get('kind'), 'pursuit')
    if law not in LAWS:
        raise ValueError(f"law must be one of {', '.join((AUTO_LAW,) + LAWS)} (got {law!r})")
    return law


def make_law(law: str, library, tolerance: float) -> PurePursuit:
    """The feedback law ``law`` ('auto', 'pursuit' or 'lookahead') for goals of ``tolerance`` BL."""
    if resolve_law(law, library) == 'lookahead':
        return Lookahead(library, reach=0.8 * tolerance)
    return PurePursuit(library)


@dataclass
class NavigationResult:
    reached: bool
    message: str
    goal: tuple
    tolerance: float
    cycles: int
    time: float                    # s of swimming
    final_error: float             # BL from the goal at the last boundary
    path_length: float             # BL along the cycle boundaries
    energy: float                  # dissipated
    lower_bound_time: float        # d / top speed + |bearing| / max turn rate
    switches: int
    max_transient: float           # BL: largest |measured - predicted| translation in a cycle
    max_rotation_transient: float  # rad
    max_angle_jump: float          # rad: largest unblended driven-angle jump at a switch (the blend removes it)
    max_rate_jump: float           # rad/s
    wall_seconds: float = 0.0
    boundaries: np.ndarray | None = field(default=None, repr=False)   # (cycles + 1, 3) library-frame poses
    chosen: list = field(default_factory=list, repr=False)            # entry kappa per cycle

    @property
    def distance(self) -> float:
        return float(math.hypot(self.goal[0] - self.boundaries[0, 0], self.goal[1] - self.boundaries[0, 1]))

    @property
    def energy_per_distance(self) -> float:
        d = self.distance
        return self.energy / d if d > 0 else float('nan')

    @property
    def real_time_factor(self) -> float:
        return self.time / self.wall_seconds if self.wall_seconds > 0 else float('inf')

    def to_dict(self) -> dict:
        return {'reached': self.reached, 'message': self.message, 'goal': list(self.goal),
                'tolerance': self.tolerance, 'cycles': self.cycles, 'time': self.time,
                'final_error': self.final_error, 'path_length': self.path_length, 'energy': self.energy,
                'energy_per_distance': self.energy_per_distance, 'distance': self.distance,
                'lower_bound_time': self.lower_bound_time, 'time_over_lower_bound':
                    self.time / self.lower_bound_time if self.lower_bound_time > 0 else None,
                'switches': self.switches, 'max_transient': self.max_transient,
                'max_rotation_transient': self.max_rotation_transient, 'max_angle_jump_unblended':
                    self.max_angle_jump, 'max_rate_jump_unblended': self.max_rate_jump,
                'wall_seconds': self.wall_seconds, 'real_time_factor': self.real_time_factor}


def check_goal(goal, pose=(0.0, 0.0, 0.0)):
    """(x, y) floats of a goal, or ValueError with the reason."""
    try:
        x, y = (float(v) for v in goal[:2])
    except (TypeError, ValueError, IndexError):
        raise ValueError(f'goal must be X,Y numbers (got {goal!r})')
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f'goal must be finite (got {x!r}, {y!r})')
    if max(abs(x), abs(y)) > 1e4:
        raise ValueError(f'goal must be within 1e4 body lengths of the origin (got {x:g}, {y:g})')
    return x, y


class Navigation:
    """One swim to a goal, cycle by cycle (the offline command and the ROS node share it)."""

    def __init__(self, swimmer, library, goal, *, pose=(0.0, 0.0, 0.0), tolerance=DEFAULT_TOLERANCE,
                 blend=DEFAULT_BLEND, start='limit-cycle', max_cycles=DEFAULT_MAX_CYCLES, law=AUTO_LAW,
                 solver='cycle'):
        self.goal = check_goal(goal)
        self.law_name = resolve_law(law, library)
        if not 0 < tolerance < 10:
            raise ValueError(f'tolerance must be in (0, 10) BL (got {tolerance})')
        self.library = library
        self.law = make_law(self.law_name, library, tolerance)
        self.tolerance = float(tolerance)
        self.max_cycles = int(max_cycles)
        pose = np.asarray(pose, float)
        self.swim = SwitchingSwim(swimmer, library, library.nearest(0.0), pose=pose, blend=blend, start=start,
                                  solver=solver)
        first = self.law.choose(self.swim.frame_pose, self.goal)
        if first != self.swim.current:      # start on the first gait's own limit cycle
            self.swim = SwitchingSwim(swimmer, library, first, pose=pose, blend=blend, start=start, solver=solver)
        self.lower_bound = self.law.lower_bound(self.swim.frame_pose, self.goal)
        self.boundaries = [self.swim.frame_pose.copy()]
        self.chosen = []
        self.done = self.error <= self.tolerance

    @property
    def error(self) -> float:
        p = self.swim.frame_pose
        return float(math.hypot(self.goal[0] - p[0], self.goal[1] - p[1]))

    def step(self):
        """Swim one cycle of the gait the law picks; returns the CycleRecord."""
        i = self.swim.current
        if self.swim.records:           # (the law predicts the switch from the entry running)
            i = self.law.choose(self.swim.frame_pose, self.goal, i)
        rec = self.swim.cycle(i)
        prev = self.swim.records[-2] if len(self.swim.records) > 1 else None
        if not rec.switched and prev is not None and not prev.switched and prev.index == i and \
                settled(prev.measured, rec.measured, self.library.kappa_max):
            self.law.observe(i, rec.measured)
        self.boundaries.append(rec.frame1.copy())
        self.chosen.append(float(self.library.entries[i].kappa))
        if self.error <= self.tolerance:
            self.done = True
        return rec

    def result(self, wall=0.0) -> NavigationResult:
        recs = self.swim.records
        b = np.array(self.boundaries)
        reached = self.error <= self.tolerance
        msg = (f'reached ({self.error:.4f} BL from the goal) after {len(recs)} cycles, {self.swim.t:.1f} s' if reached
               else f'not reached: {self.error:.4f} BL from the goal after {len(recs)} cycles')
        sw_recs = [r for r in recs if r.switched]
        return NavigationResult(
            reached, msg, self.goal, self.tolerance, len(recs), float(self.swim.t), self.error,
            float(np.sum(np.hypot(*np.diff(b[:, :2], axis=0).T))) if len(b) > 1 else 0.0,
            float(sum(r.energy for r in recs)), self.lower_bound, len(sw_recs),
            float(max((r.transient for r in recs), default=0.0)),
            float(max((r.rotation_transient for r in recs), default=0.0)),
            float(max((r.angle_jump for r in sw_recs), default=0.0)),
            float(max((r.rate_jump for r in sw_recs), default=0.0)), wall, b, list(self.chosen))


def navigate(swimmer, library, goal, *, pose=(0.0, 0.0, 0.0), tolerance=DEFAULT_TOLERANCE, blend=DEFAULT_BLEND,
             start='limit-cycle', max_cycles=DEFAULT_MAX_CYCLES, law=AUTO_LAW, on_cycle=None,
             should_stop=lambda: False, solver='cycle'):
    """Swim to ``goal`` (x, y in BL, world frame); ``on_cycle(nav, record)`` after every cycle.

    ``solver``: 'cycle' (a cycle per CycleSolver solve) or 'simulator' (the node's SwimmerSim; swim.py).
    """
    t0 = time.perf_counter()
    nav = Navigation(swimmer, library, goal, pose=pose, tolerance=tolerance, blend=blend, start=start,
                     max_cycles=max_cycles, law=law, solver=solver)
    while not nav.done and len(nav.swim.records) < nav.max_cycles and not should_stop():
        rec = nav.step()
        if on_cycle is not None:
            on_cycle(nav, rec)
    return nav.result(time.perf_counter() - t0)


@lru_cache(maxsize=8)
def _output_rows(swimmer, world_frame, body_frame):
    """The simulator's message layouts for a swimmer and frame names (built once: milliseconds; read only)."""
    from ..sim.rows import OutputRows
    return OutputRows(swimmer, world_frame, body_frame)


def navigate_to_bag(swimmer, library, goal, bag_dir, *, rate=100.0, marker_rate=10.0, tolerance=DEFAULT_TOLERANCE,
                    blend=DEFAULT_BLEND, start='limit-cycle', max_cycles=DEFAULT_MAX_CYCLES, law=AUTO_LAW,
                    world_frame='world', body_frame='middle_link'):
    """navigate() with the simulator's topics written to the bag ``bag_dir`` (see the module docstring).

    The result's ``wall_seconds`` is the whole call: the swim, the rows, opening and closing the bag.
    """
    wall0 = time.perf_counter()
    from ..bag.metadata import TopicInfo
    from ..bag.writer import BagWriter
    from ..sim.cdr import default_message, serialize
    from ..sim.offline import BLOCK, LATCHED, STREAM
    from ..sim.rows import ORDER, TOPIC_NAMES, TOPIC_TYPES
    from ..bag.mcap_file import MESSAGE_RECORD
    if not 0 < rate <= 1e4:
        raise ValueError(f'rate must be in (0, 1e4] Hz (got {rate:g})')
    marker_every = max(1, int(round(rate / marker_rate))) if marker_rate > 0 else 0
    goal = check_goal(goal)
    rows = _output_rows(swimmer, world_frame, body_frame)
    start_ns = time.time_ns()
    bag = BagWriter(bag_dir, sync=False, chunk_crc=False)
    state = {'k': 0, 'written': 0}
    try:
        gp = default_message('geometry_msgs/msg/PoseStamped')
        gp.header.frame_id = world_frame
        gp.pose.position.x, gp.pose.position.y = goal
        gp.pose.orientation.w = 1.0
        gid = bag.add_topic(TopicInfo('/goal_pose', 'geometry_msgs/msg/PoseStamped', (LATCHED,)))
        bag.write(gid, serialize(gp, 'geometry_msgs/msg/PoseStamped'), start_ns, start_ns)
        ids, names = {}, {}
        for key in ORDER:
            if key == 'markers' and not marker_every:
                continue
            name = TOPIC_NAMES[key]
            names[key] = name if name.startswith('/') else '/' + name
            ids[key] = bag.add_topic(TopicInfo(names[key], TOPIC_TYPES[key], (STREAM,)))

        pending = []            # per cycle the samples at its output steps, converted and written BLOCK steps at a time

        def flush():
            if not pending:
                return
            out = state['swim'].outputs_of(pending)
            pending.clear()
            k0 = state['written']
            stamps = np.round(out['t'] * 1e9).astype(np.int64)
            r = rows.serialize(out, stamps, k0, 1, marker_every, True, head=MESSAGE_RECORD.itemsize)
            for key in ids:
                if r.get(key) is not None:
                    idx = r['index_' + key]
                    bag.write_many(ids[key], r[key], start_ns + stamps[idx], header_room=True)
            state['written'] = k0 + stamps.size

        def write(nav, rec):
            k = np.arange(state['k'], int(math.floor(rec.t1 * rate + 1e-9)) + 1)    # the steps up to t1
            k = k[k / rate <= rec.t1 + 1e-12]
            if not k.size:
                return
            pending.append(nav.swim.samples(k / rate))
            state['swim'] = nav.swim
            state['k'] = int(k[-1]) + 1
            if state['k'] - state['written'] >= BLOCK:
                flush()

        res = navigate(swimmer, library, goal, tolerance=tolerance, blend=blend, start=start, max_cycles=max_cycles,
                       law=law, on_cycle=write)
        flush()
        path = default_message('nav_msgs/msg/Path')
        path.header.frame_id = world_frame
        for p in res.boundaries:
            ps = default_message('geometry_msgs/msg/PoseStamped')
            ps.header.frame_id = world_frame
            ps.pose.position.x, ps.pose.position.y = float(p[0]), float(p[1])
            ps.pose.orientation.z, ps.pose.orientation.w = math.sin(p[2] / 2), math.cos(p[2] / 2)
            path.poses.append(ps)
        pid = bag.add_topic(TopicInfo('/navigator/path', 'nav_msgs/msg/Path', (LATCHED,)))
        end_ns = start_ns + int(round(res.time * 1e9))
        bag.write(pid, serialize(path, 'nav_msgs/msg/Path'), end_ns, end_ns)
    except BaseException:
        bag.close()
        raise
    bag.close()
    res.wall_seconds = time.perf_counter() - wall0
    return res


def plot_navigation(result: NavigationResult, path, title=''):
    """PNG of the boundary path, the goal and its tolerance circle."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    b = result.boundaries
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.plot(b[:, 0], b[:, 1], '-', lw=1.2, label='body centroid at cycle boundaries')
    ax.plot(b[0, 0], b[0, 1], 'ko', ms=4, label='start')
    ax.add_patch(plt.Circle(result.goal, result.tolerance, fill=False, color='C3'))
    ax.plot(*result.goal, 'r*', ms=10, label='goal')
    ax.set_aspect('equal')
    ax.set_xlabel('x (BL)')
    ax.set_ylabel('y (BL)')
    ax.set_title(title or result.message, fontsize=8)
    ax.legend(fontsize=7, loc='best')
    fig.tight_layout()
    fig.savefig(Path(path), dpi=120)
    plt.close(fig)
    return Path(path)
