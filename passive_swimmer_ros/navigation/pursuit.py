"""The feedback law: pure pursuit on curvature, one library gait per cycle.

At every cycle boundary the navigator knows the pose of the library's frame (com-mean: the
body's centroid and mean heading; from the simulator's ``pose`` of the base link and the shape)
and picks the library entry for the next cycle.  Each entry, repeated, moves the frame's
boundary positions along a circle: chord c = |g_xy| per cycle in the direction
phi = atan2(g_y, g_x) of the frame, turning by g_theta, so the tangent at the start is
phi - g_theta / 2 and the curvature 2 sin(g_theta / 2) / c (both from the entry's displacement
g in the library frame).  The travel heading is the frame's heading plus the straight entry's
tangent direction.  With the goal at (x, y) in the travel frame and d its distance:

* ahead (x > 0): the arc through the goal has curvature 2 y / d^2 (pure pursuit);
* behind: the sharpest turn towards its side;
* inside the sharpest turning circle on its side (no arc of the library reaches it), enlarged by
  ``margin`` (25 %: a turn sharper or wider than the model predicts must not orbit the goal):
  straight on, until the goal is outside it (then the sharp turn reaches it).

Feedback on the model (``adapt``): after every cycle swum with the same gait as the one before
(no switch: the passive joints near their limit cycle), the entry's chord, tangent and curvature
are replaced by the measured ones, so a body whose stiffness or drag differs from the library's
model steers by what it actually does.

Each entry starts along its own tangent (a turning gait's shape at phase 0 differs from the
straight one's, so its base link points elsewhere), so the desired curvature is computed in each
entry's own travel frame and the entry nearest its own desired curvature is swum (saturated at
+- kappa_max).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class EntryGeometry:
    chord: np.ndarray           # |g_xy| per cycle (library frame)
    tangent: np.ndarray         # tangent direction at the start of a cycle (rad, library frame)
    curvature: np.ndarray       # 2 sin(g_theta / 2) / chord (rad per BL)


def entry_geometry(library) -> EntryGeometry:
    g = np.array([e.g for e in library.entries])
    chord = np.hypot(g[:, 0], g[:, 1])
    tangent = np.arctan2(g[:, 1], g[:, 0]) - 0.5 * g[:, 2]
    return EntryGeometry(chord, tangent, 2 * np.sin(0.5 * g[:, 2]) / np.maximum(chord, 1e-300))


class PurePursuit:
    """The law above for one library; :meth:`choose` gives the entry index for the next cycle."""

    def __init__(self, library, margin: float = 0.25, adapt: bool = True):
        self.library = library
        self.geo = entry_geometry(library)
        self.straight = library.nearest(0.0)
        self.margin = float(margin)
        self.adapt = bool(adapt)
        self._limits()

    def _limits(self):
        k = self.geo.curvature
        self.k_left, self.k_right = float(k.max()), float(k.min())

    def observe(self, i: int, measured) -> None:
        """Feedback on the model: entry i was swum a whole cycle, already settled, and moved the
        frame by ``measured`` (x, y, theta): its chord, tangent and curvature are taken from that.
        """
        if not self.adapt:
            return
        g = np.asarray(measured, float)
        chord = float(np.hypot(g[0], g[1]))
        if not np.all(np.isfinite(g)) or chord <= 0:
            return
        self.geo.chord[i] = chord
        self.geo.tangent[i] = float(np.arctan2(g[1], g[0]) - 0.5 * g[2])
        self.geo.curvature[i] = float(2 * np.sin(0.5 * g[2]) / chord)
        self._limits()

    def travel_heading(self, pose, tangent=None) -> float:
        return float(pose[2] + (self.geo.tangent[self.straight] if tangent is None else tangent))

    def goal_in_travel_frame(self, pose, goal, tangent=None):
        h = self.travel_heading(pose, tangent)
        dx, dy = goal[0] - pose[0], goal[1] - pose[1]
        c, s = math.cos(h), math.sin(h)
        return c * dx + s * dy, -s * dx + c * dy

    def desired_curvature(self, pose, goal, tangent=None) -> float:
        return self._desired(pose, goal, tangent)[0]

    def _desired(self, pose, goal, tangent=None):
        """(curvature, mode): mode 'pursuit' (the arc through the goal), 'sharp' or 'straight'."""
        x, y = self.goal_in_travel_frame(pose, goal, tangent)
        d2 = x * x + y * y
        side = 1.0 if y >= 0 else -1.0
        k_side = self.k_left if side > 0 else self.k_right
        if x > 0:
            kd = 2 * y / max(d2, 1e-300)
            if abs(kd) <= abs(k_side):
                return kd, 'pursuit'
        # beyond the sharpest turn: reachable by the sharp turn unless inside its circle
        R = 1.0 / abs(k_side)
        if math.hypot(x, y - side * R) < R * (1 + self.margin):
            return 0.0, 'straight'
        return k_side, 'sharp'

    def choose(self, pose, goal) -> int:
        """The entry for the next cycle.

        The regime (pursuit, sharpest turn to one side, straight on) is decided in the straight entry's
        travel frame; in the pursuit regime, the entry whose own arc (from its own start tangent)
        passes nearest the goal.
        """
        pose = tuple(float(v) for v in pose[:3])      # Python floats: the same arithmetic as numpy's scalars
        goal = (float(goal[0]), float(goal[1]))
        kd, mode = self._desired(pose, goal)
        k = self.geo.curvature
        if mode == 'straight':
            return self.straight
        if mode == 'sharp':
            return int(np.argmax(k)) if kd > 0 else int(np.argmin(k))
        miss = [abs(ki - self.desired_curvature(pose, goal, tangent))
                for tangent, ki in zip(self.geo.tangent.tolist(), k.tolist())]
        return int(np.argmin(miss))

    def bearing(self, pose, goal) -> float:
        x, y = self.goal_in_travel_frame(pose, goal)
        return math.atan2(y, x)


HORIZON = 4000        # cycles looked ahead by the lookahead law


class Lookahead(PurePursuit):
    """Receding-horizon choice over the library: the entry whose own repeated path reaches the goal first.

    Each entry repeated k times moves the frame by g^k (a regular polygon on its circle, closed form:
    z_k = z_0 + e^{i theta_0} t (1 - e^{i k g_theta}) / (1 - e^{i g_theta}), t = g_x + i g_y).  The
    entry whose boundary positions first come within ``reach`` (0.8 x the goal tolerance) of the goal is
    swum for one cycle, then the choice is made again; if none gets there within HORIZON cycles (close
    to the goal but off to one side; or the model is off), pure pursuit's choice.  It uses the same
    per-entry geometry (and the same feedback on the model, :meth:`observe`) as pure pursuit; it is
    meant for entries whose start tangents differ much (the T-link's by up to 1.1 rad), where pure
    pursuit's arcs mislead (docs/navigation.md has both measured).
    """

    def __init__(self, library, reach=0.025, adapt=True):
        super().__init__(library, adapt=adapt)
        self.reach = float(reach)
        self.periods = np.array([e.period for e in library.entries])

    def choose(self, pose, goal) -> int:
        theta = 2 * np.arcsin(np.clip(0.5 * self.geo.curvature * self.geo.chord, -1, 1))   # g_theta per cycle
        t = self.geo.chord * np.exp(1j * (self.geo.tangent + 0.5 * theta))                    # g_x + i g_y
        k = np.arange(1, HORIZON + 1)[:, None]
        w = np.exp(1j * theta)[None, :]
        with np.errstate(invalid='ignore', divide='ignore'):
            geom = np.where(np.abs(theta) > 1e-12, (1 - w ** k) / (1 - w), k + 0j)
        z = complex(pose[0], pose[1]) + np.exp(1j * pose[2]) * t[None, :] * geom
        d = np.abs(z - complex(goal[0], goal[1]))                                            # (HORIZON, entries)
        hit = d <= self.reach
        first = np.where(hit.any(axis=0), hit.argmax(axis=0), HORIZON)
        time = (first + 1) * self.periods
        if np.any(first < HORIZON):
            return int(np.argmin(np.where(first < HORIZON, time, np.inf)))
        return super().choose(pose, goal)
