"""The passive elastic joint.

Exact dynamics (SPEC 1): tau2 = -k alpha2 = M21 alpha1_dot + M22 alpha2_dot, i.e.
alpha2_dot = -(k alpha2 + M21(r) alpha1_dot) / M22(r).  In phase tau = t/T:

    M22(r) alpha2' + kappa alpha2 + M21(r) alpha1' = 0,     kappa = k T

so the gait depends on k and T only through k T (doubling k halves the period of the same gait).

* ``limit_cycle``: the exact periodic response to a periodic drive, found directly by
  harmonic balance: spectral collocation on n equally spaced phases, Newton's method with the
  exact Jacobian, started from the linear prediction.  Batched over any leading axes.  Its
  implicit-function derivative with respect to the drive and to kappa is available for
  exact optimizer gradients.
* Linearised model (M frozen at r = 0): H(s) = s / (C_eq s + K_eq), K_eq = -k / M21(0),
  C_eq = -M22(0) / M21(0); per harmonic alpha2 = H(i w_k) alpha1 (steady state).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import fourier


class LimitCycleError(RuntimeError):
    """Harmonic balance did not converge."""


@dataclass(frozen=True)
class TransferFunction:
    """First-order model of the passive joint, H(s) = s / (C_eq s + K_eq)."""

    K_eq: float
    C_eq: float

    @classmethod
    def of(cls, swimmer) -> 'TransferFunction':
        M0 = swimmer.metric(np.zeros(2))
        return cls(K_eq=-swimmer.stiffness / M0[1, 0], C_eq=-M0[1, 1] / M0[1, 0])

    @property
    def corner_frequency(self) -> float:
        """|K_eq / C_eq| (rad/s) = k / M22(0): the gain is 3 dB below its high-frequency limit."""
        return abs(self.K_eq / self.C_eq)

    def __call__(self, s):
        s = np.asarray(s, dtype=complex)
        return s / (self.C_eq * s + self.K_eq)

    def bode(self, omega):
        """(magnitude [dB], phase [deg], complex H) at angular frequencies omega [rad/s]."""
        H = self(1j * np.asarray(omega, float))
        return 20 * np.log10(np.abs(H)), np.degrees(np.angle(H)), H

    def sine_response(self, omega):
        """A1, A2, A3 of the paper for alpha1 = sin(w t): alpha2 -> A2 cos + A3 sin (+ A1 transient)."""
        C, K = self.C_eq, self.K_eq
        mat = np.array([[1, C, 0], [0, K, C], [omega ** 2, 0, K]], float)
        return np.linalg.solve(mat, np.array([0.0, omega, 0.0]))

    def steady_state(self, alpha1_coefficients, period):
        """Linear steady-state alpha2 Fourier coefficients for the drive alpha1 (c0,c1,s1,...)."""
        c = fourier.validate_coefficients(alpha1_coefficients, 'alpha1')
        k = np.arange(1, fourier.order_of(c) + 1)
        H = self(2j * np.pi * k / float(period))
        return fourier.from_complex(0.0, H * fourier.to_complex(c))


def linear_response_samples(swimmer, alpha1, kappa):
    """Linear steady-state alpha2 at the sample phases of a sampled drive (last axis)."""
    tf = TransferFunction.of(swimmer)
    n = alpha1.shape[-1]
    X = np.fft.rfft(alpha1, axis=-1)
    k = np.fft.rfftfreq(n, 1.0 / n)
    # in phase units: H = (2 pi i k) / (C_eq 2 pi i k + K_eq T), with K_eq T = -kappa / M21(0)
    M0 = swimmer.metric(np.zeros(2))
    kT = -np.asarray(kappa, float)[..., None] / M0[1, 0]
    s = 2j * np.pi * k
    H = s / (tf.C_eq * s + kT)
    return np.fft.irfft(H * X, n=n, axis=-1)


@dataclass
class LimitCycle:
    """Exact periodic passive response on n phases tau_j = j/n."""

    alpha1: np.ndarray
    alpha1_prime: np.ndarray
    alpha2: np.ndarray
    alpha2_prime: np.ndarray
    kappa: np.ndarray
    iterations: int
    residual: float
    jacobian: np.ndarray | None = None    # dR/d alpha2 at the solution (..., n, n)
    geometry: object | None = None         # LocalGeometry with derivatives at the solution


def limit_cycle(swimmer, alpha1, alpha1_prime, kappa, alpha2_guess=None, tol=1e-12,
                max_iterations=40, keep_jacobian=False) -> LimitCycle:
    """Exact steady-state passive response by harmonic-balance Newton iteration.

    alpha1, alpha1_prime: (..., n) drive and its phase derivative at tau_j = j / n.
    kappa: k T (broadcasts with the leading axes).  Raises LimitCycleError if it fails.
    """
    alpha1 = np.asarray(alpha1, float)
    alpha1_prime = np.asarray(alpha1_prime, float)
    n = alpha1.shape[-1]
    kappa = np.broadcast_to(np.asarray(kappa, float), alpha1.shape[:-1])
    D = fourier.diff_matrix(n)
    a2 = linear_response_samples(swimmer, alpha1, kappa) if alpha2_guess is None else np.array(alpha2_guess, float)
    res = np.inf
    for it in range(1, max_iterations + 1):
        geo, a2p, R, J = _balance(swimmer, alpha1, alpha1_prime, a2, kappa, D)
        res = float(np.max(np.abs(R))) if R.size else 0.0
        scale = float(np.max(np.abs(geo.M[..., 1, 0] * alpha1_prime))) if R.size else 0.0
        if it > 1 and res <= 1e-13 * max(scale, 1e-300):
            break      # residual at round-off: converged even if an ill-conditioned step is not tiny
        step = np.linalg.solve(J, -R[..., None])[..., 0]
        a2 = a2 + step
        if not np.all(np.isfinite(a2)):
            raise LimitCycleError('passive joint limit cycle: Newton iteration diverged')
        if np.max(np.abs(step)) < tol * max(1.0, float(np.max(np.abs(a2)))):
            geo, a2p, R, J = _balance(swimmer, alpha1, alpha1_prime, a2, kappa, D)   # at the final a2
            break
    else:
        raise LimitCycleError(f'passive joint limit cycle: no convergence in {max_iterations} Newton '
                              f'iterations (residual {res:.2e})')
    return LimitCycle(alpha1=alpha1, alpha1_prime=alpha1_prime, alpha2=a2, alpha2_prime=a2p,
                      kappa=kappa, iterations=it, residual=float(np.max(np.abs(R))),
                      jacobian=J if keep_jacobian else None, geometry=geo)


def _balance(swimmer, alpha1, alpha1_prime, a2, kappa, D):
    """Harmonic-balance state at a2: geometry (with derivatives), a2', residual
    R = M22 a2' + kappa a2 + M21 alpha1' and its Jacobian dR/d alpha2."""
    geo = swimmer.local(np.stack([alpha1, a2], axis=-1), derivatives=True)
    M21, M22 = geo.M[..., 1, 0], geo.M[..., 1, 1]
    dM21, dM22 = geo.dM[..., 1, 1, 0], geo.dM[..., 1, 1, 1]   # d/d alpha2
    kappa = np.asarray(kappa, float)[..., None]
    a2p = a2 @ D.T
    R = M22 * a2p + kappa * a2 + M21 * alpha1_prime
    J = M22[..., :, None] * D + (dM22 * a2p + kappa + dM21 * alpha1_prime)[..., :, None] * np.eye(D.shape[0])
    return geo, a2p, R, J


def limit_cycle_from_coefficients(swimmer, alpha1_coefficients, period, waypoints=128) -> LimitCycle:
    """Exact limit cycle of a Fourier drive: harmonic balance, with a shooting fallback.

    If Newton's method from the linear prediction fails (very large or very fast drives), the
    periodic orbit is found by shooting instead -- a scalar fixed point alpha2(T) = alpha2(0)
    of the error-controlled period map (secant/bisection) -- and harmonic balance is restarted
    from it; if that still fails the shooting orbit itself (sampled from the dense output, its
    derivative from the exact ODE) is returned.
    """
    c = fourier.validate_coefficients(alpha1_coefficients, 'alpha1')
    a1, a1p = fourier.sample(c, waypoints)
    kappa = swimmer.stiffness * float(period)
    try:
        return limit_cycle(swimmer, a1, a1p, kappa)
    except LimitCycleError:
        pass
    a2 = shooting_orbit(swimmer, c, float(period), waypoints)
    try:
        return limit_cycle(swimmer, a1, a1p, kappa, alpha2_guess=a2)
    except LimitCycleError:
        geo, _, R, _ = _balance(swimmer, a1, a1p, a2, kappa, fourier.diff_matrix(waypoints))
        a2p = -(kappa * a2 + geo.M[..., 1, 0] * a1p) / geo.M[..., 1, 1]   # exact ODE, phase units
        return LimitCycle(alpha1=a1, alpha1_prime=a1p, alpha2=a2, alpha2_prime=a2p, kappa=np.asarray(kappa),
                          iterations=0, residual=float(np.max(np.abs(R))), geometry=geo)


def shooting_orbit(swimmer, alpha1_coefficients, period, waypoints, rtol=1e-11):
    """Periodic alpha2 samples by shooting on the period map (robust scalar root finding)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq
    c = np.asarray(alpha1_coefficients, float)
    T = float(period)

    def rhs(t, y):
        a1, a1p = fourier.evaluate_at(c, t / T)
        return [float(swimmer.passive_alpha2_rate(a1, a1p / T, y[0]))]

    def flow(y0, dense=False):
        sol = solve_ivp(rhs, (0, T), [y0], method='DOP853', rtol=rtol, atol=1e-13, dense_output=dense)
        if not sol.success:
            raise LimitCycleError(f'passive joint limit cycle: integration failed ({sol.message})')
        return sol

    # run a few periods of the transient (the map is contracting), then bracket the fixed point
    y = 0.0
    for _ in range(6):
        y = flow(y).y[0, -1]
    gap = lambda y0: flow(y0).y[0, -1] - y0   # noqa: E731
    lo, hi, step = y, y, max(1e-3, 1e-2 * abs(y))
    g_lo = g_hi = gap(y)
    for _ in range(60):
        if g_lo * g_hi <= 0:
            break
        lo, hi = lo - step, hi + step
        g_lo, g_hi = gap(lo), gap(hi)
        step *= 2
    else:
        raise LimitCycleError('passive joint limit cycle: no periodic orbit found by shooting')
    y0 = lo if g_lo == 0 else hi if g_hi == 0 else brentq(gap, lo, hi, xtol=1e-14, rtol=1e-13)
    sol = flow(y0, dense=True)
    return sol.sol(fourier.phases(waypoints) * T)[0]


def simulate_transient(swimmer, alpha1_coefficients, period, cycles=10, alpha2_0=0.0, rtol=1e-10,
                       atol=1e-12, points_per_cycle=200):
    """Integrate the exact passive ODE from alpha2(0) = alpha2_0 (error-controlled DOP853).

    Returns (t, alpha1(t), alpha2(t)).  Used to validate the direct limit-cycle solution and
    for the transient-vs-limit-cycle figures.
    """
    from scipy.integrate import solve_ivp
    c = fourier.validate_coefficients(alpha1_coefficients, 'alpha1')
    T = float(period)

    def rhs(t, y):
        a1, a1p = fourier.evaluate_at(c, t / T)
        return [float(swimmer.passive_alpha2_rate(a1, a1p / T, y[0]))]

    t_eval = np.linspace(0, cycles * T, cycles * points_per_cycle + 1)
    sol = solve_ivp(rhs, (0, cycles * T), [alpha2_0], method='DOP853', rtol=rtol, atol=atol, t_eval=t_eval)
    if not sol.success:
        raise LimitCycleError(f'transient integration failed: {sol.message}')
    a1, _ = fourier.evaluate_at(c, sol.t / T)
    return sol.t, a1, sol.y[0]
