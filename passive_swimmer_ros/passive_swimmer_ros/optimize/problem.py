"""Gait objectives with exact gradients (forward-mode tangents through every step).

Passive swimmer, parameters p = (c, log T), c = alpha1 Fourier coefficients (c0,c1,s1,...):

  alpha1 = Phi c                       (n equally spaced phases)
  alpha2 = exact limit cycle            R(alpha2; c, kappa = k T) = 0   (harmonic balance)
  d alpha2/dp = -J^-1 dR/dp              (implicit function theorem; J the Newton Jacobian)
  xi = -A(r) r'  ->  g = exact reconstruction (spectral), tangent propagated exactly
  g in the chosen frame = beta(r0)^-1 g beta(r0)
  E = (1/T) mean(r'^T M r'),  s = mean(sqrt(r'^T M r'))

This is the paper's chain rule (total derivative through the passive response coefficients,
eqs. fouriergrad1-2) carried out exactly on the nonlinear limit cycle instead of the linear
transfer function, and with the exact displacement instead of its CCF approximation: the
value and the gradient are of the same function, so SLSQP converges to a true optimum.

Fully actuated swimmer, p = (c1, c2): g_x / s is independent of the pacing (both are
path integrals of the image), so only the image is optimised; it is then executed at constant
power (speed (g_x/s) sqrt(P)).
"""
from __future__ import annotations

import numpy as np

from ..physics import fourier
from ..physics.frames import make_frame
from ..physics.passive import LimitCycleError, limit_cycle
from ..physics.reconstruction import net_displacement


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


class GaitProblem:
    """Common sampling and caching for the objectives."""

    def __init__(self, swimmer, fourier_order=4, waypoints=100, frame='com-mean', joint_limit=2.0,
                 zero_net_rotation=True):
        self.swimmer = swimmer
        self.zero_net_rotation = bool(zero_net_rotation)
        self.order = int(fourier_order)
        self.n = int(waypoints)
        self.frame = make_frame(swimmer, frame)
        self.joint_limit = float(joint_limit)
        self.phi, self.dphi = fourier.basis(self.order, self.n)
        self.D = fourier.diff_matrix(self.n)
        # joint limits are imposed on a 3x denser set of phases (spectral interpolation of the
        # waypoints), so that the continuous trajectory respects them between waypoints too
        self.F = fourier.interpolation_matrix(self.n, CONSTRAINT_OVERSAMPLING * self.n)
        self.evaluations = 0
        self._cache_key = None
        self._cache = None

    def _displacement(self, r, rp, dr, drp, geo):
        """g (frame) and its tangent; r, rp (n, 2), dr, drp (P, n, 2)."""
        A, dA = geo.A, geo.dA
        xi = -np.einsum('nij,nj->ni', A, rp)
        # d xi = -(sum_m dA_m dr_m) r' - A dr'
        dA_dr = np.einsum('nmij,pnm->pnij', dA, dr)
        dxi = -np.einsum('pnij,nj->pni', dA_dr, rp) - np.einsum('nij,pnj->pni', A, drp)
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
        self._cache_key = None

    def evaluate(self, x):
        """Objective f, gradient df, constraints and their Jacobian at x (cached for the last x)."""
        x = np.asarray(x, float)
        key = x.tobytes()
        if key != self._cache_key:
            self.evaluations += 1
            self._cache = self._evaluate(x)
            self._cache_key = key
        return self._cache

    @staticmethod
    def _power_terms(rp, drp, dr, geo):
        """p_j = r'^T M r' and its tangent (P, n)."""
        M, dM = geo.M, geo.dM
        Mrp = np.einsum('nij,nj->ni', M, rp)
        p = np.einsum('ni,ni->n', rp, Mrp)
        dM_dr = np.einsum('nmij,pnm->pnij', dM, dr)
        dp = 2 * np.einsum('pni,ni->pn', drp, Mrp) + np.einsum('ni,pnij,nj->pn', rp, dM_dr, rp)
        return p, dp, Mrp

    @property
    def constraint_count(self):
        return 4 * self.F.shape[0] + (getattr(self, 'amplitude_floor', None) is not None)

    def constraint_values(self, alpha, dalpha):
        """limit - |alpha| >= 0 at the oversampled phases (2 m rows per joint), with Jacobian rows."""
        alpha = self.F @ alpha
        dalpha = dalpha @ self.F.T
        L = self.joint_limit
        vals = np.concatenate([L - alpha, L + alpha])
        jac = np.concatenate([-dalpha.T, dalpha.T])
        return vals, jac


