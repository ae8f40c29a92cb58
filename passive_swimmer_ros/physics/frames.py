"""Body frames: where the swimmer's position is attached.

A frame is a shape-dependent offset beta(r) in SE(2) from the middle-link frame:
g_frame = g_middle * beta(r).  Then (ξ = -A r_dot in each frame)

    A_frame = Ad_{beta^-1} A_middle - J_beta,   J_beta = [R(-beta_theta) d(beta_x, beta_y)/dr ; d beta_theta/dr]

(for a chain of even N the raw connection is in the base link's frame, Swimmer.base_link)

and the constraint curvature transforms covariantly, D(-A_frame)(r) = Ad_{beta(r)^-1} D(-A_middle)(r).

Every chain has ``com-mean``; ``middle`` needs an odd number of links (the raw connection's base
link is then the middle link); ``min-perturbation`` needs a 2-D shape space (three links).

* ``middle``: beta = 0.
* ``com-mean``: length-weighted centroid of the link centres and length-weighted mean link
  rotation, measured from the reference (r = 0) configuration (so for the T-link the constant
  pi/2 of the crossbar does not rotate the frame; for Purcell this is exactly the mean angle).
* ``min-perturbation``: Hatton's minimum-perturbation coordinates, the coupled least-squares
  solve of physics/min_perturbation.py on a grid over [-extent, extent]^2: beta_theta minimises
  the integral of |A_theta - grad beta_theta|^2, then the translation minimises that of the
  rotated translational rows INCLUDING the term J b (A_theta - grad beta_theta) from carrying
  the origin offset b around under the residual rotation (the minimiser fixes b; beta_theta(0) = 0).
  beta is interpolated with bicubic splines; shapes outside the grid raise ValueError.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

FRAMES = ('middle', 'com-mean', 'min-perturbation')
DEFAULT_FRAME = 'com-mean'
MIN_PERTURBATION_EXTENT = 2.6
MIN_PERTURBATION_POINTS = 101


def adjoint_inverse(beta):
    """Ad_{beta^-1} as (..., 3, 3) matrices acting on (v_x, v_y, omega)."""
    beta = np.asarray(beta, float)
    x, y, th = beta[..., 0], beta[..., 1], beta[..., 2]
    c, s = np.cos(th), np.sin(th)
    # beta^-1 = (p', -th) with p' = -R(-th) p
    px = -(c * x + s * y)
    py = s * x - c * y
    Ad = np.zeros(beta.shape[:-1] + (3, 3))
    Ad[..., 0, 0] = c
    Ad[..., 0, 1] = s
    Ad[..., 1, 0] = -s
    Ad[..., 1, 1] = c
    Ad[..., 0, 2] = py
    Ad[..., 1, 2] = -px
    Ad[..., 2, 2] = 1.0
    return Ad


def transform_connection(A, beta, dbeta):
    """A_frame = Ad_{beta^-1} A - J_beta.  A (..., 3, 2), beta (..., 3), dbeta (..., 3, 2)."""
    th = np.asarray(beta)[..., 2]
    c, s = np.cos(th), np.sin(th)
    J = np.empty_like(dbeta)
    J[..., 0, :] = c[..., None] * dbeta[..., 0, :] + s[..., None] * dbeta[..., 1, :]
    J[..., 1, :] = -s[..., None] * dbeta[..., 0, :] + c[..., None] * dbeta[..., 1, :]
    J[..., 2, :] = dbeta[..., 2, :]
    return adjoint_inverse(beta) @ A - J


class BodyFrame:
    """Base: the middle-link frame (beta = 0)."""

    name = 'middle'

    def __init__(self, swimmer):
        self.swimmer = swimmer

    def offset(self, r):
        """beta(r) (..., 3) and d beta / dr (..., 3, N-1)."""
        r = np.asarray(r, float)
        return np.zeros(r.shape[:-1] + (3,)), np.zeros(r.shape[:-1] + (3, r.shape[-1]))

    def pose_offset(self, r):
        """beta(r) (..., 3) alone (offset without its derivative)."""
        return self.offset(r)[0]

    def connection(self, r, A_middle=None):
        r = np.asarray(r, float)
        if A_middle is None:
            A_middle = self.swimmer.connection(r)
        beta, dbeta = self.offset(r)
        return transform_connection(A_middle, beta, dbeta)


class ComMeanFrame(BodyFrame):
    name = 'com-mean'

    def offset(self, r):
        sw = self.swimmer
        r = np.asarray(r, float)
        q, dq, _ = sw.link_kinematics(r, order=1)
        w, heading0 = _com_weights(sw)
        beta = np.einsum('l,...lc->...c', w, q)
        beta[..., 2] -= heading0
        dbeta = np.einsum('l,...lcm->...cm', w, dq)
        return beta, dbeta

    def pose_offset(self, r):
        q = self.swimmer.link_kinematics(np.asarray(r, float), order=0)[0]
        w, heading0 = _com_weights(self.swimmer)
        beta = np.einsum('l,...lc->...c', w, q)
        beta[..., 2] -= heading0
        return beta


@lru_cache(maxsize=256)
def _com_weights(swimmer):
    """Link weights l_i / sum l of the com-mean frame and its mean link heading at r = 0."""
    q0, _, _ = swimmer.link_kinematics(np.zeros(swimmer.joint_count), order=0)
    w = np.asarray(swimmer.link_lengths) / swimmer.total_length
    w.setflags(write=False)
    return w, w @ q0[:, 2]


class MinPerturbationFrame(BodyFrame):
    name = 'min-perturbation'

    def __init__(self, swimmer, extent=MIN_PERTURBATION_EXTENT, points=MIN_PERTURBATION_POINTS):
        super().__init__(swimmer)
        self.extent = float(extent)
        self.points = int(points)
        self.grid, self._splines = _min_perturbation_splines(swimmer, self.extent, self.points)

    def offset(self, r):
        r = np.asarray(r, float)
        if np.any(np.abs(r) > self.extent + 1e-9):
            raise ValueError(f'min-perturbation frame is defined on |alpha| <= {self.extent} rad '
                             f'(shape {np.abs(r).max():.3f} rad is outside)')
        a1 = r[..., 0].ravel()
        a2 = r[..., 1].ravel()
        beta = np.empty(r.shape[:-1] + (3,))
        dbeta = np.empty(r.shape[:-1] + (3, 2))
        for c, spl in enumerate(self._splines):
            beta[..., c] = spl.ev(a1, a2).reshape(r.shape[:-1])
            dbeta[..., c, 0] = spl.ev(a1, a2, dx=1).reshape(r.shape[:-1])
            dbeta[..., c, 1] = spl.ev(a1, a2, dy=1).reshape(r.shape[:-1])
        return beta, dbeta


@lru_cache(maxsize=16)
def _min_perturbation_splines(swimmer, extent, points):
    """Bicubic splines of the coupled minimum-perturbation offset (physics/min_perturbation.py)."""
    from scipy.interpolate import RectBivariateSpline
    from .min_perturbation import solve
    g, beta = solve(swimmer, extent, points)
    return g, tuple(RectBivariateSpline(g, g, beta[..., c], kx=3, ky=3) for c in range(3))


_FRAME_CLASSES = {'middle': BodyFrame, 'com-mean': ComMeanFrame, 'min-perturbation': MinPerturbationFrame}


def check_frame(name: str) -> str:
    key = str(name).strip().lower().replace('_', '-')
    key = {'com': 'com-mean', 'commean': 'com-mean', 'body-averaged': 'com-mean',
           'minperturbation': 'min-perturbation', 'min-pert': 'min-perturbation',
           'link': 'middle'}.get(key, key)
    if key not in _FRAME_CLASSES:
        raise ValueError(f"frame must be one of {', '.join(FRAMES)} (got {name!r})")
    return key


def frame_error(swimmer, name: str) -> str | None:
    """Why the named frame does not exist for this swimmer (docs/conventions.md), or None."""
    key = check_frame(name)
    n = swimmer.link_count
    if key == 'middle' and n % 2 == 0:
        return (f'frame middle needs an odd number of links (this swimmer has {n}); use com-mean')
    if key == 'min-perturbation' and swimmer.joint_count != 2:
        return (f'frame min-perturbation is defined for 2-D shape spaces only (this swimmer has '
                f'{swimmer.joint_count} joints); use com-mean')
    return None


def make_frame(swimmer, name: str = DEFAULT_FRAME) -> BodyFrame:
    """The named body frame of a swimmer; ValueError if it does not exist for it (docs/conventions.md)."""
    err = frame_error(swimmer, name)
    if err:
        raise ValueError(err)
    return _FRAME_CLASSES[check_frame(name)](swimmer)
