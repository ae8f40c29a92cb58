"""Simulation of a passive swimmer following a periodic drive (no ROS).

The integration core of the ``swimmer_simulator`` node, usable from plain Python (the drive of
the driven joints r_a(t) is :mod:`.drive`): ``SwimmerSim``, which integrates the exact passive
joints r_p_dot = -M_pp^-1 (K r_p + M_pa r_a_dot) and the reconstruction g_dot = g xi (xi = -A(r) r_dot, base-link frame)
with an error-controlled integrator: adaptive Chebyshev collocation (Newton with the exact block
Jacobian, a posteriori error from the Chebyshev tail) or scipy's DOP853 as the reference; once
the passive joints repeat within the tolerance the converged limit cycle is replayed exactly.

State columns (:class:`StateLayout`, P passive and A driven joints): r_p (P), x, y, theta, E; in
collocation chunks followed by the rates r_p_dot (P), xi (3) and the driven joints' torques (A).
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..errors import Failure
from .gait_input import Drive
from .passive import assemble
from .reconstruction import se2_between, se2_compose



@dataclass(frozen=True)
class StateLayout:
    """Columns of the state (r_p, x, y, theta, E) and of the chunk rates for P passive, A driven joints."""

    passive_count: int
    driven_count: int

    @cached_property
    def passive(self):
        return slice(0, self.passive_count)

    @cached_property
    def pose(self):
        return slice(self.passive_count, self.passive_count + 3)

    @cached_property
    def theta(self):
        return self.passive_count + 2

    @cached_property
    def energy(self):
        return self.passive_count + 3

    @cached_property
    def width(self):
        return self.passive_count + 4

    @cached_property
    def state(self):
        return slice(0, self.width)

    @cached_property
    def passive_rate(self):
        return slice(self.width, self.width + self.passive_count)

    @cached_property
    def xi(self):
        b = self.width + self.passive_count
        return slice(b, b + 3)

    @cached_property
    def tau(self):
        b = self.width + self.passive_count + 3
        return slice(b, b + self.driven_count)

    @classmethod
    def of(cls, swimmer) -> 'StateLayout':
        return cls(len(swimmer.passive_joints), len(swimmer.driven_joints))


class IntegrationError(Failure):
    """The integrator could not advance (failure, wall-time budget exceeded or stop requested)."""


# ============================================================================================
# Integrators over chunks of time; state y = (r_p, x, y, theta, E)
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

    Collocation chunks hold node values Y (N, 2 P + 7 + A): r_p, x, y, theta, E (the state) and
    r_p_dot, xi_x, xi_y, xi_theta, tau_a (its rates, exact at the nodes), evaluated anywhere
    in the chunk by barycentric interpolation.  DOP853 chunks hold scipy's dense output (state).
    """

    __slots__ = ('t0', 'H', 't_end', 'Y', 'cheb', 'sol', 'width')

    def __init__(self, t0, H, width, Y=None, cheb=None, sol=None):
        self.t0, self.H, self.t_end = t0, H, t0 + H
        self.Y, self.cheb, self.sol, self.width = Y, cheb, sol, width

    def end_state(self):
        """State (P + 4,) at t_end (the last Lobatto node when the chunk is whole)."""
        if self.Y is not None and abs(self.t_end - (self.t0 + self.H)) <= 1e-12 * max(1.0, abs(self.t_end)):
            return self.Y[-1, :self.width].copy()
        return self.eval(self.t_end)[0, :self.width]

    def eval(self, t):
        t = np.asarray(t, float)
        if self.sol is not None:
            return np.atleast_2d(self.sol(t).T)
        return self.cheb.interp((t - self.t0) / self.H) @ self.Y