class PassiveProblem(GaitProblem):
    """Speed (g_x / T) or efficiency (g_x / E) of the passive swimmer, x = (c, log T)."""

    def __init__(self, swimmer, objective='speed', direction=1.0, **kw):
        super().__init__(swimmer, **kw)
        if objective not in ('speed', 'efficiency'):
            raise ValueError(f"objective must be 'speed' or 'efficiency' (got {objective!r})")
        self.objective = objective
        self.direction = float(direction)
        self._alpha2_guess = None
        self.amplitude_floor = None   # optional: rms oscillation of alpha1 >= floor [rad]

    @property
    def size(self):
        return 2 * self.order + 2

    def pack(self, coefficients, period):
        return np.concatenate([np.asarray(coefficients, float), [np.log(period)]])

    def unpack(self, x):
        return np.asarray(x[:-1], float), float(np.exp(x[-1]))

    def _evaluate(self, x):
        c, T = self.unpack(x)
        sw, n, P = self.swimmer, self.n, self.size
        k = sw.stiffness
        a1 = self.phi @ c
        a1p = self.dphi @ c
        guess = self._alpha2_guess
        try:
            lc = limit_cycle(sw, a1, a1p, k * T, alpha2_guess=guess, keep_jacobian=True)
        except LimitCycleError:
            try:
                lc = limit_cycle(sw, a1, a1p, k * T, keep_jacobian=True)
            except LimitCycleError as exc:
                return {'ok': False, 'reason': str(exc)}
        self._alpha2_guess = lc.alpha2
        geo = lc.geometry
        a2, a2p = lc.alpha2, lc.alpha2_prime
        # tangents of the drive: (P, n)
        da1 = np.zeros((P, n))
        da1p = np.zeros((P, n))
        da1[:-1] = self.phi.T
        da1p[:-1] = self.dphi.T
        # dR/dp: R = M22 a2' + kappa a2 + M21 a1'
        dM21_1, dM22_1 = geo.dM[:, 0, 1, 0], geo.dM[:, 0, 1, 1]   # d/d alpha1
        dRdp = (dM22_1 * a2p + dM21_1 * a1p) * da1 + geo.M[:, 1, 0] * da1p
        dRdp[-1] = k * T * a2            # d/d log T of kappa a2
        da2 = -np.linalg.solve(lc.jacobian, dRdp.T).T   # (P, n)
        da2p = da2 @ self.D.T
        r = np.stack([a1, a2], axis=-1)
        rp = np.stack([a1p, a2p], axis=-1)
        dr = np.stack([da1, da2], axis=-1)
        drp = np.stack([da1p, da2p], axis=-1)
        g, dg = self._displacement(r, rp, dr, drp, geo)
        p, dp, _ = self._power_terms(rp, drp, dr, geo)
        # progress = |translation| per cycle (frame invariant when the net rotation is zero)
        gx = np.hypot(g[0], g[1])
        dgx = (g[0] * dg[:, 0] + g[1] * dg[:, 1]) / max(gx, 1e-300)
        E = p.mean() / T
        dE = dp.mean(axis=1) / T
        dE[-1] -= E                      # d/d log T of 1/T
        if self.objective == 'speed':
            f = gx / T
            df = dgx / T
            df[-1] -= f
        else:
            f = gx / E
            df = dgx / E - gx * dE / E ** 2
        cv1, cj1 = self.constraint_values(a1, da1)
        cv2, cj2 = self.constraint_values(a2, da2)
        cons, cons_jac = [cv1, cv2], [cj1, cj2]
        if self.amplitude_floor is not None:
            rms = np.sqrt(0.5 * np.sum(c[1:] ** 2))
            row = np.zeros((1, P))
            row[0, 1:-1] = 0.5 * c[1:] / max(rms, 1e-12)
            cons.append([rms - self.amplitude_floor])
            cons_jac.append(row)
        out = {'ok': True, 'f': f, 'df': df, 'g': g, 'dg': dg, 'E': E, 'T': T, 'c': c,
               'cons': np.concatenate(cons), 'cons_jac': np.concatenate(cons_jac),
               'alpha2': a2}
        return out


class FullyActuatedProblem(GaitProblem):
    """|g| / s over both joints' coefficients, x = (c1, c2).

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
        return 2 * (2 * self.order + 1)

    def unpack(self, x):
        m = 2 * self.order + 1
        return np.asarray(x[:m], float), np.asarray(x[m:], float)

    def _evaluate(self, x):
        c1, c2 = self.unpack(x)
        n, m = self.n, 2 * self.order + 1
        P = 2 * m
        a1, a1p = self.phi @ c1, self.dphi @ c1
        a2, a2p = self.phi @ c2, self.dphi @ c2
        r = np.stack([a1, a2], axis=-1)
        rp = np.stack([a1p, a2p], axis=-1)
        dr = np.zeros((P, n, 2))
        drp = np.zeros((P, n, 2))
        dr[:m, :, 0] = self.phi.T
        dr[m:, :, 1] = self.phi.T
        drp[:m, :, 0] = self.dphi.T
        drp[m:, :, 1] = self.dphi.T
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
        cv1, cj1 = self.constraint_values(a1, dr[:, :, 0])
        cv2, cj2 = self.constraint_values(a2, dr[:, :, 1])
        out = {'ok': True, 'f': f, 'df': df, 'g': g, 'dg': dg, 's': s, 'c1': c1, 'c2': c2,
               'cons': np.concatenate([cv1, cv2]), 'cons_jac': np.concatenate([cj1, cj2])}
        return out
