"""Swimming a sequence of library gaits, switching at cycle boundaries, with the exact simulator.

A switch happens at a cycle boundary t_b of the running gait.  The new gait starts at its own
phase 0 there, and the driven joints' angles are blended from the running drive into the new
one over ``blend`` x the new period with the simulator's C2 smoothstep
(physics.gait_input.Drive): the driven angles, their rates and accelerations are continuous at t_b
(exactly, not within a tolerance) and at the end of the blend.  The passive joints' state is
carried over (every cycle starts from the state the one before ended in), so the passive joints
leave their old limit cycle and relax onto the new one: that transient is integrated, not
assumed away.  Each cycle is one solve of physics.cycle_solver.CycleSolver (the cycle's passive
dynamics as one multi-piece Chebyshev collocation system, one damped Newton over every node);
``solver='simulator'`` swims on the node's own integrator physics.simulation.SwimmerSim instead
(SwimmerSim.start keeps the state at t_b), the reference the cycle solver is tested against.  A
cycle of the same gait after the same switch (or without one) is the same drive over the cycle,
so the cycle solver keys it by the entries and phases of the drive (:meth:`SwitchingSwim.drive_key`):
the last such cycle gives the next one's Newton start, and a cycle whose start state is the
stored one's within 1e-10 rad (the passive joint settled on the gait's limit cycle, or a pattern
of switches that repeats) is that cycle, re-used rather than solved again.

Each cycle's record holds the base-link pose at both boundaries (the simulator's ``pose``) and
the pose of the library's frame (com-mean by default: the body's centroid and mean heading,
base pose composed with the frame offset beta(r) of the shape at that instant), the library's
predicted displacement per cycle for that gait (its limit cycle, in the library frame) and the
measured one, their difference (the transient), the energy, and the jump the driven angles and
rates would have had without the blend.  (The base link's own pose is a poor measure of a
switch: a new gait's different mean shape turns the middle link against the body by a few
tenths of a radian while the body as a whole barely moves.)
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..physics import fourier
from ..physics.cycle_solver import DEFAULT_REUSE, CycleSolver
from ..physics.gait_input import Drive, Gait
from ..physics.frames import make_frame
from ..physics.passive import assemble
from ..physics.reconstruction import se2_between
from ..physics.simulation import StateLayout, SwimmerSim

DEFAULT_BLEND = 0.5
"""Blend length after a switch, in periods of the new gait."""
SOLVERS = ('cycle', 'simulator')
MEMO_SIZE = 256               # drives over a cycle (entry pairs) whose last solution the cycle solver keeps


def gait_of(swimmer, drives: dict, period: float) -> Gait:
    """The simulator's Gait (Fourier kind) of drives {joint (1-based): series} with ``period``."""
    driven = tuple(swimmer.driven_joints)
    C = np.stack([np.asarray(drives[j + 1], float) for j in driven])
    n = 2 * C.shape[1] + 2
    times = np.arange(n) / n * period
    pos = fourier.evaluate_at_many(C, times / period)[0]
    if len(driven) == 1:
        return Gait(float(period), times, pos[:, 0], 'fourier', C[0], driven=driven)
    return Gait(float(period), times, pos, 'fourier', C, driven=driven)


@dataclass
class CycleRecord:
    index: int                 # library entry swum
    t0: float
    t1: float
    pose0: np.ndarray          # base-link pose at t0 (world)
    pose1: np.ndarray
    frame0: np.ndarray         # library-frame pose at t0 (world)
    frame1: np.ndarray
    energy: float              # dissipated over the cycle
    predicted: np.ndarray      # library displacement per cycle (library frame)
    measured: np.ndarray       # se2_between(frame0, frame1)
    switched: bool
    angle_jump: float          # max |driven angle| jump at t0 without a blend (rad)
    rate_jump: float           # max |driven rate| jump at t0 without a blend (rad/s)

    @property
    def transient(self) -> float:
        """|measured - predicted| of the translation per cycle (BL)."""
        return float(np.hypot(*(self.measured[:2] - self.predicted[:2])))

    @property
    def rotation_transient(self) -> float:
        return float(abs(self.measured[2] - self.predicted[2]))


