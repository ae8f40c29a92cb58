"""Evaluation of one gait: every figure of SPEC section 1, computed exactly.

A gait is the drive alpha1(t) (Fourier coefficients) with period T and either a prescribed
alpha2(t) (fully actuated) or the passive response: the exact nonlinear limit cycle (default)
or the linear transfer-function prediction.  All integrals are over one period on n equally
spaced phases (spectral accuracy for these smooth periodic integrands).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import fourier
from .frames import DEFAULT_FRAME, make_frame
from .passive import TransferFunction, limit_cycle_from_coefficients
from .reconstruction import conjugate, net_displacement

DEFAULT_WAYPOINTS = 128


@dataclass
class GaitEvaluation:
    swimmer: object
    period: float
    frame: str
    alpha1_coefficients: np.ndarray
    alpha2_coefficients: np.ndarray
    passive: bool
    alpha2_model: str                 # 'exact' | 'linear' | 'prescribed'
    displacement: np.ndarray          # (x, y, theta) per cycle in `frame`
    displacement_middle: np.ndarray   # same, middle-link frame
    energy: float                     # integral of r_dot^T M r_dot dt = energy dissipated
    energy_driven_joint: float        # integral of alpha1_dot tau1 dt
    path_length: float
    max_abs_alpha: np.ndarray
    max_abs_torque: np.ndarray        # peak |tau1|, |tau2|
    # sampled cycle (phases tau_j = j/n)
    tau: np.ndarray = field(repr=False)
    r: np.ndarray = field(repr=False)
    r_dot: np.ndarray = field(repr=False)
    torque: np.ndarray = field(repr=False)
    power: np.ndarray = field(repr=False)
    limit_cycle_iterations: int = 0
    alpha2_truncation_rms: float = 0.0

    @property
    def speed(self) -> float:
        return float(np.hypot(*self.displacement[:2]) / self.period)

    @property
    def average_power(self) -> float:
        return self.energy / self.period

    @property
    def direction(self) -> int:
        """+1 / -1: sign of the x displacement (the passive swimmer's direction is set by physics)."""
        return 1 if self.displacement[0] >= 0 else -1

    @property
    def forward_displacement(self) -> float:
        """|g_x|: displacement along the body x axis in the direction the swimmer travels."""
        return float(abs(self.displacement[0]))

    @property
    def efficiency(self) -> float:
        """eta = |g_x| / E (distance per energy, in the swimming direction)."""
        return self.forward_displacement / self.energy if self.energy > 0 else 0.0

    @property
    def lighthill_efficiency(self) -> float:
        """v^2 / P_avg (the paper's form, proportionality factor dropped)."""
        return self.speed ** 2 / self.average_power if self.energy > 0 else 0.0

    @property
    def lighthill_efficiency_normalized(self) -> float:
        """P_ref / P_avg with P_ref the power to drag the straight (r = 0) swimmer along x at v."""
        c_x = float(self.swimmer.rigid_drag()[0, 0])
        return c_x * self.lighthill_efficiency

    def to_dict(self) -> dict:
        d = {
            'swimmer': self.swimmer.kind,
            'stiffness': self.swimmer.stiffness,
            'drag_ratio': self.swimmer.drag_ratio,
            'link_lengths': list(self.swimmer.link_lengths),
            'passive': self.passive,
            'alpha2_model': self.alpha2_model,
            'period': self.period,
            'frequency': 1.0 / self.period,
            'frame': self.frame,
            'alpha1_coefficients': self.alpha1_coefficients.tolist(),
            'alpha2_coefficients': self.alpha2_coefficients.tolist(),
            'displacement': self.displacement.tolist(),
            'displacement_middle': self.displacement_middle.tolist(),
            'direction': self.direction,
            'forward_displacement': self.forward_displacement,
            'speed': self.speed,
            'energy': self.energy,
            'energy_driven_joint': self.energy_driven_joint,
            'average_power': self.average_power,
            'efficiency': self.efficiency,
            'path_length': self.path_length,
            'displacement_per_path_length': self.forward_displacement / self.path_length if self.path_length else 0.0,
            'lighthill_efficiency': self.lighthill_efficiency,
            'lighthill_efficiency_normalized': self.lighthill_efficiency_normalized,
            'max_abs_alpha': self.max_abs_alpha.tolist(),
            'max_abs_torque': self.max_abs_torque.tolist(),
        }
        if self.passive:
            d['limit_cycle_iterations'] = self.limit_cycle_iterations
            d['alpha2_truncation_rms'] = self.alpha2_truncation_rms
        return d


def evaluate_samples(swimmer, period, a1, a1p, a2, a2p, frame=DEFAULT_FRAME):
    """Figures of a gait given as samples (phase derivatives) on n equally spaced phases.

    Returns a dict of arrays; used by evaluate_gait and by the optimizer (batched: leading axes).
    """
    T = np.asarray(period, float)
    r = np.stack([a1, a2], axis=-1)
    rp = np.stack([a1p, a2p], axis=-1)
    geo = swimmer.local(r)
    xi = -np.einsum('...ij,...j->...i', geo.A, rp)
    g_mid = net_displacement(xi)
    f = make_frame(swimmer, frame) if isinstance(frame, str) else frame
    beta0, _ = f.offset(r[..., 0, :])
    g = conjugate(g_mid, beta0)
    tau_p = np.einsum('...ij,...j->...i', geo.M, rp)      # M r' (torque x T)
    p_tau = np.einsum('...i,...i->...', rp, tau_p)        # r'^T M r' (power x T^2)
    energy = p_tau.mean(axis=-1) / T
    energy_1 = (a1p * tau_p[..., 0]).mean(axis=-1) / T
    path = np.sqrt(np.maximum(p_tau, 0)).mean(axis=-1)
    return dict(r=r, rp=rp, g=g, g_mid=g_mid, energy=energy, energy_driven=energy_1, path=path,
                torque=tau_p / T[..., None, None], power=p_tau / T[..., None] ** 2)


def evaluate_gait(swimmer, alpha1_coefficients, period, alpha2_coefficients=None, frame=DEFAULT_FRAME,
                  waypoints=DEFAULT_WAYPOINTS, linear=False) -> GaitEvaluation:
    """Evaluate a gait.  alpha2_coefficients=None means passive (exact limit cycle unless linear)."""
    T = float(period)
    if not np.isfinite(T) or T <= 0:
        raise ValueError(f'period must be > 0 (got {period!r})')
    n = int(waypoints)
    if n < 16:
        raise ValueError(f'waypoints must be >= 16 (got {waypoints})')
    c1 = fourier.validate_coefficients(alpha1_coefficients, 'alpha1')
    n = max(n, 4 * fourier.order_of(c1) + 8)
    a1, a1p = fourier.sample(c1, n)
    iterations, trunc = 0, 0.0
    if alpha2_coefficients is not None:
        c2 = fourier.validate_coefficients(alpha2_coefficients, 'alpha2')
        a2, a2p = fourier.sample(c2, n)
        passive, model = False, 'prescribed'
    elif linear:
        c2 = TransferFunction.of(swimmer).steady_state(c1, T)
        a2, a2p = fourier.sample(c2, n)
        passive, model = True, 'linear'
    else:
        lc = limit_cycle_from_coefficients(swimmer, c1, T, n)
        a2, a2p = lc.alpha2, lc.alpha2_prime
        order = max(fourier.order_of(c1), 1)
        c2 = fourier.fit(a2, order)
        trunc = float(np.sqrt(np.mean((fourier.sample(c2, n)[0] - a2) ** 2)))
        iterations = lc.iterations
        passive, model = True, 'exact'
    fr = make_frame(swimmer, frame)
    out = evaluate_samples(swimmer, T, a1, a1p, a2, a2p, fr)
    torque = out['torque']
    if passive:
        torque = torque.copy()
        torque[:, 1] = -swimmer.stiffness * a2   # the spring's torque on the joint (= (M r_dot)_2)
    return GaitEvaluation(
        swimmer=swimmer, period=T, frame=fr.name, alpha1_coefficients=c1, alpha2_coefficients=c2,
        passive=passive, alpha2_model=model, displacement=out['g'], displacement_middle=out['g_mid'],
        energy=float(out['energy']), energy_driven_joint=float(out['energy_driven']),
        path_length=float(out['path']),
        max_abs_alpha=np.array([np.abs(a1).max(), np.abs(a2).max()]),
        max_abs_torque=np.abs(torque).max(axis=0),
        tau=fourier.phases(n), r=out['r'], r_dot=out['rp'] / T, torque=torque, power=out['power'],
        limit_cycle_iterations=iterations, alpha2_truncation_rms=trunc)