def _rates(sw, ra, rad, rp, geo):
    """r_p_dot (exact passive ODE), xi, tau_a from a LocalGeometry at r = (r_a, r_p)."""
    a, p = list(sw.driven_joints), list(sw.passive_joints)
    M = geo.M
    Mpp = M[:, p][:, :, p]
    rhs = sw.stiffness_vector * rp + np.einsum('nij,nj->ni', M[:, p][:, :, a], rad)
    rpd = -np.linalg.solve(Mpp, rhs[..., None])[..., 0]
    r_dot = assemble(sw, rad, rpd)
    xi = -np.einsum('nij,nj->ni', geo.A, r_dot)
    tau = np.einsum('nij,nj->ni', M[:, a], r_dot)
    return rpd, xi, tau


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


def drive_columns(drive, t, swimmer, layout):
    """Driven angles and rates of ``drive`` at times t, (m, A) each (ValueError: not the swimmer's driven joints)."""
    ra, rad = drive(t)
    if np.ndim(ra) == np.ndim(t):
        ra, rad = ra[..., None], rad[..., None]
    if ra.shape[-1] != layout.driven_count:
        raise ValueError(f'the drive moves {ra.shape[-1]} joint(s); swimmer {swimmer.name!r} drives '
                         f'{layout.driven_count}')
    return ra, rad