class SwitchingSwim:
    """The exact simulation of library gaits chosen cycle by cycle (see the module docstring).

    ``swimmer``: the simulated body (may differ from the library's model: model error);
    ``start``: 'limit-cycle' (the passive joints start at the first gait's limit-cycle state of the
    library's model) or 'rest' (passive joints at 0); ``solver``: 'cycle' (one CycleSolver solve per
    cycle) or 'simulator' (SwimmerSim, the node's integrator); ``reuse``: the cycle solver's re-use
    tolerance (rad; 0 solves every cycle).
    """

    def __init__(self, swimmer, library, first: int, pose=(0.0, 0.0, 0.0), blend=DEFAULT_BLEND,
                 start='limit-cycle', tolerance=1e-9, solver='cycle', reuse=DEFAULT_REUSE):
        if start not in ('limit-cycle', 'rest'):
            raise ValueError(f"start must be limit-cycle or rest (got {start!r})")
        if not 0 < blend <= 2:
            raise ValueError(f'blend must be in (0, 2] periods (got {blend})')
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(SOLVERS)} (got {solver!r})")
        self.sw = swimmer
        self.library = library
        self.blend = float(blend)
        self.solver_name = solver
        e = library.entries[first]
        passive = e.passive_start if start == 'limit-cycle' else np.zeros(len(swimmer.passive_joints))
        self._gaits = {}
        self._entry_of = {}
        self._phase0 = {}
        self.current = first
        self.drive = Drive(self._gait(first), 0.0)
        self.pose = np.asarray(pose, float)
        if solver == 'simulator':
            self.sim = SwimmerSim(swimmer, pose=pose, passive=passive, tolerance=tolerance)
            self.sim.start(self.drive, 0.0)
            self.layout = self.sim.layout
        else:
            self.sim = None
            self.solver = CycleSolver(swimmer, tolerance=tolerance, reuse=reuse)
            self.layout = StateLayout.of(swimmer)
            self._y = np.r_[np.asarray(passive, float).reshape(-1), self.pose, 0.0]
            self._solutions = deque(maxlen=3)
        self.t = 0.0
        self.frame = make_frame(swimmer, library.frame)
        self.frame_pose = self._frame_pose(self._alpha_start(passive), self.pose)
        self.energy = 0.0
        self.records: list[CycleRecord] = []

    def _alpha_start(self, passive):
        ra, _ = self.drive(np.array([0.0]))
        return assemble(self.sw, np.reshape(ra, (1, -1)), np.reshape(passive, (1, -1)))[0]

    def _frame_pose(self, alpha, pose):
        """se2_compose(pose, beta(alpha)) for one pose (the same operations on numbers)."""
        b = self.frame.pose_offset(alpha)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        return np.array([pose[0] + c * b[0] - s * b[1], pose[1] + s * b[0] + c * b[1], pose[2] + b[2]])

    def _gait(self, i):
        if i not in self._gaits:
            e = self.library.entries[i]
            self._gaits[i] = gait_of(self.sw, e.drives, e.period)
            self._entry_of[id(self._gaits[i])] = i
        return self._gaits[i]

    def jumps(self, i) -> tuple:
        """(angle jump, rate jump) of the driven joints if gait i started at phase 0 now, unblended."""
        if self.sim is None and self._solutions:           # the drive at the boundary: the last node's
            a0, da0 = self._solutions[-1].ra_end, self._solutions[-1].rad_end
        else:
            a0, da0 = (np.atleast_1d(np.asarray(v)[0]) for v in self.drive(np.array([self.t])))
        if i not in self._phase0:
            self._phase0[i] = tuple(np.atleast_1d(v).ravel() for v in self._gait(i)(np.array([0.0])))
        a1, da1 = self._phase0[i]
        return float(np.max(np.abs(a1 - np.ravel(a0)))), float(np.max(np.abs(da1 - np.ravel(da0))))

    def drive_key(self, t0: float) -> tuple:
        """What the drive is over a cycle from t0, as a function of t - t0: per gait in the blend chain
        (the running one first) its entry, its phase at t0 and, while it blends, its blend's start
        (relative to t0) and length.
        """
        items = []
        d = self.drive
        while d is not None:
            T = d.gait.period
            phase = round(((t0 - d.t_start) / T) % 1.0, 12) % 1.0
            blending = d.previous is not None and d.blend_end > t0 + 1e-12
            items.append((self._entry_of[id(d.gait)], phase,
                          (round(d.blend_start - t0, 12), round(d.transition, 12)) if blending else None))
            d = d.previous if blending else None
        return tuple(items)

    def cycle(self, i: int) -> CycleRecord:
        """Swim one cycle of library entry i from the current boundary (switching if i changes)."""
        switched = i != self.current
        aj, rj = self.jumps(i) if switched else (0.0, 0.0)
        gait = self._gait(i)
        if switched:
            self.drive = Drive(gait, self.t, previous=self.drive, transition=self.blend * gait.period)
            if self.sim is not None:
                self.sim.start(self.drive, self.t)
            self.current = i
        t0, t1 = self.t, self.t + gait.period
        L = self.layout
        if self.sim is not None:
            y = self.sim.state([t1])[0]
            alpha1 = self.sim.outputs(np.array([t1]))['alpha'][0]
            self.sim.forget_before(t0 - 2 * gait.period)
        else:
            key = self.drive_key(t0)
            memo = self.solver.memo
            if key not in memo and len(memo) >= MEMO_SIZE:
                memo.pop(next(iter(memo)))
            # Newton start of a new switch: the new gait's and the old one's cycles without a blend
            before = self.records[-1].index if self.records else i
            sol = self.solver.solve(self.drive, t0, t1, self._y, key=key, hint=((i, 0.0, None),),
                                    previous_hint=((before, 0.0, None),))
            self._solutions.append(sol)
            y = sol.end_state
            alpha1 = sol.alpha_end()
            self._y = y
        pose1, energy1 = y[L.pose].copy(), float(y[L.energy])
        frame1 = self._frame_pose(alpha1, pose1)
        rec = CycleRecord(i, t0, t1, self.pose.copy(), pose1, self.frame_pose.copy(), frame1, energy1 - self.energy,
                          np.asarray(self.library.entries[i].g, float), se2_between(self.frame_pose, frame1),
                          switched, aj, rj)
        self.records.append(rec)
        self.t, self.pose, self.energy, self.frame_pose = t1, pose1, energy1, frame1
        return rec

    def samples(self, times):
        """What :meth:`outputs` gives at times within the last cycles swum, not evaluated yet: a batch of
        samples is evaluated and converted at once by :meth:`outputs_of` (the solutions are kept by the
        sample, so a batch may span more cycles than the swim keeps).
        """
        times = np.atleast_1d(np.asarray(times, float))
        if self.sim is not None:
            return self.sim.outputs(times)
        if not self._solutions:
            raise ValueError('no cycle swum yet')
        last = self._solutions[-1]
        t_min, t_max = float(times.min()), float(times.max())
        if t_min >= last.t0 and t_max <= last.t1 + 1e-9 and (times.size < 2 or np.all(times[1:] >= times[:-1])):
            return [(last, times)], None
        sols = list(self._solutions)
        if t_min < sols[0].t0 - 1e-9 or t_max > sols[-1].t1 + 1e-9:
            raise ValueError(f'outputs at [{times.min():.6g}, {times.max():.6g}] s: only the last cycles '
                             f'[{sols[0].t0:.6g}, {sols[-1].t1:.6g}] s are kept')
        which = np.searchsorted(np.array([s.t1 for s in sols]), times, side='left').clip(0, len(sols) - 1)
        order = np.argsort(times, kind='stable')
        if np.all(which == which[0]) and np.all(order == np.arange(times.size)):
            return [(sols[which[0]], times)], None
        return [(sols[k], times[order][which[order] == k]) for k in sorted(set(which.tolist()))], order

    def outputs_of(self, samples) -> dict:
        """SwimmerSim.outputs of a list of :meth:`samples`, concatenated (each sample's times in its order)."""
        if self.sim is not None:
            return {name: np.concatenate([o[name] for o in samples]) for name in samples[0]}
        parts, back = [], []
        n = 0
        for sample_parts, order in samples:
            size = sum(t.size for _, t in sample_parts)
            parts += sample_parts
            idx = np.arange(n, n + size)
            if order is not None:           # rows were evaluated in time order: put them back
                idx = idx[np.argsort(order)]
            back.append(idx)
            n += size
        y = self.solver.values_of(parts)
        t = np.concatenate([t for _, t in parts])
        idx = np.concatenate(back)
        return self.solver.outputs_of(t[idx], y[idx])

    def outputs(self, times):
        """The simulator's outputs (SwimmerSim.outputs) at times within the last cycles swum."""
        return self.outputs_of([self.samples(times)])
