"""Truncated Fourier series of a periodic joint trajectory.

Coefficient order (CLI, ROS and JSON): c0, c1, s1, c2, s2, ... for
alpha(t) = c0 + sum_i c_i cos(2 pi i t / T) + s_i sin(2 pi i t / T).
Internally time is the phase tau = t / T in [0, 1): derivatives with a prime are d/dtau.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np


def parse_coefficients(text: str) -> np.ndarray:
    """'0,1,0.5' -> array; raises ValueError with a reason (odd length required: c0 + pairs)."""
    try:
        values = [float(v) for v in str(text).replace(' ', '').split(',') if v != '']
    except ValueError:
        raise ValueError(f'Fourier coefficients must be comma-separated numbers c0,c1,s1,... (got {text!r})')
    return validate_coefficients(values)


def validate_coefficients(values, name: str = 'coefficients') -> np.ndarray:
    c = np.asarray(values, dtype=float).ravel()
    if c.size == 0:
        raise ValueError(f'{name}: need at least c0')
    if c.size % 2 == 0:
        raise ValueError(f'{name}: need an odd count c0,c1,s1,...,cn,sn (got {c.size} values)')
    if not np.all(np.isfinite(c)):
        raise ValueError(f'{name}: values must be finite')
    return c


def order_of(coefficients) -> int:
    return (np.size(coefficients) - 1) // 2


def phases(n: int) -> np.ndarray:
    """n equally spaced phases tau_j = j / n in [0, 1)."""
    return np.arange(n) / n


@lru_cache(maxsize=64)
def _basis(order: int, n: int):
    tau = phases(n)
    k = np.arange(1, order + 1)
    arg = 2 * np.pi * np.outer(tau, k)
    phi = np.zeros((n, 2 * order + 1))
    dphi = np.zeros((n, 2 * order + 1))
    phi[:, 0] = 1.0
    phi[:, 1::2] = np.cos(arg)
    phi[:, 2::2] = np.sin(arg)
    dphi[:, 1::2] = -2 * np.pi * k * np.sin(arg)
    dphi[:, 2::2] = 2 * np.pi * k * np.cos(arg)
    phi.setflags(write=False)
    dphi.setflags(write=False)
    return phi, dphi


def basis(order: int, n: int):
    """Sampling matrices Phi, Phi' (n, 2 order + 1): alpha = Phi c, d alpha / d tau = Phi' c."""
    return _basis(int(order), int(n))


def sample(coefficients, n: int):
    """alpha(tau_j) and d alpha / d tau at n equally spaced phases."""
    c = np.asarray(coefficients, dtype=float)
    phi, dphi = basis(order_of(c), n)
    return c @ phi.T, c @ dphi.T


def evaluate_at(coefficients, tau):
    """alpha and d alpha / d tau at arbitrary phases tau (any shape)."""
    c = np.asarray(coefficients, dtype=float)
    tau = np.asarray(tau, dtype=float)
    k = np.arange(1, order_of(c) + 1)
    arg = 2 * np.pi * tau[..., None] * k
    a = c[0] + np.cos(arg) @ c[1::2] + np.sin(arg) @ c[2::2]
    da = (-2 * np.pi * k * np.sin(arg)) @ c[1::2] + (2 * np.pi * k * np.cos(arg)) @ c[2::2]
    return a, da


def evaluate_at_many(coefficients, tau):
    """Several series at once: coefficients (A, m) -> alpha, d alpha / d tau of shape tau.shape + (A,)."""
    c = np.atleast_2d(np.asarray(coefficients, dtype=float))
    tau = np.asarray(tau, dtype=float)
    k = np.arange(1, order_of(c[0]) + 1)
    arg = 2 * np.pi * tau[..., None] * k
    cs, sn = np.cos(arg), np.sin(arg)
    a = c[:, 0] + cs @ c[:, 1::2].T + sn @ c[:, 2::2].T
    da = (-2 * np.pi * k * sn) @ c[:, 1::2].T + (2 * np.pi * k * cs) @ c[:, 2::2].T
    return a, da


def period_samples(coefficients, period: float, n: int, endpoint: bool = False):
    """(t, alpha, alpha_dot) of drives sampled uniformly over one period: n samples at t = i T / n (and
    t = T with ``endpoint``); coefficients: one series per drive, of any orders (shorter ones padded with
    zero harmonics); alpha, alpha_dot (len(t), drives) in rad and rad/s.
    """
    rows = [np.asarray(c, dtype=float) for c in (coefficients if np.ndim(coefficients[0]) else [coefficients])]
    m = max(r.size for r in rows)
    C = np.stack([np.pad(r, (0, m - r.size)) for r in rows])
    tau = np.arange(int(n) + bool(endpoint)) / int(n)
    a, da = evaluate_at_many(C, tau)
    return tau * float(period), a, da / float(period)


def fit(samples, order: int) -> np.ndarray:
    """Fourier coefficients (c0,c1,s1,...) of equally spaced periodic samples (last axis)."""
    x = np.asarray(samples, dtype=float)
    n = x.shape[-1]
    if 2 * order + 1 > n:
        raise ValueError(f'order {order} needs at least {2 * order + 1} samples (got {n})')
    X = np.fft.rfft(x, axis=-1) / n
    out = np.empty(x.shape[:-1] + (2 * order + 1,))
    out[..., 0] = X[..., 0].real
    out[..., 1::2] = 2 * X[..., 1:order + 1].real
    out[..., 2::2] = -2 * X[..., 1:order + 1].imag
    if 2 * order == n:  # Nyquist term is counted once
        out[..., -2] /= 2
    return out


def time_shift(coefficients, delta) -> np.ndarray:
    """Series of alpha(tau + delta) from those of alpha(tau) (last axis c0, c1, s1, ...): exact."""
    c = np.asarray(coefficients, dtype=float)
    k = np.arange(1, (c.shape[-1] - 1) // 2 + 1)
    b = 2 * np.pi * k * float(delta)
    cb, sb = np.cos(b), np.sin(b)
    out = c.copy()
    out[..., 1::2] = c[..., 1::2] * cb + c[..., 2::2] * sb
    out[..., 2::2] = c[..., 2::2] * cb - c[..., 1::2] * sb
    return out


def to_complex(coefficients) -> np.ndarray:
    """Complex amplitudes z_k = c_k - i s_k (alpha = c0 + Re sum z_k e^{2 pi i k tau}), k = 1..n."""
    c = np.asarray(coefficients, dtype=float)
    return c[..., 1::2] - 1j * c[..., 2::2]


def from_complex(c0, z) -> np.ndarray:
    z = np.asarray(z)
    out = np.empty(z.shape[:-1] + (2 * z.shape[-1] + 1,))
    out[..., 0] = c0
    out[..., 1::2] = z.real
    out[..., 2::2] = -z.imag
    return out


@lru_cache(maxsize=32)
def _diff_matrix(n: int) -> np.ndarray:
    k = np.fft.fftfreq(n, 1.0 / n)
    if n % 2 == 0:
        k[n // 2] = 0.0  # the Nyquist mode has no well-defined real derivative
    eye = np.eye(n)
    D = np.real(np.fft.ifft(2j * np.pi * k[:, None] * np.fft.fft(eye, axis=0), axis=0))
    D.setflags(write=False)
    return D


def diff_matrix(n: int) -> np.ndarray:
    """Spectral d/dtau on n equally spaced periodic samples (real n x n matrix)."""
    return _diff_matrix(int(n))


def spectral_derivative(x) -> np.ndarray:
    """d/dtau of periodic samples along the last axis (spectral)."""
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    k = np.fft.rfftfreq(n, 1.0 / n)
    if n % 2 == 0:
        k[-1] = 0.0
    return np.fft.irfft(2j * np.pi * k * np.fft.rfft(x, axis=-1), n=n, axis=-1)


@lru_cache(maxsize=16)
def _interp_matrix(n: int, m: int) -> np.ndarray:
    order = (n - 1) // 2          # drop an even n's Nyquist mode (not representable as a real series)
    eye = np.eye(n)
    coeffs = fit(eye, order)      # (n, 2 order + 1): coefficients of each unit sample
    phi, _ = basis(order, m)
    F = coeffs @ phi.T            # (n, m)
    F = F.T.copy()
    F.setflags(write=False)
    return F


def interpolation_matrix(n: int, m: int) -> np.ndarray:
    """(m, n) matrix taking n equally spaced periodic samples to m equally spaced phases (spectral)."""
    return _interp_matrix(int(n), int(m))
