"""Simulation of a passive swimmer following a periodic drive (no ROS).

The integration core of the ``swimmer_simulator`` node, usable from plain Python (the drive
alpha1(t) is :mod:`.drive`): ``SwimmerSim``, which integrates the exact passive joint
alpha2_dot = -(k alpha2 + M21 alpha1_dot) / M22 and the reconstruction g_dot = g xi
(xi = -A(r) r_dot, middle-link frame) with an error-controlled integrator: adaptive Chebyshev
collocation (Newton with the exact Jacobian, a posteriori error from the Chebyshev tail) or
scipy's DOP853 as the reference; once alpha2 repeats within the
tolerance the converged limit cycle is replayed exactly.
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from .drive import Drive
from .reconstruction import se2_between, se2_compose

# Columns of the state y = (alpha2, x, y, theta, E) and, in collocation chunks, of its rates
ALPHA2 = 0
POSE = slice(1, 4)            # world pose x, y, theta of the middle link
THETA = 3
ENERGY = 4                    # energy delivered through the driven joint
STATE = slice(0, 5)
ALPHA2_RATE = 5
XI = slice(6, 9)              # body velocity, middle-link frame
TAU1 = 9                      # actuator torque


class IntegrationError(RuntimeError):
    """The integrator could not advance (failure, wall-time budget exceeded or stop requested)."""


# ============================================================================================
# Integrators over chunks of time; state y = (alpha2, x, y, theta, E)
# ============================================================================================

class _Cheb:
    """Chebyshev-Lobatto nodes on [0, 1], integration matrix, barycentric interpolation."""

    def __init__(self, n: int):
        from numpy.polynomial import chebyshev as C
        j = np.arange(n)
        x = -np.cos(np.pi * j / (n - 1))
        self.n = n
        self.s = (x + 1) / 2
        V = C.chebvander(x, n - 1)
        self.Vinv = np.linalg.inv(V)
        W = np.empty((n, n))
        for k in range(n):
            e = np.zeros(n)
            e[k] = 1.0
            W[:, k] = C.chebval(x, C.chebint(e, lbnd=-1))
        self.Q = 0.5 * W @ self.Vinv          # (Q f)_j = int_0^{s_j} p(s) ds
        w = (-1.0) ** j
        w[0] *= 0.5
        w[-1] *= 0.5
        self.w = w

    def interp(self, s):
        """(m, n) matrix: values at s (m,) from node values."""
        s = np.atleast_1d(np.asarray(s, float))
        d = s[:, None] - self.s[None, :]
        hit = d == 0
        d[hit] = 1.0
        W = self.w / d
        B = W / W.sum(axis=1, keepdims=True)
        rows = hit.any(axis=1)
        if rows.any():
            B[rows] = hit[rows].astype(float)
        return B

    def tail(self, values):
        """Size of the two highest Chebyshev coefficients (per column)."""
        c = self.Vinv @ values
        return np.abs(c[-1]) + np.abs(c[-2])


class _Chunk:
    """The solution over [t0, t0 + H] (valid up to t_end).

    Collocation chunks hold node values Y (N, 10): alpha2, x, y, theta, E (the state) and
    alpha2_dot, xi_x, xi_y, xi_theta, tau1 (its rates, exact at the nodes), evaluated anywhere
    in the chunk by barycentric interpolation.  DOP853 chunks hold scipy's dense output (state).
    """

    __slots__ = ('t0', 'H', 't_end', 'Y', 'cheb', 'sol')

    def __init__(self, t0, H, Y=None, cheb=None, sol=None):
        self.t0, self.H, self.t_end = t0, H, t0 + H
        self.Y, self.cheb, self.sol = Y, cheb, sol

    def end_state(self):
        """State (5,) at t_end (the last Lobatto node when the chunk is whole)."""
        if self.Y is not None and abs(self.t_end - (self.t0 + self.H)) <= 1e-12 * max(1.0, abs(self.t_end)):
            return self.Y[-1, STATE].copy()
        return self.eval(self.t_end)[0, STATE]

    def eval(self, t):
        t = np.asarray(t, float)
        if self.sol is not None:
            return np.atleast_2d(self.sol(t).T)
        return self.cheb.interp((t - self.t0) / self.H) @ self.Y


def _rates(sw, a1, a1d, a2, geo):
    """alpha2_dot (exact passive ODE), xi, tau1 from a LocalGeometry at r = (a1, a2)."""
    M = geo.M
    a2d = -(sw.stiffness * a2 + M[..., 1, 0] * a1d) / M[..., 1, 1]
    r_dot = np.stack([a1d, a2d], axis=-1)
    xi = -np.einsum('...ij,...j->...i', geo.A, r_dot)
    tau1 = M[..., 0, 0] * a1d + M[..., 0, 1] * a2d
    return a2d, xi, tau1


@dataclass(frozen=True)
class _ReplayPiece:
    """One chunk of the converged cycle, relative to the cycle's start."""

    offset: float                # chunk start - cycle start (s)
    H: float
    span: float                  # valid length of the chunk (s)
    pose: np.ndarray             # node poses relative to the cycle-start pose
    energy: np.ndarray           # node energies minus the cycle-start energy
    Y: np.ndarray                # the chunk's node values


