"""Three-link swimmers under resistive force theory (RFT).

Conventions (SPEC section 1):

* shape r = (alpha1, alpha2), alpha1 = theta2 - theta1, alpha2 = theta3 - theta2;
* body frame of the raw connection: midpoint of the middle link, x along it;
* body velocity xi = (v_x, v_y, omega) = -A(r) r_dot;
* link i feels, in its own frame, the drag wrench  -D_i V_i  with
  D_i = c l_i diag(1, drag_ratio, drag_ratio l_i^2 / 12)   (tangential, lateral, rotation);
* quasi-static: the total wrench on the body is zero.

Everything is vectorised over any leading shape of the input array ``r[..., 2]``.

Derivation used here.  With the body frame instantaneously at the identity, the velocity of
link i (centre p_i, angle theta_i in the body frame) expressed in the link frame is
``V_i = R(-theta_i) [W_i | K_i] [xi; r_dot]`` with ``W_i = [[1,0,-y_i],[0,1,x_i],[0,0,1]]``
and ``K_i = d(x_i, y_i, theta_i)/dr``.  The 5x5 matrix ``Omega = sum_i B_i^T D_i B_i`` is the
RFT Pfaffian: its first three rows, times [xi; r_dot], are the net body-frame wrench
(omega(r) of the paper, ``omega = [Omega_gg, Omega_gr]``).  Then

    A = Omega_gg^-1 Omega_gr,                 M = Omega_rr - Omega_gr^T A

(the power metric is the Schur complement: P = sum_i V_i^T D_i V_i with xi = -A r_dot).
Shape derivatives of A and M are exact (closed-form derivatives of the link kinematics).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SWIMMER_KINDS = ('purcell', 'tlink')
JOINT_NAMES = ('alpha1', 'alpha2')


@dataclass(frozen=True)
class LocalGeometry:
    """A, M at a batch of shapes, optionally with their shape derivatives.

    A: (..., 3, 2); M: (..., 2, 2); dA: (..., 2, 3, 2) with dA[..., m, :, :] = dA/dr_m;
    dM: (..., 2, 2, 2) likewise.  ``omega`` is the full 5x5 Pfaffian (..., 5, 5).
    """

    A: np.ndarray
    M: np.ndarray
    omega: np.ndarray
    dA: np.ndarray | None = None
    dM: np.ndarray | None = None


def _link_kinematics(kind, lengths, r):
    """Link centre poses and their first and second shape derivatives.

    Returns q (..., 3, 3) [link, (x, y, theta)], dq (..., 3, 3, 2) [link, comp, m],
    d2q (..., 3, 3, 2) with d2q[..., m] = d^2 q / dr_m^2 (each link depends on a single joint,
    so mixed second derivatives vanish).
    """
    l1, l2, l3 = lengths
    a1 = r[..., 0]
    a2 = r[..., 1]
    shp = r.shape[:-1]
    q = np.zeros(shp + (3, 3))
    dq = np.zeros(shp + (3, 3, 2))
    d2q = np.zeros(shp + (3, 3, 2))
    c1, s1 = np.cos(a1), np.sin(a1)
    # link 1: h1 = T(-l2/2) R(-alpha1) T(-l1/2)
    q[..., 0, 0] = -l2 / 2 - l1 / 2 * c1
    q[..., 0, 1] = l1 / 2 * s1
    q[..., 0, 2] = -a1
    dq[..., 0, 0, 0] = l1 / 2 * s1
    dq[..., 0, 1, 0] = l1 / 2 * c1
    dq[..., 0, 2, 0] = -1.0
    d2q[..., 0, 0, 0] = l1 / 2 * c1
    d2q[..., 0, 1, 0] = -l1 / 2 * s1
    # link 2 is the body frame: all zeros
    if kind == 'purcell':
        # link 3: h3 = T(l2/2) R(alpha2) T(l3/2)
        c2, s2 = np.cos(a2), np.sin(a2)
        q[..., 2, 0] = l2 / 2 + l3 / 2 * c2
        q[..., 2, 1] = l3 / 2 * s2
        q[..., 2, 2] = a2
        dq[..., 2, 0, 1] = -l3 / 2 * s2
        dq[..., 2, 1, 1] = l3 / 2 * c2
        dq[..., 2, 2, 1] = 1.0
        d2q[..., 2, 0, 1] = -l3 / 2 * c2
        d2q[..., 2, 1, 1] = -l3 / 2 * s2
    else:
        # T-link crossbar pinned at its midpoint: h3 = T(l2/2) R(pi/2 + alpha2)
        q[..., 2, 0] = l2 / 2
        q[..., 2, 2] = np.pi / 2 + a2
        dq[..., 2, 2, 1] = 1.0
    return q, dq, d2q


@dataclass(frozen=True)
class Swimmer:
    """A planar three-link RFT swimmer; alpha1 driven, alpha2 a torsional spring of ``stiffness``."""

    kind: str = 'purcell'
    link_lengths: tuple = (1 / 3, 1 / 3, 1 / 3)
    drag_ratio: float = 2.0
    drag_coefficient: float = 1.0
    stiffness: float = 0.01
    joint_names: tuple = field(default=JOINT_NAMES)

    def __post_init__(self):
        if self.kind not in SWIMMER_KINDS:
            raise ValueError(f"swimmer must be one of {', '.join(SWIMMER_KINDS)} (got {self.kind!r})")
        lengths = tuple(float(v) for v in np.ravel(self.link_lengths))
        if len(lengths) != 3 or not all(np.isfinite(lengths)) or min(lengths) <= 0:
            raise ValueError(f'link_lengths must be three positive numbers (got {self.link_lengths!r})')
        object.__setattr__(self, 'link_lengths', lengths)
        for name, lo in (('drag_ratio', 0.0), ('drag_coefficient', 0.0)):
            v = float(getattr(self, name))
            if not np.isfinite(v) or v <= lo:
                raise ValueError(f'{name} must be > 0 (got {getattr(self, name)!r})')
            object.__setattr__(self, name, v)
        k = float(self.stiffness)
        if not np.isfinite(k) or k <= 0:
            raise ValueError(f'stiffness must be > 0 (got {self.stiffness!r})')
        object.__setattr__(self, 'stiffness', k)

    # ------------------------------------------------------------------ geometry
    @property
    def total_length(self) -> float:
        return float(sum(self.link_lengths))

    def with_stiffness(self, k: float) -> 'Swimmer':
        return Swimmer(self.kind, self.link_lengths, self.drag_ratio, self.drag_coefficient, k)

    def link_poses(self, r) -> np.ndarray:
        """(x, y, theta) of each link centre in the middle-link frame: (..., 3, 3)."""
        r = np.asarray(r, dtype=float)
        return _link_kinematics(self.kind, self.link_lengths, r)[0]

    def local(self, r, derivatives: bool = False) -> LocalGeometry:
        """Pfaffian, local connection and metric (and optionally their shape derivatives)."""
        r = np.asarray(r, dtype=float)
        if r.shape[-1] != 2:
            raise ValueError(f'shapes must have a last axis of length 2 (got {r.shape})')
        q, dq, d2q = _link_kinematics(self.kind, self.link_lengths, r)
        lengths = np.asarray(self.link_lengths)
        c, kr = self.drag_coefficient, self.drag_ratio
        x, y, th = q[..., 0], q[..., 1], q[..., 2]  # (..., 3 links)
        ct, st = np.cos(th), np.sin(th)
        # body-frame drag tensor of each link (translation part), C = c l (t t^T + kr n n^T)
        cl = c * lengths
        C = np.zeros(q.shape[:-1] + (3, 3))
        C[..., 0, 0] = cl * (ct * ct + kr * st * st)
        C[..., 1, 1] = cl * (st * st + kr * ct * ct)
        C[..., 0, 1] = C[..., 1, 0] = cl * (1 - kr) * ct * st
        C[..., 2, 2] = c * kr * lengths ** 3 / 12
        # B = [W | K] (before the rotation into the link frame, absorbed in C)
        B = np.zeros(q.shape[:-1] + (3, 5))
        B[..., 0, 0] = 1.0
        B[..., 1, 1] = 1.0
        B[..., 2, 2] = 1.0
        B[..., 0, 2] = -y
        B[..., 1, 2] = x
        B[..., :, 3:] = dq
        CB = C @ B
        omega = np.einsum('...lij,...lik->...jk', B, CB)  # sum over links of B^T C B
        w_gg = omega[..., :3, :3]
        w_gr = omega[..., :3, 3:]
        w_rr = omega[..., 3:, 3:]
        A = np.linalg.solve(w_gg, w_gr)
        M = w_rr - np.swapaxes(w_gr, -1, -2) @ A
        M = 0.5 * (M + np.swapaxes(M, -1, -2))
        if not derivatives:
            return LocalGeometry(A=A, M=M, omega=omega)
        dA = np.empty(r.shape[:-1] + (2, 3, 2))
        dM = np.empty(r.shape[:-1] + (2, 2, 2))
        for m in range(2):
            dth = dq[..., 2, m]  # (..., links)
            dC = np.zeros_like(C)
            # d/dtheta of c l (t t^T + kr n n^T) = c l (1 - kr) (n t^T + t n^T)
            f = cl * (1 - kr) * dth
            dC[..., 0, 0] = -2 * f * ct * st
            dC[..., 1, 1] = 2 * f * ct * st
            dC[..., 0, 1] = dC[..., 1, 0] = f * (ct * ct - st * st)
            dB = np.zeros_like(B)
            dB[..., 0, 2] = -dq[..., 1, m]
            dB[..., 1, 2] = dq[..., 0, m]
            dB[..., :, 3 + m] = d2q[..., :, m]
            half = np.einsum('...lij,...lik->...jk', dB, CB)  # sum dB^T C B
            domega = half + np.swapaxes(half, -1, -2) + np.einsum('...lij,...lik->...jk', B, dC @ B)
            dgg = domega[..., :3, :3]
            dgr = domega[..., :3, 3:]
            drr = domega[..., 3:, 3:]
            dAm = np.linalg.solve(w_gg, dgr - dgg @ A)
            dMm = drr - np.swapaxes(dgr, -1, -2) @ A - np.swapaxes(w_gr, -1, -2) @ dAm
            dA[..., m, :, :] = dAm
            dM[..., m, :, :] = 0.5 * (dMm + np.swapaxes(dMm, -1, -2))
        return LocalGeometry(A=A, M=M, omega=omega, dA=dA, dM=dM)

    def connection(self, r) -> np.ndarray:
        """Local connection A(r): (..., 3, 2), rows (x, y, theta); xi = -A r_dot."""
        return self.local(r).A

    def metric(self, r) -> np.ndarray:
        """Power metric M(r): (..., 2, 2); tau = M r_dot, P = r_dot^T M r_dot."""
        return self.local(r).M

    def pfaffian(self, r) -> np.ndarray:
        """RFT Pfaffian omega(r) = [omega_g | omega_r]: (..., 3, 5); wrench = omega [xi; r_dot]."""
        return self.local(r).omega[..., :3, :]

    def body_velocity(self, r, r_dot) -> np.ndarray:
        """xi = -A(r) r_dot: (..., 3)."""
        A = self.connection(r)
        return -np.einsum('...ij,...j->...i', A, np.asarray(r_dot, dtype=float))

    def torques(self, r, r_dot) -> np.ndarray:
        """Joint torques tau = M(r) r_dot: (..., 2)."""
        M = self.metric(r)
        return np.einsum('...ij,...j->...i', M, np.asarray(r_dot, dtype=float))

    def passive_alpha2_rate(self, alpha1, alpha1_dot, alpha2):
        """Exact passive-joint dynamics: alpha2_dot = -(k alpha2 + M21 alpha1_dot) / M22."""
        alpha1, alpha1_dot, alpha2 = np.broadcast_arrays(
            np.asarray(alpha1, float), np.asarray(alpha1_dot, float), np.asarray(alpha2, float))
        M = self.metric(np.stack([alpha1, alpha2], axis=-1))
        return -(self.stiffness * alpha2 + M[..., 1, 0] * alpha1_dot) / M[..., 1, 1]

    def rigid_drag(self, r=(0.0, 0.0)) -> np.ndarray:
        """Drag matrix of the swimmer frozen in shape r, moved rigidly (3x3, body frame)."""
        return self.local(np.asarray(r, float)).omega[..., :3, :3]

    def describe(self) -> dict:
        return {'swimmer': self.kind, 'link_lengths': list(self.link_lengths),
                'drag_ratio': self.drag_ratio, 'drag_coefficient': self.drag_coefficient,
                'stiffness': self.stiffness}


def make_swimmer(kind: str = 'purcell', link_lengths=(1 / 3, 1 / 3, 1 / 3), drag_ratio: float = 2.0,
                 drag_coefficient: float = 1.0, stiffness: float = 0.01) -> Swimmer:
    """Build a swimmer, raising ValueError with a reason for a bad definition."""
    if isinstance(kind, str):
        kind = kind.strip().lower().replace('-', '').replace('_', '')
        kind = {'tlink': 'tlink', 't': 'tlink', 'purcell': 'purcell'}.get(kind, kind)
    return Swimmer(kind, link_lengths, drag_ratio, drag_coefficient, stiffness)
