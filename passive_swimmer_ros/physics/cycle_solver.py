"""One interval of the passive swimmer's motion (typically one gait cycle) as ONE Newton solve.

Under a known drive r_a(t) (a :class:`~.gait_input.Drive`) the passive joints obey
M_pp(r) r_p' + M_pa(r) r_a' + K r_p = 0: over an interval [t0, t1] with the state at t0 given,
an initial-value problem.  :class:`CycleSolver` cuts the interval at the drive's breakpoints (the
start and end of a blend: the C2 smoothstep joins there, so the drive is not analytic across
them) and into pieces no longer than ``piece`` x the gait's period; on each piece the passive
angles are the polynomial through ``nodes`` Chebyshev-Lobatto nodes in the integral form
R = R(piece start) + H Q F(R) (the collocation of physics.simulation.SwimmerSim's chunks), the
pieces chained by continuity, and the whole system -- every node of every piece -- is solved by
one damped Newton iteration, each step evaluating A and M at all nodes at once (the swimmer's
local geometry is vectorised over shapes).  The Jacobian is exact (dF/dr_p from dM/dr_p) and
block lower-triangular (a piece starts at the last node of the one before), solved piece by
piece (:class:`_Linear`: with one passive joint by an integrating factor, no matrix inverted).
The pose and energy then follow by the spectral quadrature of the reconstruction that
SwimmerSim's chunks use, in the frame of the start pose (so a solution is the same motion from
any start pose: the world pose is composed onto it where it is read).

Error control as SwimmerSim's: on every piece the two highest Chebyshev coefficients of r_p, of
the pose rates (H omega, H v / body length, v in the start frame) and of the driven angles must be
below ``tolerance``; a piece above it is halved and the interval solved again (and pieces of that
gait are kept that short from then on).  Newton stops when every residual of the collocation
equations is below 1e-2 x ``tolerance`` (rad).  Between the nodes every column (the driven angles
too) is the pieces' polynomial interpolant: :meth:`CycleSolution.values`, and
:meth:`CycleSolver.values_of` for many solutions and times at once (the rows of a bag).

Repeated intervals (``key``): a caller that swims the same drive again over an interval of the
same length (the same library gait for a cycle, or the same switch between two gaits at a cycle
boundary) passes the same key.  The last solution with that key, its sensitivity to the start
state dR/dR0 and its Jacobian are kept: the next solve starts from R + dR/dR0 (R0 - R0_last) (with
one passive joint plus the second-order term from the visit before), and if the start state
equals the stored one within ``reuse`` (default 1e-10 rad) the interval IS the stored one (the
same drive from the same state: the same motion, to that tolerance times the sensitivity dR/dR0,
at most about 1) and it is not solved again.  Without a stored solution Newton starts from the
``hint``'s (the same gait without a blend) or the last interval's, blended over the drive's blend
from ``previous_hint``'s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import Failure
from .gait_input import _smoothstep
from .passive import assemble
from .simulation import StateLayout, _Cheb, drive_columns
from .swimmer import _local_soa

DEFAULT_NODES = 32
DEFAULT_PIECE = 0.2          # longest piece, in periods of the running gait
DEFAULT_REUSE = 1e-10        # rad: a repeated interval from the same start state (within this) is re-used
MAX_ITERATIONS = 40
MAX_PIECES = 64
FAR = 1e-2                   # rad: Newton residuals above this take a fresh Jacobian every step
SLOW = 1e-2                  # a step with the kept Jacobian that shrinks the residual less than this refreshes it
JACOBIAN_REUSE = 1e-3        # rad: a repeated interval from within this of the stored start keeps its Jacobian


@lru_cache(maxsize=8)
def _cheb(n: int) -> _Cheb:
    """The Chebyshev-Lobatto tables of n nodes (built once per process)."""
    return _Cheb(n)


class CycleSolveError(Failure):
    """The interval could not be solved (Newton failed, or the error stayed above the tolerance, on
    pieces as short as MAX_PIECES allows).
    """


@dataclass
class _Memo:
    """The last solution with one key (every array over the pieces' nodes)."""

    cuts: np.ndarray             # (m + 1,) piece boundaries relative to t0
    R0: np.ndarray               # (P,) passive start state
    R: np.ndarray                # (m, n, P) passive angles
    S: np.ndarray                # (m, n, P, P) dR / dR0
    jac: '_Linear'               # the Newton matrix of every piece
    Y: np.ndarray                # (m, n, W) node values, pose in the start frame, energy from 0
    ra: np.ndarray               # (m n, A) driven angles
    rad: np.ndarray              # (m n, A) their rates
    before: '_Memo | None' = None    # the solution with the same key before this one


class CycleSolution:
    """The motion over [t0, t1] from the state ``y0``: pieces starting at ``starts`` of lengths ``H``.

    Node values ``Yrel`` (m, n, 2 P + 7 + 3 A): SwimmerSim's chunk columns
    (:class:`~.simulation.StateLayout`: r_p, x, y, theta, E, then r_p_dot, xi, tau_a, the rates
    exact at the nodes) followed by the driven angles and rates, the pose in the frame of the start
    pose and the energy from 0; :meth:`values` gives them in the world at any time of the interval
    (the pieces' polynomials: the driven angles too, to within their Chebyshev tail, part of the
    error control).  ``ra_end``, ``rad_end``: the driven angles and rates at t1.
    """

    def __init__(self, solver, drive, t0, t1, cuts, y0, Yrel, ra_end, rad_end, reused, calls):
        self.solver, self.drive = solver, drive
        self.t0, self.t1 = float(t0), float(t1)
        self.starts, self.H = t0 + cuts[:-1], np.diff(cuts)
        self.y0, self.Yrel = y0, Yrel
        self.ra_end, self.rad_end = ra_end, rad_end
        self.reused, self.calls = reused, calls

    @property
    def end_state(self) -> np.ndarray:
        """(r_p, x, y, theta, E) at t1."""
        L = self.solver.layout
        y = self.Yrel[-1, -1, :L.width].copy()
        x0, y0, th0 = self.y0[L.pose]
        c, s = math.cos(th0), math.sin(th0)
        px, py = y[L.pose.start], y[L.pose.start + 1]
        y[L.pose] = x0 + c * px - s * py, y0 + s * px + c * py, th0 + y[L.theta]
        y[L.energy] += self.y0[L.energy]
        return y

    def values(self, t) -> np.ndarray:
        """Node-value columns interpolated at times t within [t0, t1], (len(t), W), the pose in the world."""
        t = np.atleast_1d(np.asarray(t, float))
        if t.size < 2 or np.all(t[1:] >= t[:-1]):
            return self.solver.values_of([(self, t)])
        order = np.argsort(t, kind='stable')
        out = np.empty((t.size, self.Yrel.shape[2]))
        out[order] = self.solver.values_of([(self, t[order])])
        return out

    def state(self, t) -> np.ndarray:
        return self.values(t)[:, :self.solver.layout.width]

    def outputs(self, t) -> dict:
        """SwimmerSim.outputs at times t within [t0, t1]: shape, rates, world pose, body twist, torques."""
        t = np.atleast_1d(np.asarray(t, float))
        return self.solver.outputs_of(t, self.values(t))

    def alpha_end(self) -> np.ndarray:
        """Every joint's angle at t1."""
        return assemble(self.solver.sw, self.ra_end[None], self.Yrel[-1, -1:, self.solver.layout.passive])[0]


class CycleSolver:
    """Solves intervals of a swimmer's motion under a Drive (see the module docstring)."""

    def __init__(self, swimmer, tolerance=1e-9, nodes=DEFAULT_NODES, piece=DEFAULT_PIECE, reuse=DEFAULT_REUSE):
        if not swimmer.passive_joints:
            raise ValueError(f'swimmer {swimmer.name!r} has no passive joint: nothing to solve')
        if not tolerance > 0 or not 0 < piece <= 4 or not reuse >= 0 or int(nodes) < 8:
            raise ValueError(f'tolerance > 0, piece in (0, 4] periods, reuse >= 0, nodes >= 8 '
                             f'(got {tolerance}, {piece}, {reuse}, {nodes})')
        self.sw = swimmer
        self.layout = StateLayout.of(swimmer)
        self.tol = float(tolerance)
        self.newton_tol = 1e-2 * self.tol
        self.cheb = _cheb(int(nodes))
        self.piece = float(piece)
        self.reuse = float(reuse)
        self.memo: dict = {}
        self._last = None
        self._longest = {}           # id(gait) -> the longest piece that met the tolerance after a refinement
        self._gaits = {}             # id(gait) -> gait (keeps the ids of _longest valid)
        self._a, self._p = list(swimmer.driven_joints), list(swimmer.passive_joints)
        self._K = swimmer.stiffness_vector
        self._wrt = tuple(self._p)
        self.stats = {'solves': 0, 'reused': 0, 'physics_calls': 0, 'jacobians': 0, 'refined': 0}

    def values_of(self, parts):
        """The world values of several solutions at once: ``parts`` [(CycleSolution, sorted times)], their
        rows concatenated in that order, (sum of len(times), W); what CycleSolution.values gives, with
        the interpolation weights and the frame change computed once for every row.
        """
        L = self.layout
        s_all, seg = [], []          # per part: where its rows start, their pieces, the first row of each piece
        row = 0
        for sol, t in parts:
            t = np.asarray(t, float)
            ends = sol.starts + sol.H
            k = np.minimum(np.searchsorted(ends, t, side='left'), len(sol.H) - 1)
            s_all.append((t - sol.starts[k]) / sol.H[k])
            seg.append((sol, row, t.size, np.searchsorted(k, np.arange(len(sol.H) + 1), side='left').tolist()))
            row += t.size
        B = self.cheb.interp(np.concatenate(s_all)) if row else np.zeros((0, self.cheb.n))
        out = np.empty((row, parts[0][0].Yrel.shape[2]))
        start = np.empty((row, 4))                                   # x0, y0, theta0, E0 of each row's solution
        for sol, r0, size, first in seg:
            for piece in range(len(first) - 1):
                a, b = r0 + first[piece], r0 + first[piece + 1]
                if b > a:
                    out[a:b] = B[a:b] @ sol.Yrel[piece]
            start[r0:r0 + size, :3] = sol.y0[L.pose]
            start[r0:r0 + size, 3] = sol.y0[L.energy]
        c, sn = np.cos(start[:, 2]), np.sin(start[:, 2])
        px, py = out[:, L.pose.start].copy(), out[:, L.pose.start + 1].copy()
        out[:, L.pose.start] = start[:, 0] + c * px - sn * py
        out[:, L.pose.start + 1] = start[:, 1] + sn * px + c * py
        out[:, L.theta] += start[:, 2]
        out[:, L.energy] += start[:, 3]
        return out

    def outputs_of(self, t, y) -> dict:
        """SwimmerSim.outputs from rows y of a solution's columns (CycleSolution.values) at times t."""
        sw, L = self.sw, self.layout
        A = L.driven_count
        rp = y[:, L.passive]
        tau = assemble(sw, y[:, L.tau], -self._K * rp)
        ra, rad = y[:, L.tau.stop:L.tau.stop + A], y[:, L.tau.stop + A:L.tau.stop + 2 * A]
        return dict(t=t, alpha=assemble(sw, ra, rp), alpha_dot=assemble(sw, rad, y[:, L.passive_rate]), tau=tau,
                    pose=y[:, L.pose], xi=y[:, L.xi], energy=y[:, L.energy])

    # ------------------------------------------------------------------ the interval
    def _cuts(self, drive, t0, t1) -> np.ndarray:
        """Piece boundaries relative to t0: the drive's breakpoints within, then pieces <= piece x period."""
        marks = set()
        d = drive
        while d is not None and d.previous is not None:
            for b in (d.blend_start, d.blend_end):
                if t0 + 1e-9 < b < t1 - 1e-9:
                    marks.add(b - t0)
            if d.blend_end <= t0:
                break
            d = d.previous
        edges = [0.0] + sorted(marks) + [t1 - t0]
        longest = self._longest.get(id(drive.gait), self.piece * drive.gait.period)
        out = [0.0]
        for a, b in zip(edges[:-1], edges[1:]):
            k = max(1, math.ceil((b - a) / longest - 1e-9))
            out += list(a + (b - a) * np.arange(1, k + 1) / k)
        return np.array(out)

    def _nodes(self, t0, cuts):
        H = np.diff(cuts)
        return (t0 + cuts[:-1, None] + H[:, None] * self.cheb.s[None, :]).reshape(-1)

    def solve(self, drive, t0: float, t1: float, y0, key=None, hint=None, previous_hint=None) -> CycleSolution:
        """The motion over [t0, t1] under ``drive`` from the state y0 = (r_p, x, y, theta, E) at t0.

        ``key``: any hashable naming the drive over the interval as a function of t - t0 (see the
        module docstring); None: nothing is kept or re-used.  ``hint``: the key of a stored solution
        that resembles this one (the same gait without the blend, say), the Newton start when ``key``
        has none (by default the last interval solved); ``previous_hint``: likewise for the gait the
        drive blends from (its motion continued over the blend).
        """
        L = self.layout
        y0 = np.array(y0, float)
        R0 = y0[L.passive]
        memo = self.memo.get(key) if key is not None else None
        if memo is not None and abs(memo.cuts[-1] - (t1 - t0)) > 1e-9 * max(1.0, t1 - t0):
            memo = None
        self.stats['solves'] += 1
        if memo is not None and float(np.max(np.abs(R0 - memo.R0))) <= self.reuse:
            self.stats['reused'] += 1
            return CycleSolution(self, drive, t0, t1, memo.cuts, y0, memo.Y, memo.ra[-1], memo.rad[-1], True, 0)
        jac = None
        if memo is not None:
            cuts = memo.cuts
            dR0 = R0 - memo.R0
            guess = memo.R + (memo.S[..., 0] * dR0[0] if len(R0) == 1 else np.einsum('mnij,j->mni', memo.S, dR0))
            before = memo.before
            if before is not None and len(R0) == 1:
                # one passive joint: the curvature in R0 from the visit before (a secant), second order
                h = float(before.R0[0] - memo.R0[0])
                if abs(h) > 1e-12:
                    guess = guess + (before.R - memo.R - memo.S[..., 0] * h) * (float(dR0[0]) / h) ** 2
            if float(np.max(np.abs(dR0))) <= JACOBIAN_REUSE:
                jac = memo.jac
            ra, rad = memo.ra, memo.rad
        else:
            cuts = self._cuts(drive, t0, t1)
            nodes = self._nodes(t0, cuts)
            guess = self._blended_guess(drive, t0, nodes, cuts, R0, hint, previous_hint)
            ra, rad = drive_columns(drive, nodes, self.sw, self.layout)
        calls = 0
        while True:
            H = np.diff(cuts)
            HQ = H[:, None, None] * self.cheb.Q[None]                  # (m, n, n): the pieces' integration
            got = self._newton(HQ, R0, guess, jac, ra, rad)
            if got is not None:
                R, S, jac, F, geo, c = got
                calls += c
                Y, tails = self._reconstruct(H, HQ, R, F, geo, ra, rad)
                bad = tails > self.tol
                if not bad.any():
                    break
                guess = (cuts, R, S)
            else:
                bad = np.ones(len(cuts) - 1, bool)
                guess = None
            if len(cuts) - 1 >= MAX_PIECES:
                raise CycleSolveError(f'the passive dynamics could not be solved within the tolerance {self.tol:g} '
                                      f'over [{t0:.6g}, {t1:.6g}] s with {len(cuts) - 1} pieces')
            new = np.sort(np.r_[cuts, 0.5 * (cuts[:-1] + cuts[1:])[bad]])
            g = drive.gait
            self._gaits[id(g)] = g
            self._longest[id(g)] = min(self._longest.get(id(g), math.inf),
                                       0.5 * float(np.min(np.diff(cuts)[bad])) * (1 + 1e-9))
            guess = None if guess is None else self._guess_from(*guess, np.zeros_like(R0), new, True)
            cuts, jac = new, None
            ra, rad = drive_columns(drive, self._nodes(t0, cuts), self.sw, self.layout)
            self.stats['refined'] += 1
        self._last = _Memo(cuts, R0.copy(), R, S, jac, Y, ra, rad)
        if key is not None:
            if memo is not None and np.array_equal(memo.cuts, cuts):
                memo.before = None
                self._last.before = memo
            self.memo[key] = self._last
        return CycleSolution(self, drive, t0, t1, cuts, y0, Y, ra[-1], rad[-1], False, calls)

    def _blended_guess(self, drive, t0, nodes, cuts, R0, hint, previous_hint):
        """Newton start of an interval without a stored solution: the stored solution ``hint`` (or the last
        interval solved) at the same fraction of the interval; while the drive blends from the previous
        gait, blended with the same smoothstep from ``previous_hint``'s (or the last interval's) motion
        continued in time.
        """
        donor = self.memo.get(hint) if hint is not None else None
        donor = donor if donor is not None else self._last
        if donor is None:
            return None
        guess = self._guess_from(donor.cuts, donor.R, donor.S, R0 - donor.R0, cuts, True)
        if drive.previous is None or drive.blend_end <= t0 or previous_hint is None:
            return guess
        before = self.memo.get(previous_hint)
        before = before if before is not None else self._last
        if before is None or before is donor:
            return guess
        old = self._guess_from(before.cuts, before.R, before.S, R0 - before.R0, cuts, False)
        w = _smoothstep((nodes - drive.blend_start) / drive.transition)[0].reshape(old.shape[:2] + (1,))
        return old + w * (guess - old)

    def _guess_from(self, cuts_d, R_d, S_d, dR0, cuts, phase):
        """Newton start on the pieces ``cuts``: a stored solution (pieces ``cuts_d``, angles R_d, dR/dR0
        S_d) moved to the start state by S_d dR0, at the same fraction of the interval (``phase``) or at
        the same time from its start (continued periodically beyond its end).
        """
        cb = self.cheb
        Rd = R_d + (S_d[..., 0] * dR0[0] if len(dR0) == 1 else np.einsum('mnij,j->mni', S_d, dR0))
        scale = cuts_d[-1] / cuts[-1] if phase else 1.0
        if len(cuts) == len(cuts_d) and float(np.abs(cuts * scale - cuts_d).max()) <= 1e-12:
            return Rd
        H = np.diff(cuts)
        tau = ((cuts[:-1, None] + H[:, None] * cb.s[None, :]) * scale).reshape(-1)
        if not phase:
            tau = np.where(tau > cuts_d[-1], np.mod(tau, cuts_d[-1]), tau)
        k = np.minimum(np.searchsorted(cuts_d[1:], tau, side='left'), len(cuts_d) - 2)
        B = cb.interp((tau - cuts_d[k]) / np.diff(cuts_d)[k])
        out = np.empty((tau.size, R_d.shape[2]))
        for piece in sorted(set(k.tolist())):
            sel = k == piece
            out[sel] = B[sel] @ Rd[piece]
        return out.reshape(len(H), cb.n, -1)

    # ------------------------------------------------------------------ Newton over every node
    def _physics(self, shapes, R, rad, need):
        """F = r_p_dot = -M_pp^-1 (K r_p + M_pa r_a_dot) at every node (N, P), dF_i/dr_q (N, P, P) when
        ``need`` (else None), and (A, M) for the reconstruction: (3, J, N), (J, J, N), points last.

        The swimmer's local geometry straight from its points-last arrays (physics.swimmer, the
        vectorised evaluation behind Swimmer.local, without the copies to points-first), derivatives
        with respect to the passive joints only.
        """
        sw, a, p = self.sw, self._a, self._p
        self.stats['physics_calls'] += 1
        A, M, _, _, dM = _local_soa(sw.kind, sw.link_lengths, sw.drag_coefficient, sw.drag_ratio, shapes, need,
                                    self._wrt)
        if len(p) == 1:
            q, K = p[0], self._K[0]
            radT = rad.T
            inv = 1.0 / M[q, q]
            F = -inv * (K * R[:, 0] + (M[q, a] * radT).sum(axis=0))
            dF = None
            if need:
                dF = (-inv * (dM[0, q, q] * F + (dM[0, q, a] * radT).sum(axis=0) + K))[:, None, None]
            return F[:, None], dF, (A, M)
        Mpp = np.moveaxis(M[np.ix_(p, p)], -1, 0)                         # (N, P, P)
        inv = np.linalg.inv(Mpp)
        rhs = self._K * R + np.einsum('ijn,nj->ni', M[np.ix_(p, a)], rad)
        F = -np.einsum('nij,nj->ni', inv, rhs)
        dF = None
        if need:                                                          # dM (P(q), J, J, N)
            src = (np.einsum('qijn,nj->niq', dM[:, p][:, :, p], F) + np.einsum('qijn,nj->niq', dM[:, p][:, :, a], rad)
                   + np.diag(self._K)[None])
            dF = -np.einsum('nij,njq->niq', inv, src)
        return F, dF, (A, M)

    def _newton(self, HQ, R0, guess, jac, ra, rad):
        """(R (m, n, P), dR/dR0, the Newton matrix (a _Linear), F and (A, M) at R, calls), or None if
        Newton fails, on the pieces of integration matrices HQ (m, n, n).  ``guess``: the start (None:
        R0 at every node); ``jac``: the Newton matrix to start with (None: computed at the start).
        """
        sw = self.sw
        m, n, _ = HQ.shape
        P = len(self._p)
        R = np.broadcast_to(R0, (m, n, P)).copy() if guess is None else guess
        res_prev, step, R_prev, lam = math.inf, None, None, 1.0
        calls = 0
        shapes = assemble(sw, ra, np.zeros((m * n, P)))
        for _ in range(MAX_ITERATIONS):
            need = jac is None or FAR < res_prev < math.inf
            flat = R.reshape(m * n, P)
            shapes[:, self._p] = flat
            F, dF, geo = self._physics(shapes, flat, rad, need)
            calls += 1
            G = R - HQ @ F.reshape(m, n, P)
            G[0] -= R0
            G[1:] -= R[:-1, -1:]
            res = float(np.abs(G).max())
            if not math.isfinite(res):
                return None
            if res > res_prev and res > self.newton_tol:     # the step made it worse: damp it, fresh Jacobian
                if lam < 1.0 / 64:
                    return None
                lam *= 0.5
                R = R_prev + lam * step
                jac = None
                continue
            if need:
                self.stats['jacobians'] += 1
                jac = _Linear(HQ, dF.reshape(m, n, P, P))
            if res <= self.newton_tol:
                break
            # a kept Jacobian that contracts slowly (more than two more steps to go) is refreshed
            slow = not need and res_prev < math.inf and (
                res > SLOW * res_prev or math.log(self.newton_tol / res) < 2 * math.log(res / res_prev))
            # forward substitution over the pieces: step_k = -J_k^-1 G_k + V_k step_{k-1}(last node)
            step = _chain(jac.solve(-G), jac.V)
            R_prev, res_prev, lam = R, res, 1.0
            R = R + step
            if slow:
                jac = None
        else:
            return None
        return R, _sensitivity(jac.V), jac, F, geo, calls

    def _reconstruct(self, H, HQ, R, F, geo, ra, rad):
        """Node values (m, n, W) in the start frame and each piece's error estimate (the Chebyshev tail of
        r_p, of the pose rates and of the driven angles), from the converged passive angles R, their
        rates F and (A, M) there, and the drive (ra, rad).
        """
        sw, cb, L = self.sw, self.cheb, self.layout
        m, n, P = R.shape
        nA = L.driven_count
        A, M = geo                                                       # (3, J, N), (J, J, N)
        rdT = assemble(sw, rad, F).T                                     # (J, N)
        xiT = -(A * rdT[None]).sum(axis=1)                               # (3, N)
        tauT = (M[self._a] * rdT[None]).sum(axis=1)                      # (A, N)
        Y = np.empty((m, n, L.tau.stop + 2 * nA))
        Y[..., L.passive] = R
        Y[..., L.passive_rate] = F.reshape(m, n, P)
        Y[..., L.xi] = xiT.T.reshape(m, n, 3)
        Y[..., L.tau] = tauT.T.reshape(m, n, nA)
        Y[..., L.tau.stop:L.tau.stop + nA] = ra.reshape(m, n, nA)
        Y[..., L.tau.stop + nA:] = rad.reshape(m, n, nA)
        xi = Y[..., L.xi]

        def integral(f):            # the running integral of f (m, n, c) from the start over the pieces
            d = HQ @ f
            if m > 1:
                d[1:] += np.cumsum(d[:-1, -1:], axis=0)
            return d
        th = integral(xi[..., 2:])[..., 0]
        c, s = np.cos(th), np.sin(th)
        f = np.empty((m, n, 3))
        f[..., 0] = c * xi[..., 0] - s * xi[..., 1]
        f[..., 1] = s * xi[..., 0] + c * xi[..., 1]
        f[..., 2] = (rad.T * tauT).sum(axis=0).reshape(m, n)              # the power
        xyE = integral(f)
        Y[..., L.pose.start:L.pose.start + 2] = xyE[..., :2]
        Y[..., L.theta] = th
        Y[..., L.energy] = xyE[..., 2]
        g = np.empty((m, n, P + 3 + nA))                                 # what the error is measured on
        g[..., :P] = R
        g[..., P] = xi[..., 2] * H[:, None]
        g[..., P + 1:P + 3] = f[..., :2] * (H[:, None, None] / sw.total_length)
        g[..., P + 3:] = Y[..., L.tau.stop:L.tau.stop + nA]
        coef = cb.Vinv[-2:][None] @ g                                    # (m, 2, P + 3 + A): the two highest
        tails = np.max(np.abs(coef[:, 0]) + np.abs(coef[:, 1]), axis=-1)
        return Y, tails


class _Linear:
    """The Newton matrix of every piece, J_k = I - H_k Q dF_k (dF (m, n, P, P) at the nodes), as what
    Newton needs: :meth:`solve` (J_k^-1 b_k) and V_k = J_k^-1 (1 x I_P), the response of piece k's
    nodes to its start value.

    One passive joint: J x = b is the collocation of x = b + int dF x, i.e. e = x - b solves
    e' = dF e + dF b, e(0) = 0, solved with the integrating factor Phi = exp(int dF) by the same
    quadrature (x = b + Phi H Q (dF b / Phi), V = Phi): no matrix is inverted, and the correction
    differs from J^-1 b only by the quadrature's error, so Newton's convergence is kept.  Several
    passive joints (or an integrating factor beyond exp(+-30)): J_k is inverted.
    """

    def __init__(self, HQ, dF):
        m, n, P, _ = dF.shape
        self.HQ, self.shape = HQ, (m, n, P)
        self.phi = None
        if P == 1:
            d = dF[..., 0, 0]
            lam = (HQ @ d[..., None])[..., 0]
            if np.abs(lam).max() <= 30:
                self.d, self.phi, self.iphi = d, np.exp(lam), np.exp(-lam)
                self.V = self.phi[..., None, None]
                return
        if P == 1:
            J = np.eye(n)[None] - HQ * dF[:, None, :, 0, 0]
        else:       # unknowns node-major (node * P + joint): block (j, i), (l, q) = I - HQ[j, l] dF[l, i, q]
            J = np.eye(n * P)[None] - (HQ[:, :, None, :, None] * dF.transpose(0, 2, 1, 3)[:, None]).reshape(
                m, n * P, n * P)
        self.Jinv = np.linalg.inv(J)
        self.V = self.Jinv.reshape(m, n * P, n, P).sum(axis=2).reshape(m, n, P, P)

    def solve(self, b):
        """J_k^-1 b_k for b (m, n, P)."""
        if self.phi is not None:
            db = self.d * b[..., 0]
            return (b[..., 0] + self.phi * (self.HQ @ (self.iphi * db)[..., None])[..., 0])[..., None]
        m, n, P = self.shape
        return (self.Jinv @ b.reshape(m, n * P, 1)).reshape(m, n, P)


def _chain(U, V):
    """x_k = U_k + V_k x_{k-1}(last node), x_{-1}(last) = 0: (m, n, P) from U (m, n, P), V (m, n, P, P)."""
    m = U.shape[0]
    if m == 1:
        return U
    if U.shape[2] == 1:             # one passive joint: the carries are numbers
        u, v = U[:, -1, 0].tolist(), V[:, -1, 0, 0].tolist()
        carry = [0.0] * m
        c = u[0]
        for k in range(1, m):
            carry[k] = c
            c = u[k] + v[k] * c
        return U + V[..., 0] * np.array(carry)[:, None, None]
    carry = np.zeros((m, U.shape[2]))
    c = U[0, -1]
    for k in range(1, m):
        carry[k] = c
        c = U[k, -1] + V[k, -1] @ c
    return U + np.einsum('mnij,mj->mni', V, carry)


def _sensitivity(V):
    """dR/dR0 (m, n, P, P): S_k = V_k S_{k-1}(last node), S_{-1}(last) = I."""
    if V.shape[2] == 1:
        last = V[:, -1, 0, 0]
        return V * np.r_[1.0, np.cumprod(last[:-1])][:, None, None, None]
    S = np.empty_like(V)
    carry = np.eye(V.shape[2])
    for k in range(V.shape[0]):
        S[k] = V[k] @ carry
        carry = S[k, -1]
    return S
