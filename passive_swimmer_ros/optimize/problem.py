"""Gait objectives with exact gradients (forward-mode tangents through every step).

Passive swimmer (any chain), parameters p = (c, log T), c = every driven joint's Fourier
coefficients (c0,c1,s1,...) in driven-joint order:

  r_a = Phi c_a                        (n equally spaced phases, each driven joint a)
  r_p = exact limit cycle              R(r_p; c, kappa = K T) = 0   (block harmonic balance)
  d r_p/dp = -J^-1 dR/dp               (implicit function theorem; J the block Newton Jacobian)
  xi = -A(r) r'  ->  g = exact reconstruction (spectral), tangent propagated exactly
  g in the chosen frame = beta(r0)^-1 g beta(r0)
  E = (1/T) mean(r'^T M r'),  s = mean(sqrt(r'^T M r'))

This is the paper's chain rule (total derivative through the passive response coefficients,
eqs. fouriergrad1-2) carried out exactly on the nonlinear limit cycle instead of the linear
transfer function, and with the exact displacement instead of its CCF approximation: the
value and the gradient are of the same function, so SLSQP converges to a true optimum.

Fully actuated swimmer (every joint driven), p = (c_1, ..., c_{N-1}): g_x / s is independent of the pacing (both are
path integrals of the image), so only the image is optimised; it is then executed at constant
power (speed (g_x/s) sqrt(P)).
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ..physics import fourier
from ..physics.frames import make_frame
from ..physics.passive import LimitCycleError, assemble, passive_cycle
from ..physics.reconstruction import net_displacement

EVALUATION_CACHE = 64   # distinct points whose evaluations a problem keeps (GaitProblem.evaluate)


def _homog(q):
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    H = np.zeros(q.shape[:-1] + (3, 3))
    H[..., 0, 0] = c
    H[..., 0, 1] = -s
    H[..., 1, 0] = s
    H[..., 1, 1] = c
    H[..., 0, 2] = q[..., 0]
    H[..., 1, 2] = q[..., 1]
    H[..., 2, 2] = 1
    return H


def _dhomog(q, dq):
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    c = c[..., None]
    s = s[..., None]
    dH = np.zeros(dq.shape[:-1] + (3, 3))
    dth = dq[..., 2]
    dH[..., 0, 0] = -s * dth
    dH[..., 0, 1] = -c * dth
    dH[..., 1, 0] = c * dth
    dH[..., 1, 1] = -s * dth
    dH[..., 0, 2] = dq[..., 0]
    dH[..., 1, 2] = dq[..., 1]
    return dH


def conjugate_with_tangent(g, dg, beta, dbeta):
    """g_F = beta^-1 g beta and its tangent.  g, beta (3,), dg, dbeta (P, 3)."""
    G, B = _homog(g), _homog(beta)
    Bi = np.linalg.inv(B)
    dG, dB = _dhomog(g, dg), _dhomog(beta, dbeta)
    dBi = -Bi @ dB @ Bi
    GF = Bi @ G @ B
    dGF = dBi @ G @ B + Bi @ dG @ B + Bi @ G @ dB
    gF = np.array([GF[0, 2], GF[1, 2], g[2]])
    dgF = np.stack([dGF[:, 0, 2], dGF[:, 1, 2], dg[:, 2]], axis=-1)
    return gF, dgF


CONSTRAINT_OVERSAMPLING = 3


WAYPOINTS_PER_HARMONIC = 12
"""Resolution floor of the optimizers' phases: n >= 12 order + 8 whatever ``waypoints`` asks.  Measured:
the T-link's order-16 speed "optimum" found on 100 phases swam 0.082 BL/s there and 0.0075 on 200
or more (the optimizer had exploited the under-resolved limit cycle); orders up to 12 on 100
phases were within 0.04 % of their converged values."""


def minimum_waypoints(order: int) -> int:
    return WAYPOINTS_PER_HARMONIC * int(order) + 8


class GaitProblem:
    """Common sampling and caching for the objectives."""

    def __init__(self, swimmer, fourier_order=4, waypoints=100, frame='com-mean', joint_limit=2.0,
                 zero_net_rotation=True):
        self.swimmer = swimmer
        self.zero_net_rotation = bool(zero_net_rotation)
        self.order = int(fourier_order)
        self.n = max(int(waypoints), minimum_waypoints(self.order))
        self.frame = make_frame(swimmer, frame)
        lim = np.broadcast_to(np.asarray(joint_limit, float), (swimmer.joint_count,))
        self.joint_limits = lim.copy()       # per joint (rad)
        self.joint_limit = float(lim.max()) if np.all(lim == lim[0]) else lim.copy()
        self.phi, self.dphi = fourier.basis(self.order, self.n)
        self.D = fourier.diff_matrix(self.n)
        # joint limits are imposed on a 3x denser set of phases (spectral interpolation of the
        # waypoints), so that the continuous trajectory respects them between waypoints too
        self.F = fourier.interpolation_matrix(self.n, CONSTRAINT_OVERSAMPLING * self.n)
        self.evaluations = 0
        self._cache = OrderedDict()

    def _displacement(self, r, rp, dr, drp, geo):
        """g (frame) and its tangent; r, rp (n, 2), dr, drp (P, n, 2)."""
        A, dA = geo.A, geo.dA
        xi = -np.einsum('nij,nj->ni', A, rp)
        # d xi = -(sum_m dA_m dr_m) r' - A dr' = -B dr - A dr',  B[n, i, m] = sum_j dA_m[n, i, j] r'_j
        B = np.einsum('nmij,nj->nim', dA, rp)
        dxi = -np.einsum('nim,pnm->pni', B, dr) - np.einsum('nij,pnj->pni', A, drp)
        g, dg = net_displacement(xi, dxi)
        if self.frame.name == 'middle':
            return g, dg
        beta, dbeta = self.frame.offset(r[0])
        return conjugate_with_tangent(g, dg, beta, np.einsum('cm,pm->pc', dbeta, dr[:, 0, :]))

    def configure(self, **settings):
        """Change problem settings (e.g. direction, amplitude_floor); drops the cached evaluation."""
        for name, value in settings.items():
            if not hasattr(self, name):
                raise AttributeError(f'{type(self).__name__} has no setting {name!r}')
            setattr(self, name, value)
        self._cache.clear()

    def evaluate(self, x):
        """Objective f, gradient df, constraints and their Jacobian at x.

        Cached for the last EVALUATION_CACHE distinct x, each with the passive response it found, which a
        cache hit makes the warm start of the next solve: a point evaluated once evaluates the same again
        (a passive chain's limit-cycle solve from another warm start can fail where this one succeeded,
        measured on an eight-link chain driven hard at the period lower bound).
        """
        x = np.asarray(x, float)
        key = x.tobytes()
        hit = self._cache.get(key)
        if hit is None:
            self.evaluations += 1
            hit = (self._evaluate(x), getattr(self, '_alpha2_guess', None))
            self._cache[key] = hit
            if len(self._cache) > EVALUATION_CACHE:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(key)
            if hit[0]['ok'] and hit[1] is not None:
                self._alpha2_guess = hit[1]
        return hit[0]

    @staticmethod
    def _power_terms(rp, drp, dr, geo):
        """p_j = r'^T M r' and its tangent (P, n)."""
        M, dM = geo.M, geo.dM
        Mrp = np.einsum('nij,nj->ni', M, rp)
        p = np.einsum('ni,ni->n', rp, Mrp)
        q = np.einsum('nmij,ni,nj->nm', dM, rp, rp, optimize=True)       # r'^T dM_m r'
        dp = 2 * np.einsum('pni,ni->pn', drp, Mrp) + np.einsum('nm,pnm->pn', q, dr)
        return p, dp, Mrp

    @property
    def constraint_count(self):
        return 2 * self.swimmer.joint_count * self.F.shape[0] + (getattr(self, 'amplitude_floor', None) is not None)

    def joint_constraints(self, r, dr):
        """limit_j - |alpha_j| >= 0 for every joint (joint order), with Jacobian rows."""
        parts = [self.constraint_values(r[:, j], dr[:, :, j], self.joint_limits[j]) for j in range(r.shape[-1])]
        return [v for v, _ in parts], [jc for _, jc in parts]

    def constraint_values(self, alpha, dalpha, limit=None):
        """limit - |alpha| >= 0 at the oversampled phases (2 m rows per joint), with Jacobian rows."""
        alpha = self.F @ alpha
        dalpha = dalpha @ self.F.T
        L = float(self.joint_limits[0] if limit is None else limit)
        vals = np.concatenate([L - alpha, L + alpha])
        jac = np.concatenate([-dalpha.T, dalpha.T])
        return vals, jac


class PassiveProblem(GaitProblem):
    """Speed (g_x / T) or efficiency (g_x / E) of a passive swimmer, x = (c_a for every driven joint, log T)."""

    def __init__(self, swimmer, objective='speed', direction=1.0, **kw):
        super().__init__(swimmer, **kw)
        if objective not in ('speed', 'efficiency'):
            raise ValueError(f"objective must be 'speed' or 'efficiency' (got {objective!r})")
        if not swimmer.passive_joints:
            raise ValueError('a passive-swimmer objective needs a passive joint (every joint is driven)')
        self.objective = objective
        self.direction = float(direction)
        self._alpha2_guess = None
        self.amplitude_floor = None   # optional: rms oscillation of the drives >= floor [rad]
        self.drives = len(swimmer.driven_joints)

    @property
    def size(self):
        return self.drives * (2 * self.order + 1) + 1

    def pack(self, coefficients, period):
        return np.concatenate([np.ravel(np.asarray(coefficients, float)), [np.log(period)]])

    def unpack(self, x):
        """(c, T): c (m,) for one driven joint (three-link API), else (A, m)."""
        c = np.asarray(x[:-1], float)
        return (c if self.drives == 1 else c.reshape(self.drives, -1)), float(np.exp(x[-1]))

    def _evaluate(self, x):
        c, T = self.unpack(x)
        c = np.atleast_2d(c)
        sw, n, P = self.swimmer, self.n, self.size
        A, m = c.shape
        a, p = list(sw.driven_joints), list(sw.passive_joints)
        kappa = sw.stiffness_vector * T
        ra = self.phi @ c.T                        # (n, A)
        rap = self.dphi @ c.T
        guess = self._alpha2_guess
        try:       # from the last solution, else the linear prediction, else pseudo-transient / continuation
            pc = passive_cycle(sw, ra, rap, kappa, guess=guess, keep_jacobian=True)
        except LimitCycleError as exc:
            return {'ok': False, 'reason': str(exc)}
        self._alpha2_guess = pc.passive
        geo = pc.geometry
        rp_, rpp_ = pc.passive, pc.passive_prime
        # tangents of the drives: (P, n, A)
        dra = np.zeros((P, n, A))
        drap = np.zeros((P, n, A))
        for i in range(A):
            dra[i * m:(i + 1) * m, :, i] = self.phi.T
            drap[i * m:(i + 1) * m, :, i] = self.dphi.T
        r = assemble(sw, ra, rp_)
        rp = assemble(sw, rap, rpp_)
        # dR/dp at fixed r_p: R = (M r')_p + kappa r_p
        G = np.einsum('naps,ns->nap', geo.dM[:, a][:, :, p], rp)        # d(M r')_p / d r_a at fixed r'
        Mpa = geo.M[:, p][:, :, a]
        dRdp = np.einsum('xna,nap->xnp', dra, G) + np.einsum('xna,npa->xnp', drap, Mpa)
        dRdp[-1] = kappa * rp_                   # d/d log T of kappa r_p
        Pp = len(p)
        dpas = -np.linalg.solve(pc.jacobian, dRdp.reshape(P, n * Pp).T).T.reshape(P, n, Pp)
        dpasp = np.einsum('jl,xlp->xjp', self.D, dpas)
        dr = np.zeros((P, n, sw.joint_count))
        drp = np.zeros((P, n, sw.joint_count))
        dr[..., a], drp[..., a] = dra, drap
        dr[..., p], drp[..., p] = dpas, dpasp
        g, dg = self._displacement(r, rp, dr, drp, geo)
        pw, dpw, _ = self._power_terms(rp, drp, dr, geo)
        # progress = |translation| per cycle (frame invariant when the net rotation is zero)
        gx = np.hypot(g[0], g[1])
        dgx = (g[0] * dg[:, 0] + g[1] * dg[:, 1]) / max(gx, 1e-300)
        E = pw.mean() / T
        dE = dpw.mean(axis=1) / T
        dE[-1] -= E                      # d/d log T of 1/T
        if self.objective == 'speed':
            f = gx / T
            df = dgx / T
            df[-1] -= f
        else:
            f = gx / E
            df = dgx / E - gx * dE / E ** 2
        cons, cons_jac = self.joint_constraints(r, dr)
        if self.amplitude_floor is not None:
            osc = c[:, 1:]
            rms = np.sqrt(0.5 * np.sum(osc ** 2))
            row = np.zeros((1, P))
            grad = np.zeros_like(c)
            grad[:, 1:] = 0.5 * osc / max(rms, 1e-12)
            row[0, :-1] = grad.ravel()
            cons.append([rms - self.amplitude_floor])
            cons_jac.append(row)
        out = {'ok': True, 'f': f, 'df': df, 'g': g, 'dg': dg, 'E': E, 'dE': dE, 'T': T, 'c': self.unpack(x)[0],
               'cons': np.concatenate(cons), 'cons_jac': np.concatenate(cons_jac),
               'alpha2': rp_[:, 0], 'passive': rp_}
        return out


class FullyActuatedProblem(GaitProblem):
    """|g| / s over every joint's coefficients, x = (c_1, ..., c_{N-1}).

    |g| is the net translation per cycle (= |g_x| in the direction of travel; with zero net
    rotation it is the same in every body frame).  The time-shift invariance of a Fourier loop
    is removed by the optimizer fixing s1 of alpha1 to 0.

    objective 'path' (default): g_x / s, pacing-free.  'pacing': g_x / sqrt(mean r'^T M r'),
    which is both the speed at unit average power and sqrt(v x efficiency) at speed v when the
    gait keeps its Fourier pacing (Cauchy-Schwarz: <= g_x / s, equal at constant power).  Used
    to check that speed- and efficiency-optimal fully actuated gaits share the g_x/s image.
    """

    def __init__(self, swimmer, objective='path', **kw):
        super().__init__(swimmer, **kw)
        if objective not in ('path', 'pacing'):
            raise ValueError(f"objective must be 'path' or 'pacing' (got {objective!r})")
        self.objective = objective

    @property
    def size(self):
        return self.swimmer.joint_count * (2 * self.order + 1)

    def unpack(self, x):
        """One coefficient array per joint (joint order)."""
        m = 2 * self.order + 1
        x = np.asarray(x, float)
        return tuple(x[j * m:(j + 1) * m] for j in range(self.swimmer.joint_count))

    def _evaluate(self, x):
        cs = self.unpack(x)
        n, m = self.n, 2 * self.order + 1
        J = len(cs)
        P = J * m
        C = np.stack(cs)
        r, rp = self.phi @ C.T, self.dphi @ C.T          # (n, J)
        dr = np.zeros((P, n, J))
        drp = np.zeros((P, n, J))
        for j in range(J):
            dr[j * m:(j + 1) * m, :, j] = self.phi.T
            drp[j * m:(j + 1) * m, :, j] = self.dphi.T
        geo = self.swimmer.local(r, derivatives=True)
        g, dg = self._displacement(r, rp, dr, drp, geo)
        p, dp, _ = self._power_terms(rp, drp, dr, geo)
        sq = np.sqrt(np.maximum(p, 1e-300))
        s = sq.mean()
        ds = (dp / (2 * sq)).mean(axis=1)
        # progress = |translation| per cycle (frame invariant when the net rotation is zero)
        gx = np.hypot(g[0], g[1])
        dgx = (g[0] * dg[:, 0] + g[1] * dg[:, 1]) / max(gx, 1e-300)
        if self.objective == 'path':
            f = gx / s
            df = dgx / s - gx * ds / s ** 2
        else:
            q = np.sqrt(p.mean())
            dq = dp.mean(axis=1) / (2 * q)
            f = gx / q
            df = dgx / q - gx * dq / q ** 2
        cons, cons_jac = self.joint_constraints(r, dr)
        out = {'ok': True, 'f': f, 'df': df, 'g': g, 'dg': dg, 's': s, 'c': cs, 'c1': cs[0],
               'c2': cs[1] if J > 1 else None, 'cons': np.concatenate(cons), 'cons_jac': np.concatenate(cons_jac)}
        return out