@dataclass
class _Replay:
    """The converged limit cycle being replayed: cycle ``cycle``, piece ``index`` is next."""

    tb0: float                   # start of the template cycle
    period: float
    pieces: list
    delta: np.ndarray            # SE(2) displacement per cycle
    energy_per_cycle: float
    pose: np.ndarray             # pose at the start of the cycle being replayed
    energy: float
    cycle: int = 1
    index: int = 0


class SwimmerSim:
    """Exact passive-swimmer dynamics under a Drive, integrated chunk by chunk (no ROS)."""

    def __init__(self, swimmer, pose=(0.0, 0.0, 0.0), alpha2=0.0, tolerance=1e-9,
                 integrator='collocation', nodes=48, budget=math.inf, should_stop=None):
        """``budget``: wall seconds one :meth:`advance` (one output batch) may take; beyond it, or
        when ``should_stop()`` turns true, the integration raises :class:`IntegrationError`.
        """
        if integrator not in ('collocation', 'dop853'):
            raise ValueError(f"integrator must be collocation or dop853 (got {integrator!r})")
        self.sw = swimmer
        self.tol = float(tolerance)
        self.integrator = integrator
        self.cheb = _Cheb(int(nodes))
        self.drive: Drive | None = None
        self.y0 = np.array([float(alpha2), float(pose[0]), float(pose[1]), float(pose[2]), 0.0])
        self.chunks: deque[_Chunk] = deque()
        self.t_solved = 0.0          # chunks cover [.., t_solved]
        self._y_end = self.y0.copy()
        self._H = None
        self.budget = float(budget)
        self.should_stop = should_stop or (lambda: False)
        self._deadline = math.inf
        self.replay_enabled = True
        self._replay: _Replay | None = None
        self.stats = {'chunks': 0, 'rejected': 0, 'newton': 0, 'physics_calls': 0}

    # ---------------------------------------------------------------- control
    def start(self, drive: Drive, t: float):
        """Run ``drive`` from time t (the state at t stays continuous)."""
        if self.chunks:
            y = self.state(t)[0]
            self._truncate(t, y)
        else:
            self.t_solved = float(t)
            self._y_end = self.y0.copy()
        self.drive = drive
        self._H = None
        self._replay = None

    def set_swimmer(self, swimmer, t: float):
        if self.chunks:
            self._truncate(t, self.state(t)[0])
        self.sw = swimmer
        self._H = None
        self._replay = None

    def _truncate(self, t, y):
        self._replay = None
        while self.chunks and self.chunks[-1].t0 >= t:
            self.chunks.pop()
        if self.chunks:
            self.chunks[-1].t_end = t
        self.t_solved = float(t)
        self._y_end = np.array(y, float)

    def forget_before(self, t):
        while len(self.chunks) > 1 and self.chunks[0].t_end < t:
            self.chunks.popleft()

    # ---------------------------------------------------------------- evaluation
    def state(self, t):
        """y = (alpha2, x, y, theta, E) at times t (within the solved range), (m, 5)."""
        t = np.atleast_1d(np.asarray(t, float))
        self.advance(float(t.max()))
        if not self.chunks or self.chunks[-1].t_end < t.max():
            self._step()
        if t.min() < self.chunks[0].t0 - 1e-12:
            raise ValueError(f'state at t = {t.min():.6g} s is no longer stored')
        order = np.argsort(t, kind='stable')
        out = np.empty((t.size, 5))
        out[order] = self._eval(t[order])[:, STATE]
        return out

    def _eval(self, t):
        """Chunk values at sorted times t."""
        ends = np.array([c.t_end for c in self.chunks])
        idx = np.minimum(np.searchsorted(ends, t, side='left'), len(self.chunks) - 1)
        cuts = np.r_[0, np.flatnonzero(np.diff(idx)) + 1, t.size]
        parts = [self.chunks[idx[a]].eval(t[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
        width = min(p.shape[1] for p in parts)
        return np.concatenate([p[:, :width] for p in parts]) if len(parts) > 1 else parts[0]

    def outputs(self, t) -> dict:
        """Everything published at times t: shape, rates, world pose, body twist, torques."""
        t = np.atleast_1d(np.asarray(t, float))
        self.advance(float(t[-1]))
        if not self.chunks or self.chunks[-1].t_end < t[-1]:
            self._step()
        if t[0] < self.chunks[0].t0 - 1e-12:
            raise ValueError(f'state at t = {t[0]:.6g} s is no longer stored')
        y = self._eval(t)
        a1, a1d = self.drive(t)
        a2 = y[:, ALPHA2]
        if y.shape[1] > TAU1:                       # collocation: rates interpolated from the nodes
            a2d, xi, tau1 = y[:, ALPHA2_RATE], y[:, XI], y[:, TAU1]
        else:                                       # dop853: rates from the physics at the state
            geo = self.sw.local(np.stack([a1, a2], axis=-1))
            self.stats['physics_calls'] += 1
            a2d, xi, tau1 = _rates(self.sw, a1, a1d, a2, geo)
        return dict(t=t, alpha=np.stack([a1, a2], -1), alpha_dot=np.stack([a1d, a2d], -1),
                    tau=np.stack([tau1, -self.sw.stiffness * a2], -1), pose=y[:, POSE], xi=xi,
                    energy=y[:, ENERGY])

    # ---------------------------------------------------------------- integration
    def advance(self, t_target: float):
        if self.drive is None:
            raise RuntimeError('no drive')
        self._deadline = time.monotonic() + self.budget
        while self.t_solved < t_target - 1e-12:
            self._step()

    def _check_budget(self):
        if self.should_stop():
            raise IntegrationError('stopped')
        if time.monotonic() > self._deadline:
            raise IntegrationError(f'integration exceeded its wall-time budget of {self.budget:g} s '
                                   f'near t = {self.t_solved:.6g} s')

    def _next_H(self):
        T = self.drive.gait.period
        if self._H is None:
            self._H = min(0.25 * T, 1.0)
        H = self._H
        for b in self.drive.breakpoints() + [self._next_boundary()]:
            if self.t_solved < b - 1e-12:
                H = min(H, b - self.t_solved)
        return H

    def _next_boundary(self) -> float:
        """The next cycle boundary t_start + n T after t_solved (chunks end there)."""
        d = self.drive
        T = d.gait.period
        n = math.floor((self.t_solved - d.t_start) / T + 1e-9) + 1
        return d.t_start + n * T

    def _step(self):
        self._check_budget()
        if self._replay is not None:
            self._replay_step()
            return
        H = self._next_H()
        clipped = H < 0.999 * self._H
        for _ in range(60):
            if self.integrator == 'dop853':
                chunk, err = self._chunk_dop853(self.t_solved, H, self._y_end)
            else:
                chunk, err = self._chunk_collocation(self.t_solved, H, self._y_end)
            if chunk is not None and err <= 1.0:
                break
            self._check_budget()
            self.stats['rejected'] += 1
            H *= 0.5 if (chunk is None or not np.isfinite(err)) else max(0.2, 0.8 * err ** (-1.0 / 12))
            clipped = False
        else:
            raise IntegrationError(f'integration failed near t = {self.t_solved:.6g} s')
        self._check_budget()
        self.stats['chunks'] += 1
        self.chunks.append(chunk)
        self.t_solved = chunk.t_end
        self._y_end = chunk.end_state()
        grow = 1.3 if err < 1e-12 else min(1.3, max(0.5, (0.05 / err) ** (1.0 / 16)))
        if not clipped:     # (a chunk clipped at a breakpoint says nothing about the step size)
            self._H = min(chunk.H * grow, 2.0 * self.drive.gait.period)
        self._check_periodic()

    # ---------------------------------------------------------------- limit-cycle replay
    def _check_periodic(self):
        """At a cycle boundary: if alpha2 repeats within the tolerance, replay the last cycle.

        The passive joint contracts onto its limit cycle; once alpha2 at two successive cycle
        starts agrees within ``tolerance`` (and no blend is active), every later cycle is the
        same motion in shape space, and the body moves by the same SE(2) displacement per
        cycle.  The converged cycle is then replayed exactly (its chunks shifted by k T and its
        poses composed with the accumulated displacement) instead of being integrated again.
        """
        d = self.drive
        if self.integrator != 'collocation' or not self.replay_enabled:
            return
        T = d.gait.period
        n = (self.t_solved - d.t_start) / T
        if abs(n - round(n)) > 1e-9 or round(n) < 1:
            return
        tb1 = self.t_solved
        tb0 = tb1 - T
        if tb0 < d.blend_end - 1e-12 or not self.chunks or self.chunks[0].t0 > tb0 + 1e-9:
            return
        y1 = self._y_end
        y0 = self.state([tb0])[0]
        if abs(y1[ALPHA2] - y0[ALPHA2]) > self.tol:
            return
        template = [c for c in self.chunks if c.t0 >= tb0 - 1e-9 and c.t_end <= tb1 + 1e-9 and c.Y is not None]
        if not template or abs(template[0].t0 - tb0) > 1e-9 or abs(template[-1].t_end - tb1) > 1e-9:
            return
        g0 = y0[POSE]
        pieces = [_ReplayPiece(c.t0 - tb0, c.H, c.t_end - c.t0, se2_between(g0, c.Y[:, POSE]),
                               c.Y[:, ENERGY] - y0[ENERGY], c.Y) for c in template]
        self._replay = _Replay(tb0=tb0, period=T, pieces=pieces, delta=se2_between(g0, y1[POSE]),
                               energy_per_cycle=y1[ENERGY] - y0[ENERGY], pose=y1[POSE].copy(), energy=y1[ENERGY])
        self.stats['replay_from'] = tb1

    def _replay_step(self):
        rp = self._replay
        piece = rp.pieces[rp.index]
        t0 = rp.tb0 + rp.cycle * rp.period + piece.offset
        Yn = piece.Y.copy()
        Yn[:, POSE] = se2_compose(rp.pose, piece.pose)
        Yn[:, ENERGY] = rp.energy + piece.energy
        chunk = _Chunk(t0, piece.H, Y=Yn, cheb=self.cheb)
        chunk.t_end = t0 + piece.span
        self.chunks.append(chunk)
        self.stats['replayed'] = self.stats.get('replayed', 0) + 1
        rp.index += 1
        if rp.index == len(rp.pieces):
            rp.index = 0
            rp.cycle += 1
            rp.pose = se2_compose(rp.pose, rp.delta)
            rp.energy = rp.energy + rp.energy_per_cycle
            self.t_solved = rp.tb0 + rp.cycle * rp.period
            self._y_end = np.r_[piece.Y[-1, ALPHA2], rp.pose, rp.energy]
        else:
            self.t_solved = chunk.t_end
            self._y_end = chunk.end_state()

    def _guess(self, t, y0):
        """Initial alpha2 at the nodes: the previous cycle shifted to y0 (exact on a limit cycle)."""
        T = self.drive.gait.period
        if self.chunks and self.chunks[0].t0 <= t[0] - T and t[-1] - T <= self.t_solved and \
                t[0] - T >= self.drive.t_start:
            prev = self.state(np.append(t - T, t[0] - T))[:, ALPHA2]
            return prev[:-1] + (y0 - prev[-1])
        return np.full(t.size, y0)

    def _chunk_collocation(self, t0, H, y0):
        """One chunk: Newton on the collocation equations a2 = a2(t0) + H Q f(a2)."""
        cb = self.cheb
        sw = self.sw
        k = sw.stiffness
        t = t0 + H * cb.s
        a1, a1d = self.drive(t)
        HQ = H * cb.Q
        a2 = self._guess(t, y0[ALPHA2])
        eye = np.eye(cb.n)
        J = None
        last = np.inf
        for it in range(25):
            need_jac = J is None
            geo = sw.local(np.stack([a1, a2], axis=-1), derivatives=need_jac)
            self.stats['physics_calls'] += 1
            self.stats['newton'] += 1
            M21, M22 = geo.M[:, 1, 0], geo.M[:, 1, 1]
            f = -(k * a2 + M21 * a1d) / M22
            if need_jac:
                df = -(k + geo.dM[:, 1, 1, 0] * a1d) / M22 - f * geo.dM[:, 1, 1, 1] / M22
                J = np.linalg.inv(eye - HQ * df[None, :])
            G = a2 - y0[ALPHA2] - HQ @ f
            delta = -J @ G
            size = float(np.max(np.abs(delta)))
            if not np.isfinite(size):
                return None, np.inf
            if size <= 1e-13 * (1.0 + float(np.max(np.abs(a2)))):
                break
            if size > 0.3 * last:       # slow (simplified Newton): refresh the Jacobian next time
                J = None if it < 20 else J
            last = size
            a2 = a2 + delta
        else:
            return None, np.inf
        a2d, xi, tau1 = _rates(sw, a1, a1d, a2, geo)
        th = y0[THETA] + HQ @ xi[:, 2]
        c, s = np.cos(th), np.sin(th)
        vx = c * xi[:, 0] - s * xi[:, 1]
        vy = s * xi[:, 0] + c * xi[:, 1]
        x0, y0_, _ = y0[POSE]
        x = x0 + HQ @ vx
        yy = y0_ + HQ @ vy
        p1 = a1d * tau1
        E = y0[ENERGY] + HQ @ p1
        Y = np.stack([a2, x, yy, th, E, a2d, xi[:, 0], xi[:, 1], xi[:, 2], tau1], axis=-1)
        L = sw.total_length
        tails = cb.tail(np.stack([a2, H * xi[:, 2], H * vx / L, H * vy / L], axis=-1))
        err = float(np.max(tails)) / self.tol
        return _Chunk(t0, H, Y=Y, cheb=cb), err

    def _rhs(self, t, y):
        self._check_budget()
        a1, a1d = self.drive(t)
        a1, a1d = float(a1), float(a1d)
        a2d = float(self.sw.passive_alpha2_rate(a1, a1d, y[ALPHA2]))
        geo = self.sw.local(np.array([a1, y[ALPHA2]]))
        self.stats['physics_calls'] += 2
        xi = -geo.A @ np.array([a1d, a2d])
        tau1 = geo.M[0, 0] * a1d + geo.M[0, 1] * a2d
        c, s = math.cos(y[THETA]), math.sin(y[THETA])
        return [a2d, c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2], a1d * tau1]

    def _chunk_dop853(self, t0, H, y0):
        from scipy.integrate import solve_ivp
        sol = solve_ivp(self._rhs, (t0, t0 + H), y0, method='DOP853', rtol=max(self.tol, 1e-13),
                        atol=self.tol * 1e-2, dense_output=True)
        if not sol.success:
            return None, np.inf
        return _Chunk(t0, H, sol=sol.sol), 0.0
