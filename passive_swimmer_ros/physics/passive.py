"""The passive elastic joints.

General chain (docs/conventions.md): with r = (r_a driven, r_p passive), K = diag(k_j), in phase tau = t / T

    M_pp(r) r_p' + (K T) r_p + M_pa(r) r_a' = 0

solved for its periodic response directly (``passive_cycle``: harmonic balance on n phases, the
block Jacobian of all passive joints at all phases, Newton from the linear prediction; shooting on
the DOP853 period map as fallback).  Linearised at r = 0: the transfer matrix
H(s) = -(K + s M_pp(0))^-1 s M_pa(0) from the driven to the passive joints (``TransferMatrix``).
The gait depends on K and T only through K T (doubling every k halves the period of the same gait).

For the three-link swimmers (alpha1 driven, alpha2 passive, docs/conventions.md) this is
M22(r) alpha2' + k T alpha2 + M21(r) alpha1' = 0, and H is the 1 x 1 first-order high-pass
H(s) = s / (C_eq s + K_eq), K_eq = -k / M21(0), C_eq = -M22(0) / M21(0); per harmonic
alpha2 = H(i w_k) alpha1 (steady state).
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..errors import Failure
from . import fourier
from .drives import check_newton_size


class LimitCycleError(Failure):
    """Harmonic balance did not converge."""


@dataclass(frozen=True)
class TransferMatrix:
    """Linear response of the passive joints to the driven ones at r = 0 (docs/conventions.md):
    H(s) = -(K + s M_pp(0))^-1 s M_pa(0), shape (P, A).  One driven and one passive joint (1 x 1):
    H(s) = s / (C_eq s + K_eq), a first-order high-pass (``K_eq``, ``C_eq``, ``corner_frequency``).
    """

    K: np.ndarray          # (P,) passive stiffnesses
    M_pp: np.ndarray       # (P, P)
    M_pa: np.ndarray       # (P, A)
    driven: tuple          # 0-based joint indices
    passive: tuple

    @classmethod
    def of(cls, swimmer) -> 'TransferMatrix':
        a, p = list(swimmer.driven_joints), list(swimmer.passive_joints)
        M0 = swimmer.metric(np.zeros(swimmer.joint_count))
        return cls(K=swimmer.stiffness_vector, M_pp=M0[np.ix_(p, p)], M_pa=M0[np.ix_(p, a)],
                   driven=tuple(a), passive=tuple(p))

    def __call__(self, s):
        """H at complex frequencies s (any shape): (..., P, A)."""
        s = np.asarray(s, dtype=complex)[..., None, None]
        return -np.linalg.solve(np.diag(self.K) + s * self.M_pp, s * self.M_pa)

    @property
    def K_eq(self) -> float:
        """-k / M21(0) of the 1 x 1 case H(s) = s / (C_eq s + K_eq)."""
        return -self.K[0] / self._scalar_pa()

    @property
    def C_eq(self) -> float:
        """-M22(0) / M21(0) of the 1 x 1 case H(s) = s / (C_eq s + K_eq)."""
        return -self.M_pp[0, 0] / self._scalar_pa()

    def _scalar_pa(self) -> float:
        if self.M_pa.shape != (1, 1):
            raise ValueError(f'one driven and one passive joint needed for H(s) = s / (C_eq s + K_eq) (has '
                             f'{self.M_pa.shape[1]} driven, {self.M_pa.shape[0]} passive)')
        return self.M_pa[0, 0]

    @property
    def corner_frequency(self) -> float:
        """|K_eq / C_eq| (rad/s) = k / M22(0) of the 1 x 1 case: the gain is 3 dB below its high-frequency limit."""
        return abs(self.K_eq / self.C_eq)

    def sine_response(self, omega):
        """1 x 1 case: A1, A2, A3 of the paper for alpha1 = sin(w t): alpha2 -> A2 cos + A3 sin (+ A1 transient)."""
        C, K = self.C_eq, self.K_eq
        mat = np.array([[1, C, 0], [0, K, C], [omega ** 2, 0, K]], float)
        return np.linalg.solve(mat, np.array([0.0, omega, 0.0]))

    @property
    def corner_frequencies(self) -> np.ndarray:
        """Relaxation rates of the passive joints (rad/s): eigenvalues of M_pp(0)^-1 K, ascending."""
        if not len(self.K):
            return np.zeros(0)
        return np.sort(np.linalg.eigvals(np.linalg.solve(self.M_pp, np.diag(self.K))).real)

    def bode(self, omega) -> dict:
        """Bode data per (driven, passive) pair: {'alpha_a->alpha_p': (magnitude dB, phase deg, H)}."""
        H = self(1j * np.asarray(omega, float))
        out = {}
        for i, p in enumerate(self.passive):
            for k, a in enumerate(self.driven):
                h = H[..., i, k]
                with np.errstate(divide='ignore'):
                    out[f'alpha{a + 1}->alpha{p + 1}'] = (20 * np.log10(np.abs(h)), np.degrees(np.angle(h)), h)
        return out

    def steady_state(self, drive_coefficients, period) -> np.ndarray:
        """Linear steady-state passive Fourier coefficients (P, m) for drives (A, m) (c0, c1, s1, ...)."""
        c = np.atleast_2d(np.asarray(drive_coefficients, float))
        order = fourier.order_of(c[0])
        k = np.arange(1, order + 1)
        H = self(2j * np.pi * k / float(period))                  # (order, P, A)
        z = np.einsum('kpa,ak->pk', H, fourier.to_complex(c))
        return fourier.from_complex(np.zeros(len(self.passive)), z)


@lru_cache(maxsize=64)
def _transfer_matrix(swimmer) -> TransferMatrix:
    """TransferMatrix.of(swimmer), kept per swimmer (its arrays read-only)."""
    tm = TransferMatrix.of(swimmer)
    for a in (tm.K, tm.M_pp, tm.M_pa):
        a.setflags(write=False)
    return tm


def linear_passive_samples(swimmer, drive, kappa):
    """Linear steady-state passive angles (..., n, P) for sampled drives (..., n, A), kappa = K T (..., P)."""
    tm = _transfer_matrix(swimmer)
    n = drive.shape[-2]
    X = np.fft.rfft(drive, axis=-2)                                # (..., nk, A)
    s = 2j * np.pi * np.fft.rfftfreq(n, 1.0 / n)                   # per unit phase
    kappa = np.asarray(kappa, float)
    lhs = kappa[..., None, :, None] * np.eye(len(tm.K)) + s[:, None, None] * tm.M_pp   # (..., nk, P, P)
    H = -np.linalg.solve(lhs, s[:, None, None] * tm.M_pa)         # (..., nk, P, A)
    return np.fft.irfft(np.einsum('...kpa,...ka->...kp', H, X), n=n, axis=-2)


@dataclass
class PassiveCycle:
    """Exact periodic response of the passive joints on n phases tau_j = j / n (any chain)."""

    swimmer: object
    drive: np.ndarray            # (..., n, A)
    drive_prime: np.ndarray
    passive: np.ndarray          # (..., n, P)
    passive_prime: np.ndarray
    kappa: np.ndarray            # (..., P)  K T
    iterations: int
    residual: float
    jacobian: np.ndarray | None = None   # dR/d r_p at the solution (..., n P, n P), index j P + p
    local: object | None = field(default=None, repr=False)   # LocalGeometry at the solution (A, M; its
    #                                      derivatives may be those with respect to the passive joints only)
    multiplier: float = 0.0              # largest |Floquet multiplier| (< 1: the orbit attracts)

    @property
    def geometry(self):
        """LocalGeometry with every shape derivative at the solution (computed on first use if the
        solve needed only the passive joints' derivatives).
        """
        if self.local is None or self.local.dA is None or self.local.wrt is not None:
            self.local = self.swimmer.local(self.r, derivatives=True)
        return self.local

    @property
    def r(self) -> np.ndarray:
        return assemble(self.swimmer, self.drive, self.passive)

    @property
    def r_prime(self) -> np.ndarray:
        return assemble(self.swimmer, self.drive_prime, self.passive_prime)


@lru_cache(maxsize=256)
def _joint_index(joints):
    """Indices of the driven and the passive joints of a joint table (Swimmer.joints): a slice where
    they are consecutive (a view, no copy), else a list.
    """
    def index(js):
        return slice(js[0], js[-1] + 1) if js and js == list(range(js[0], js[-1] + 1)) else js
    return (index([j for j, k in enumerate(joints) if k is None]),
            index([j for j, k in enumerate(joints) if k is not None]))


def assemble(swimmer, drive, passive):
    """Full shapes (..., n, N-1) from driven (..., n, A) and passive (..., n, P) joint samples."""
    drive = np.asarray(drive, float)
    ia, ip = _joint_index(swimmer.joints)
    out = np.empty(drive.shape[:-1] + (swimmer.joint_count,))
    out[..., ia] = drive
    out[..., ip] = passive
    return out


@lru_cache(maxsize=32)
def _diagonal_blocks(n, P):
    """Flat (row, column) indices of the n diagonal P x P blocks of an n P x n P matrix, order (j, p, q)."""
    j, a, b = np.meshgrid(np.arange(n), np.arange(P), np.arange(P), indexing='ij')
    rows, cols = (j * P + a).ravel(), (j * P + b).ravel()
    rows.setflags(write=False)
    cols.setflags(write=False)
    return rows, cols


def _block_balance(swimmer, drive, drive_prime, rp, kappa, D, full=False):
    """Harmonic-balance state at r_p: geometry (derivatives with respect to the passive joints, every
    joint if ``full``), r_p', residual R = M_pp r_p' + kappa r_p + M_pa r_a' (..., n, P), its block
    Jacobian (..., n P, n P) and the Jacobian's diagonal blocks C (..., n, P, P).
    """
    p = list(swimmer.passive_joints)
    ip = _joint_index(swimmer.joints)[1]
    P = len(p)
    n = D.shape[0]
    rpp = D @ rp
    r = assemble(swimmer, drive, rp)
    rprime = assemble(swimmer, drive_prime, rpp)
    geo = swimmer.local(r, derivatives=True if full else p)
    Mp = geo.M[..., ip, :]                                           # (..., n, P, N-1)
    R = np.einsum('...jps,...js->...jp', Mp, rprime) + kappa[..., None, :] * rp
    # C[j, p, q] = sum_s dM_{p s}/dr_q r'_s + kappa_p delta_pq
    dMq = (geo.dM[..., ip, :, :] if full else geo.dM)[..., :, ip, :]   # (..., n, q, p, s)
    C = np.einsum('...jqps,...js->...jpq', dMq, rprime) + kappa[..., None, :, None] * np.eye(P)
    Mpp = Mp[..., ip]                                                # (..., n, P, P)
    Jac = (Mpp[..., :, :, None, :] * D[:, None, :, None]).reshape(Mpp.shape[:-3] + (n * P, n * P))
    rows, cols = _diagonal_blocks(n, P)
    Jac[..., rows, cols] += C.reshape(C.shape[:-3] + (n * P * P,))
    return geo, rpp, R, Jac, C


def _residual(swimmer, drive, drive_prime, rp, kappa, D):
    """Harmonic-balance residual R(r_p) (..., n, P) alone (no shape derivatives: the line search's trials)."""
    p = list(swimmer.passive_joints)
    rprime = assemble(swimmer, drive_prime, D @ rp)
    M = swimmer.local(assemble(swimmer, drive, rp)).M[..., p, :]
    return np.einsum('...jps,...js->...jp', M, rprime) + kappa[..., None, :] * rp


def _norm(R):
    """Root-mean-square residual per solve (leading axes), broadcastable against (..., n, P)."""
    return np.sqrt(np.mean(R ** 2, axis=(-2, -1), keepdims=True))


MAX_STEP = 1.0          # rad: largest change of any passive sample in one Newton step
LINE_SEARCH_HALVINGS = 8


def passive_cycle(swimmer, drive, drive_prime, kappa, guess=None, tol=1e-12, max_iterations=40,
                  keep_jacobian=False) -> PassiveCycle:
    """Exact periodic passive response of any chain (damped harmonic-balance Newton and its fallbacks).

    drive, drive_prime: (..., n, A) driven joint angles and their phase derivatives at tau_j = j / n;
    kappa: K T (..., P) (broadcasts); guess: passive samples (..., n, P) to start from (default: the
    linear transfer-matrix prediction).  If Newton's method fails from the guess and from the linear
    prediction, the drive is grown from a quarter of it (continuation in its amplitude: 1/4, 1/2, 3/4
    of the drive, each solution the start of the next; the linear prediction is good for a small
    drive).  If that fails too, pseudo-transient continuation from r_p = 0: the Newton matrix plus
    M_pp / dt, implicit Euler steps in a pseudo time in which every phase follows the exact passive
    ODE, dt growing as the residual falls (ending in Newton's method); it reaches an attracting
    periodic orbit where no start is close to one (measured: the free tail of a six-link chain
    driven hard and fast, a tenth of the corner period).  Raises LimitCycleError if all fail.
    """
    starts = [(guess, 'guess'), (None, 'linear')] if guess is not None else [(None, 'linear')]
    for start, how in starts:
        cap = min(max_iterations, GUESS_ITERATIONS) if how == 'guess' else max_iterations
        try:
            pc = _newton(swimmer, drive, drive_prime, kappa, start, tol, cap, keep_jacobian)
            SOLVES[how] += 1
            return pc
        except LimitCycleError as exc:
            err = exc
    drive = np.asarray(drive, float)
    drive_prime = np.asarray(drive_prime, float)
    try:
        guess = None
        for s in DRIVE_CONTINUATION:
            guess = _newton(swimmer, s * drive, s * drive_prime, kappa, guess, tol, max_iterations).passive
        pc = _newton(swimmer, drive, drive_prime, kappa, guess, tol, max_iterations, keep_jacobian)
        SOLVES['continuation'] += 1
        return pc
    except LimitCycleError:
        pass
    try:
        zero = np.zeros(drive.shape[:-1] + (len(swimmer.passive_joints),))
        pc = _newton(swimmer, drive, drive_prime, kappa, zero, tol, PSEUDO_TIME_ITERATIONS, keep_jacobian,
                     pseudo_time=PSEUDO_TIME_STEP)
        SOLVES['pseudo-transient'] += 1
        return pc
    except LimitCycleError as exc:
        SOLVES['failed'] += 1
        raise LimitCycleError(f'{err}; continuation in the drive amplitude and pseudo-transient continuation '
                              f'failed too ({exc})') from None


STAGNATION_WINDOW = 8     # a Newton run whose residual has not halved in this many iterations stops (fails fast
STAGNATION_FACTOR = 0.5   # into the next start; measured: such runs did not converge within 40 iterations)
GUESS_ITERATIONS = 16   # Newton iterations from a caller's guess before the linear prediction is tried
# (measured in a four-link speed optimisation, one passive joint: 1196 of 1223 solves from the previous
# evaluation's cycle converged within 12 iterations, 9 more by 23; 29 ran all 40 and failed, 2 s of 19 s)
SOLVES = Counter()   # how each passive_cycle call ended (guess, linear, continuation, pseudo-transient, failed)
DRIVE_CONTINUATION = (0.25, 0.5, 0.75)   # fractions of the drive of the continuation fallback
PSEUDO_TIME_STEP = 0.1          # first pseudo-time step (in periods) of the pseudo-transient fallback
PSEUDO_TIME_ITERATIONS = 100


def _newton(swimmer, drive, drive_prime, kappa, guess=None, tol=1e-12, max_iterations=40,
            keep_jacobian=False, pseudo_time=None) -> PassiveCycle:
    """Damped harmonic-balance Newton iteration from ``guess`` (default: the linear prediction).

    Each Newton step is capped at MAX_STEP rad and halved (up to LINE_SEARCH_HALVINGS times) until
    the rms residual decreases (Armijo); steps in the quadratic regime (below 1e-6 rad) are taken whole.
    """
    drive = np.asarray(drive, float)
    drive_prime = np.asarray(drive_prime, float)
    n = drive.shape[-2]
    P = len(swimmer.passive_joints)
    check_newton_size(P, n)
    kappa = np.broadcast_to(np.asarray(kappa, float), drive.shape[:-2] + (P,))
    D = fourier.diff_matrix(n)
    rp = linear_passive_samples(swimmer, drive, kappa) if guess is None else np.array(guess, float)
    a, p = _joint_index(swimmer.joints)
    res, r_prev = np.inf, None
    full = keep_jacobian      # the optimizer's gradients need every derivative at the solution
    geo, rpp, R, Jac, C = _block_balance(swimmer, drive, drive_prime, rp, kappa, D, full)
    history = []
    for it in range(1, max_iterations + 1):
        res = float(np.max(np.abs(R))) if R.size else 0.0
        history.append(res)
        if pseudo_time is None and it > STAGNATION_WINDOW and res > STAGNATION_FACTOR * history[-1 - STAGNATION_WINDOW]:
            raise LimitCycleError(f'passive joint limit cycle: Newton iteration stagnated (residual {res:.2e} after '
                                  f'{it} iterations, {history[-1 - STAGNATION_WINDOW]:.2e} {STAGNATION_WINDOW} before)')
        if it > 1:
            Mpa = geo.M[..., p, :][..., a]
            scale = float(np.max(np.abs(np.einsum('...jpa,...ja->...jp', Mpa, drive_prime)))) if R.size else 0.0
            if res <= 1e-13 * max(scale, 1e-300):
                break      # residual at round-off: converged even if an ill-conditioned step is not tiny
        if pseudo_time is not None:
            # pseudo-transient continuation: implicit Euler in a pseudo time s of r_p,s + r_p' = f(r_p, tau)
            # (along each characteristic the exact passive ODE), the step dt growing as the residual falls
            r_now = float(np.max(_norm(R)))
            if r_prev is not None:
                pseudo_time = float(np.clip(pseudo_time * r_prev / max(r_now, 1e-300), 0.25 * pseudo_time,
                                            10 * pseudo_time))
            r_prev = r_now
            Mpp = geo.M[..., p, :][..., p]
            J2 = Jac.reshape(Jac.shape[:-2] + (n, P, n, P)).copy()
            idx = np.arange(n)
            J2[..., idx, :, idx, :] += np.moveaxis(Mpp, -3, 0) / pseudo_time
            step = np.linalg.solve(J2.reshape(Jac.shape), -R.reshape(R.shape[:-2] + (-1, 1)))[..., 0].reshape(R.shape)
        else:
            step = np.linalg.solve(Jac, -R.reshape(R.shape[:-2] + (-1, 1)))[..., 0].reshape(R.shape)
        if not np.all(np.isfinite(step)):
            raise LimitCycleError('passive joint limit cycle: Newton iteration diverged')
        size = np.max(np.abs(step), axis=(-2, -1), keepdims=True) if R.size else np.zeros(R.shape[:-2] + (1, 1))
        if np.max(size) < tol * max(1.0, float(np.max(np.abs(rp)))):
            rp = rp + step
            geo, rpp, R, Jac, C = _block_balance(swimmer, drive, drive_prime, rp, kappa, D, full)   # at the final r_p
            break
        lam = np.minimum(1.0, MAX_STEP / np.maximum(size, 1e-300))
        trial = rp + lam * step
        state = _block_balance(swimmer, drive, drive_prime, trial, kappa, D, full)
        if np.max(size) > 1e-6 and pseudo_time is None:
            r0, Rt, halved = _norm(R), state[2], False
            for _ in range(LINE_SEARCH_HALVINGS):
                todo = (~(_norm(Rt) <= (1 - 1e-4 * lam) * r0)) & (size > 1e-6)
                if not np.any(todo):
                    break
                lam = np.where(todo, 0.5 * lam, lam)
                trial, halved = rp + lam * step, True
                Rt = _residual(swimmer, drive, drive_prime, trial, kappa, D)
            if halved:
                state = _block_balance(swimmer, drive, drive_prime, trial, kappa, D, full)
        rp = trial
        geo, rpp, R, Jac, C = state
    else:
        raise LimitCycleError(f'passive joint limit cycle: no convergence in {max_iterations} Newton '
                              f'iterations (residual {res:.2e})')
    mu = _floquet(C, geo.M[..., p, :][..., p]) if R.size else 0.0
    if mu > 1 + 1e-6:
        raise LimitCycleError(f'passive joint limit cycle: Newton converged on a repelling periodic orbit '
                              f'(Floquet multiplier {mu:.3g})')
    return PassiveCycle(swimmer=swimmer, drive=drive, drive_prime=drive_prime, passive=rp, passive_prime=rpp,
                        kappa=kappa, iterations=it, residual=float(np.max(np.abs(R))) if R.size else 0.0,
                        jacobian=Jac if keep_jacobian else None, local=geo, multiplier=mu)


def floquet_multiplier(Jac, Mpp) -> float:
    """Largest |Floquet multiplier| of a periodic passive orbit (the max over leading axes).

    The variational equation of M_pp r_p' + (M r')_p + kappa r_p - M_pp r_p' = 0 about the orbit is
    delta' = -M_pp^-1 C delta, C = the diagonal blocks of the block Jacobian (the spectral
    differentiation matrix has a zero diagonal).  One passive joint: exp of the mean of
    -C / M_pp (exact); more: the product of trapezoidal (Cayley) steps over the n phases.
    """
    n, P = Mpp.shape[-3], Mpp.shape[-1]
    J4 = Jac.reshape(Jac.shape[:-2] + (n, P, n, P))
    C = np.moveaxis(np.diagonal(J4, axis1=-4, axis2=-2), -1, -3)          # (..., n, P, P)
    return _floquet(C, Mpp)


def _floquet(C, Mpp) -> float:
    """floquet_multiplier from the diagonal blocks C (..., n, P, P) of the block Jacobian."""
    n, P = Mpp.shape[-3], Mpp.shape[-1]
    if P == 1:
        return float(np.max(np.exp((-C[..., 0, 0] / Mpp[..., 0, 0]).mean(axis=-1))))
    A = -np.linalg.solve(Mpp, C)
    eye = np.eye(P)
    S = np.linalg.solve(eye - A / (2 * n), eye + A / (2 * n))              # (..., n, P, P)
    phi = np.broadcast_to(eye, S.shape[:-3] + (P, P))
    for j in range(n):
        phi = S[..., j, :, :] @ phi
    return float(np.max(np.abs(np.linalg.eigvals(phi))))


def passive_cycle_from_drives(swimmer, drive_coefficients, period, waypoints=128) -> PassiveCycle:
    """Exact limit cycle of Fourier drives (A, m): harmonic balance, with a shooting fallback.

    If passive_cycle fails (with its continuation fallbacks), the periodic orbit is found by shooting
    on the error-controlled DOP853 period map (about 1 s per period map) and harmonic balance
    restarted from it; if that still fails the shooting orbit itself is returned.
    """
    c = np.atleast_2d(np.asarray(drive_coefficients, float))
    phi, dphi = fourier.basis(fourier.order_of(c[0]), int(waypoints))
    drive, drive_p = phi @ c.T, dphi @ c.T                          # (n, A)
    kappa = swimmer.stiffness_vector * float(period)
    try:
        return passive_cycle(swimmer, drive, drive_p, kappa)
    except LimitCycleError:
        pass
    rp = chain_shooting_orbit(swimmer, c, float(period), waypoints)
    try:
        return passive_cycle(swimmer, drive, drive_p, kappa, guess=rp)
    except LimitCycleError:
        D = fourier.diff_matrix(int(waypoints))
        geo, _, R, _, _ = _block_balance(swimmer, drive, drive_p, rp, kappa, D)
        T = float(period)
        rpp = swimmer.passive_rates(assemble(swimmer, drive, rp), drive_p / T) * T   # exact ODE, phase units
        return PassiveCycle(swimmer=swimmer, drive=drive, drive_prime=drive_p, passive=rp, passive_prime=rpp,
                            kappa=kappa, iterations=0, residual=float(np.max(np.abs(R))), local=geo)


def _chain_rhs(swimmer, c, T):
    def rhs(t, y):
        a, ap = fourier.evaluate_at_many(c, t / T)
        r = np.empty(swimmer.joint_count)
        r[list(swimmer.driven_joints)] = a
        r[list(swimmer.passive_joints)] = y
        return swimmer.passive_rates(r, ap / T)
    return rhs


def chain_shooting_orbit(swimmer, drive_coefficients, period, waypoints, rtol=1e-11):
    """Periodic passive samples (n, P) by shooting on the DOP853 period map."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq, root
    c = np.atleast_2d(np.asarray(drive_coefficients, float))
    T = float(period)
    P = len(swimmer.passive_joints)
    rhs = _chain_rhs(swimmer, c, T)

    def flow(y0, dense=False):
        sol = solve_ivp(rhs, (0, T), np.atleast_1d(y0), method='DOP853', rtol=rtol, atol=1e-13, dense_output=dense)
        if not sol.success:
            raise LimitCycleError(f'passive joint limit cycle: integration failed ({sol.message})')
        return sol

    y = np.zeros(P)
    for _ in range(6):   # a few periods of the (contracting) transient
        y = flow(y).y[:, -1]
    if P == 1:
        gap = lambda y0: flow([y0]).y[0, -1] - y0   # noqa: E731
        lo, hi, step = y[0], y[0], max(1e-3, 1e-2 * abs(y[0]))
        g_lo = g_hi = gap(y[0])
        for _ in range(60):
            if g_lo * g_hi <= 0:
                break
            lo, hi = lo - step, hi + step
            g_lo, g_hi = gap(lo), gap(hi)
            step *= 2
        else:
            raise LimitCycleError('passive joint limit cycle: no periodic orbit found by shooting')
        y0 = np.array([lo if g_lo == 0 else hi if g_hi == 0 else brentq(gap, lo, hi, xtol=1e-14, rtol=1e-13)])
    else:
        sol = root(lambda y0: flow(y0).y[:, -1] - y0, y, method='hybr', tol=1e-13)
        if not sol.success:
            raise LimitCycleError(f'passive joint limit cycle: shooting failed ({sol.message})')
        y0 = sol.x
    sol = flow(y0, dense=True)
    return sol.sol(fourier.phases(waypoints) * T).T


def simulate_chain_transient(swimmer, drive_coefficients, period, cycles=10, passive_0=None, rtol=1e-10,
                             atol=1e-12, points_per_cycle=200):
    """Integrate the exact passive ODE of any chain from r_p(0) = passive_0 (error-controlled DOP853).

    Returns (t, r (len(t), N-1)).  An independent check of the direct limit cycle.
    """
    from scipy.integrate import solve_ivp
    c = np.atleast_2d(np.asarray(drive_coefficients, float))
    T = float(period)
    P = len(swimmer.passive_joints)
    y0 = np.zeros(P) if passive_0 is None else np.asarray(passive_0, float)
    t_eval = np.linspace(0, cycles * T, cycles * points_per_cycle + 1)
    sol = solve_ivp(_chain_rhs(swimmer, c, T), (0, cycles * T), y0, method='DOP853', rtol=rtol, atol=atol,
                    t_eval=t_eval)
    if not sol.success:
        raise LimitCycleError(f'transient integration failed: {sol.message}')
    a, _ = fourier.evaluate_at_many(c, sol.t / T)
    return sol.t, assemble(swimmer, a, sol.y.T)