class SwimmerSim:
    """Exact passive-swimmer dynamics under a Drive, integrated chunk by chunk (no ROS)."""

    def __init__(self, swimmer, pose=(0.0, 0.0, 0.0), alpha2=0.0, tolerance=1e-9,
                 integrator='collocation', nodes=48, budget=math.inf, should_stop=None, passive=None):
        """A simulation of ``swimmer`` from ``pose`` and the passive joints at rest (or given).

        ``budget``: wall seconds one :meth:`advance` (one output batch) may take; beyond it, or
        when ``should_stop()`` turns true, the integration raises :class:`IntegrationError`.
        ``passive``: initial angles of the passive joints (in passive_joints order; default
        ``alpha2`` for each).
        """
        if integrator not in ('collocation', 'dop853'):
            raise ValueError(f"integrator must be collocation or dop853 (got {integrator!r})")
        if not swimmer.passive_joints:
            raise ValueError(f'swimmer {swimmer.name!r} has no passive joint: nothing to simulate '
                             f'(every joint follows the drive)')
        self.sw = swimmer
        self.layout = StateLayout.of(swimmer)
        self.tol = float(tolerance)
        self.integrator = integrator
        self.cheb = _Cheb(int(nodes))
        self.drive: Drive | None = None
        P = self.layout.passive_count
        rp0 = np.full(P, float(alpha2)) if passive is None else np.asarray(passive, float).reshape(-1)
        if rp0.size != P or not np.all(np.isfinite(rp0)):
            raise ValueError(f'passive: {P} finite initial angle(s) for joints '
                             f'{[j + 1 for j in swimmer.passive_joints]} (got {passive!r})')
        self.y0 = np.r_[rp0, float(pose[0]), float(pose[1]), float(pose[2]), 0.0]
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
        """Continue with another body of the same joint structure (e.g. a new stiffness)."""
        if (swimmer.driven_joints, swimmer.passive_joints) != (self.sw.driven_joints, self.sw.passive_joints):
            raise ValueError(f'swimmer {swimmer.name!r} drives joints {[j + 1 for j in swimmer.driven_joints]} '
                             f'of {swimmer.joint_count}: a different joint structure needs a new simulation')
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
        """y = (r_p, x, y, theta, E) at times t (within the solved range), (m, P + 4)."""
        t = np.atleast_1d(np.asarray(t, float))
        self.advance(float(t.max()))
        if not self.chunks or self.chunks[-1].t_end < t.max():
            self._step()
        if t.min() < self.chunks[0].t0 - 1e-12:
            raise ValueError(f'state at t = {t.min():.6g} s is no longer stored')
        order = np.argsort(t, kind='stable')
        out = np.empty((t.size, self.layout.width))
        out[order] = self._eval(t[order])[:, self.layout.state]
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
        return self._outputs(t, self._eval(t))

    def _drive_columns(self, t):
        return drive_columns(self.drive, t, self.sw, self.layout)

    def _outputs(self, t, y):
        L = self.layout
        sw = self.sw
        ra, rad = self._drive_columns(t)
        rp = y[:, L.passive]
        if y.shape[1] >= L.tau.stop:
            rpd, xi, tau_a = y[:, L.passive_rate], y[:, L.xi], y[:, L.tau]
        else:
            geo = sw.local(assemble(sw, ra, rp))
            self.stats['physics_calls'] += 1
            rpd, xi, tau_a = _rates(sw, ra, rad, rp, geo)
        tau = assemble(sw, tau_a, -sw.stiffness_vector * rp)
        return dict(t=t, alpha=assemble(sw, ra, rp), alpha_dot=assemble(sw, rad, rpd), tau=tau,
                    pose=y[:, L.pose], xi=xi, energy=y[:, L.energy])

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
        """At a cycle boundary: if the passive joints repeat within the tolerance, replay the last cycle.

        The passive joints contract onto their limit cycle; once they agree at two successive cycle
        starts within ``tolerance`` (and no blend is active), every later cycle is the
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
        L = self.layout
        if np.max(np.abs(y1[L.passive] - y0[L.passive])) > self.tol:
            return
        template = [c for c in self.chunks if c.t0 >= tb0 - 1e-9 and c.t_end <= tb1 + 1e-9 and c.Y is not None]
        if not template or abs(template[0].t0 - tb0) > 1e-9 or abs(template[-1].t_end - tb1) > 1e-9:
            return
        g0 = y0[L.pose]
        pieces = [_ReplayPiece(c.t0 - tb0, c.H, c.t_end - c.t0, se2_between(g0, c.Y[:, L.pose]),
                               c.Y[:, L.energy] - y0[L.energy], c.Y) for c in template]
        self._replay = _Replay(tb0=tb0, period=T, pieces=pieces, delta=se2_between(g0, y1[L.pose]),
                               energy_per_cycle=y1[L.energy] - y0[L.energy], pose=y1[L.pose].copy(),
                               energy=y1[L.energy])
        self.stats['replay_from'] = tb1

    def _replay_step(self):
        rp = self._replay
        piece = rp.pieces[rp.index]
        t0 = rp.tb0 + rp.cycle * rp.period + piece.offset
        L = self.layout
        Yn = piece.Y.copy()
        Yn[:, L.pose] = se2_compose(rp.pose, piece.pose)
        Yn[:, L.energy] = rp.energy + piece.energy
        chunk = _Chunk(t0, piece.H, L.width, Y=Yn, cheb=self.cheb)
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
            self._y_end = np.r_[piece.Y[-1, L.passive], rp.pose, rp.energy]
        else:
            self.t_solved = chunk.t_end
            self._y_end = chunk.end_state()

    def _guess(self, t, y0):
        """Initial passive angles at the nodes (n, P): the previous cycle shifted to y0 (P,) (exact on a
        limit cycle).
        """
        T = self.drive.gait.period
        if self.chunks and self.chunks[0].t0 <= t[0] - T and t[-1] - T <= self.t_solved and \
                t[0] - T >= self.drive.t_start:
            prev = self.state(np.append(t - T, t[0] - T))[:, self.layout.passive]
            return prev[:-1] + (y0 - prev[-1])
        return np.broadcast_to(y0, (t.size,) + np.shape(y0)).copy()

    def _chunk_collocation(self, t0, H, y0):
        """One chunk: Newton on R = R(t0) + H Q F(R) for the passive joints R (n, P).

        The exact block Jacobian: dF_p/dr_q = -M_pp^-1 (K e_q + dM_pp/dr_q F + dM_pa/dr_q r_a_dot).
        """
        cb = self.cheb
        sw = self.sw
        L = self.layout
        a, p = list(sw.driven_joints), list(sw.passive_joints)
        P, n = L.passive_count, cb.n
        K = sw.stiffness_vector
        t = t0 + H * cb.s
        ra, rad = self._drive_columns(t)
        HQ = H * cb.Q
        R = self._guess(t, y0[L.passive])
        R0 = y0[L.passive]
        eye = np.eye(n * P)
        Jinv = None
        last = np.inf
        for it in range(25):
            need_jac = Jinv is None
            geo = sw.local(assemble(sw, ra, R), derivatives=need_jac)
            self.stats['physics_calls'] += 1
            self.stats['newton'] += 1
            M = geo.M
            Mpp = M[:, p][:, :, p]
            Mpp_inv = np.linalg.inv(Mpp)
            rhs = K * R + np.einsum('nij,nj->ni', M[:, p][:, :, a], rad)
            F = -np.einsum('nij,nj->ni', Mpp_inv, rhs)
            if need_jac:
                dM = geo.dM[:, p]                               # (n, P(q), J, J): dM/dr_q, q passive
                dpp = dM[:, :, p][:, :, :, p]                   # (n, q, P, P)
                dpa = dM[:, :, p][:, :, :, a]                   # (n, q, P, A)
                src = (np.einsum('nqij,nj->niq', dpp, F) + np.einsum('nqij,nj->niq', dpa, rad)
                       + np.diag(K)[None])                      # (n, P(i), P(q))
                dF = -np.einsum('nij,njq->niq', Mpp_inv, src)   # dF_i/dR_q at each node
                # unknowns ordered joint-major: index i * n + node
                blocks = HQ[None, None, :, :] * np.moveaxis(dF, 0, -1)[:, :, None, :]   # (P, P, n, n)
                Jinv = np.linalg.inv(eye - blocks.transpose(0, 2, 1, 3).reshape(n * P, n * P))
            G = (R - R0 - HQ @ F).T.reshape(-1)
            delta = -(Jinv @ G).reshape(P, n).T
            size = float(np.max(np.abs(delta)))
            if not np.isfinite(size):
                return None, np.inf
            if size <= 1e-13 * (1.0 + float(np.max(np.abs(R)))):
                break
            if size > 0.3 * last:       # slow (simplified Newton): refresh the Jacobian next time
                Jinv = None if it < 20 else Jinv
            last = size
            R = R + delta
        else:
            return None, np.inf
        rpd, xi, tau_a = _rates(sw, ra, rad, R, geo)
        th = y0[L.theta] + HQ @ xi[:, 2]
        c, s = np.cos(th), np.sin(th)
        vx = c * xi[:, 0] - s * xi[:, 1]
        vy = s * xi[:, 0] + c * xi[:, 1]
        x0, y0_, _ = y0[L.pose]
        x = x0 + HQ @ vx
        yy = y0_ + HQ @ vy
        E = y0[L.energy] + HQ @ np.einsum('ni,ni->n', rad, tau_a)
        Y = np.concatenate([R, np.stack([x, yy, th, E], axis=-1), rpd, xi, tau_a], axis=-1)
        Ltot = sw.total_length
        tails = cb.tail(np.concatenate([R, np.stack([H * xi[:, 2], H * vx / Ltot, H * vy / Ltot], axis=-1)], axis=-1))
        err = float(np.max(tails)) / self.tol
        return _Chunk(t0, H, L.width, Y=Y, cheb=cb), err

    def _rhs(self, t, y):
        self._check_budget()
        sw, L = self.sw, self.layout
        ra, rad = self._drive_columns(np.array([t]))
        rp = y[None, L.passive]
        geo = sw.local(assemble(sw, ra, rp))
        self.stats['physics_calls'] += 1
        rpd, xi, tau_a = _rates(sw, ra, rad, rp, geo)
        xi = xi[0]
        c, s = math.cos(y[L.theta]), math.sin(y[L.theta])
        return np.r_[rpd[0], c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2], float(rad[0] @ tau_a[0])]

    def _chunk_dop853(self, t0, H, y0):
        from scipy.integrate import solve_ivp
        sol = solve_ivp(self._rhs, (t0, t0 + H), y0, method='DOP853', rtol=max(self.tol, 1e-13),
                        atol=self.tol * 1e-2, dense_output=True)
        if not sol.success:
            return None, np.inf
        return _Chunk(t0, H, self.layout.width, sol=sol.sol), 0.0
