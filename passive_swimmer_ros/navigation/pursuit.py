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

Feedback on the model (``adapt``): after a cycle swum with the same gait as the one before and
already settled (:func:`settled`: it agrees with the cycle before, the passive joints on their limit
cycle), the entry's chord, tangent and curvature are replaced by the measured ones, so a body whose
stiffness or drag differs from the library's model steers by what it actually does.

Each entry starts along its own tangent (a turning gait's shape at phase 0 differs from the
straight one's, so its base link points elsewhere), so the desired curvature is computed in each
entry's own travel frame and the entry nearest its own desired curvature is swum (saturated at
+- kappa_max).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..physics.reconstruction import se2_between, se2_compose, se2_inverse


@dataclass
class EntryGeometry:
    chord: np.ndarray           # |g_xy| per cycle (library frame)
    tangent: np.ndarray         # tangent direction at the start of a cycle (rad, library frame)
    curvature: np.ndarray       # 2 sin(g_theta / 2) / chord (rad per BL)


def arc_geometry(g):
    """(chord, tangent, curvature) of frame displacements per cycle g (..., 3): |g_xy|, the direction of
    travel at the cycle's start (rad) and 2 sin(g_theta / 2) / chord (rad per BL).
    """
    g = np.asarray(g, float)
    chord = np.hypot(g[..., 0], g[..., 1])
    tangent = np.arctan2(g[..., 1], g[..., 0]) - 0.5 * g[..., 2]
    return chord, tangent, 2 * np.sin(0.5 * g[..., 2]) / np.maximum(chord, 1e-300)


def entry_geometry(library) -> EntryGeometry:
    return EntryGeometry(*arc_geometry([e.g for e in library.entries]))


SETTLED = (1e-5, 1e-4)        # BL, rad: a cycle this close to the entry's g is on its limit cycle
SETTLE_CYCLES = 40            # at most this many cycles swum to find a switch's offset
_OFFSETS = {}                 # id(library) -> (library, {running entry: (entries, 3) offsets})


def switch_offsets(library, running: int) -> np.ndarray:
    """(entries, 3): per entry j the pose, in the library frame at the running entry's cycle boundary, that
    entry j's repeated path (its polygon g_j^k) starts from once the switch to it has settled.

    A switch is not on j's limit cycle: the driven joints blend into j over half its period, the passive
    joints relax onto j's cycle over several cycles (the T-link's by ~0.55x per cycle), and the frame (the
    body's centroid and mean heading) moves with the mean shape, which differs from gait to gait (the
    T-link's frame turns by ~0.1 rad in the cycle from the sharpest turn to the straight gait, where the
    straight gait's own cycle turns by 0).  So the library's model (library.swimmer(), the cycle solver)
    swims the switch from the running entry's limit cycle at phase 0 to j until its cycle is j's within
    SETTLED (n cycles, at most SETTLE_CYCLES), and the offset is D_n g_j^-n (D_n: the frame's displacement
    over those n cycles): after them the frame is where j's polygon from the offset puts it.  The running
    entry's own offset is 0.  Stored in the library (``library.switch_offsets``, the shipped ones and
    every ``passive-swimmer library`` build); otherwise swum once per library and running entry (n ~ 5-20
    cycles of ~1 ms per entry: ~0.2 s for the T-link's 17).
    """
    stored = getattr(library, 'switch_offsets', None)
    if stored is not None:
        return np.asarray(stored[int(running)], float)
    lib_offsets = _OFFSETS.get(id(library))
    if lib_offsets is None or lib_offsets[0] is not library:
        if len(_OFFSETS) >= 8:
            _OFFSETS.pop(next(iter(_OFFSETS)))
        lib_offsets = _OFFSETS[id(library)] = (library, {})
    table = lib_offsets[1]
    if running not in table:
        table[running] = swum_offsets(library, running)
    return table[running]


def swum_offsets(library, running: int) -> np.ndarray:
    """(entries, 3): :func:`switch_offsets` from ``running``, swum on the library's model."""
    from .swim import SwitchingSwim
    model = library.swimmer()
    out = np.zeros((len(library.entries), 3))
    for j, e in enumerate(library.entries):
        if j == running:
            continue
        swim = SwitchingSwim(model, library, running)
        start = swim.frame_pose.copy()
        g = np.asarray(e.g, float)
        back = np.zeros(3)                  # g_j^-n
        for _ in range(SETTLE_CYCLES):
            m = swim.cycle(j).measured
            back = se2_compose(se2_inverse(g), back)
            if np.hypot(*(m[:2] - g[:2])) <= SETTLED[0] and abs(m[2] - g[2]) <= SETTLED[1]:
                break
        out[j] = se2_compose(se2_between(start, swim.frame_pose), back)
    return out


def offset_table(library) -> np.ndarray:
    """(entries, entries, 3): :func:`swum_offsets` from every entry (what a library stores)."""
    return np.stack([swum_offsets(library, i) for i in range(len(library.entries))])


SETTLE_CHANGE = 0.01          # observe a cycle only if it differs from the one before by less (see settled())


def settled(previous, measured, kappa_max, change=SETTLE_CHANGE) -> bool:
    """Are two consecutive cycles of one entry (``previous``, ``measured``: frame displacements x, y, theta)
    already on its limit cycle, as far as the law's geometry sees it?  Chord and curvature agree to ``change``
    (relative; the curvature relative to ``kappa_max``), the start tangent to ``change`` rad.

    After a switch the passive joints relax onto the new cycle geometrically: the Purcell swimmer's by ~0.07x
    per cycle, the T-link's by only ~0.55x, so the T-link's second cycle after a switch still turns ~25 %
    less than its limit cycle (entry -5.9 rad/BL after -6.9: -0.0108 rad against -0.014), and a curvature
    taken from it makes the lookahead's polygons miss the goal they hit the cycle before.
    """
    a, b = np.asarray(previous, float), np.asarray(measured, float)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return False
    (ca, ta, ka), (cb, tb, kb) = (map(float, arc_geometry(v)) for v in (a, b))
    if min(ca, cb) <= 0:
        return False
    return (abs(cb - ca) <= change * max(ca, cb) and abs(kb - ka) <= change * abs(kappa_max)
            and abs(math.remainder(tb - ta, 2 * math.pi)) <= change)


class PurePursuit:
    """The law above for one library; :meth:`choose` gives the entry index for the next cycle.

    ``switch``: each entry's path is predicted from the pose it starts from after the switch to it
    (:func:`switch_offsets`, given the running entry), not from the boundary pose itself.
    """

    def __init__(self, library, margin: float = 0.25, adapt: bool = True, switch: bool = False):
        self.library = library
        self.geo = entry_geometry(library)
        self.straight = library.nearest(0.0)
        self.margin = float(margin)
        self.adapt = bool(adapt)
        self.switch = bool(switch)
        self._limits()

    def start_poses(self, pose, running=None) -> np.ndarray:
        """(entries, 3): the pose each entry's repeated path starts from, at the boundary pose ``pose`` with
        entry ``running`` swum in the cycle before (None: unknown, every entry from ``pose``).
        """
        pose = np.asarray(pose[:3], float)
        if not self.switch or running is None:
            return np.tile(pose, (len(self.library.entries), 1))
        return se2_compose(pose, switch_offsets(self.library, int(running)))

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
        if not np.all(np.isfinite(g)):
            return
        chord, tangent, curvature = arc_geometry(g)
        if chord <= 0:
            return
        self.geo.chord[i], self.geo.tangent[i], self.geo.curvature[i] = chord, tangent, curvature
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

    def choose(self, pose, goal, running=None) -> int:
        """The entry for the next cycle (``running``: the entry swum in the cycle before, if known).

        The regime (pursuit, sharpest turn to one side, straight on) is decided in the straight entry's
        travel frame; in the pursuit regime, the entry whose own arc (from its own start tangent)
        passes nearest the goal.
        """
        return self._choose(self.start_poses(pose, running), goal)

    def _choose(self, starts, goal, through_goal=False) -> int:
        """:meth:`choose` with each entry's path from its own start pose (a row of ``starts``).

        ``through_goal``: in the pursuit regime every entry is compared with the arc through the goal in its
        own travel frame (:meth:`arc_curvature`), also where that frame sees the goal a little behind
        (otherwise the sharpest turn is its desired curvature there).
        """
        starts = [tuple(p) for p in np.asarray(starts, float).tolist()]    # Python floats
        goal = (float(goal[0]), float(goal[1]))
        kd, mode = self._desired(starts[self.straight], goal)
        k = self.geo.curvature
        if mode == 'straight':
            return self.straight
        if mode == 'sharp':
            return int(np.argmax(k)) if kd > 0 else int(np.argmin(k))
        desired = self.arc_curvature if through_goal else self.desired_curvature
        miss = [abs(ki - desired(p, goal, tangent))
                for p, tangent, ki in zip(starts, self.geo.tangent.tolist(), k.tolist())]
        return int(np.argmin(miss))

    def arc_curvature(self, pose, goal, tangent=None) -> float:
        """2 y / d^2: the curvature of the arc from ``pose`` along ``tangent`` through the goal, for a goal
        ahead or behind that travel frame.
        """
        x, y = self.goal_in_travel_frame(pose, goal, tangent)
        return 2 * y / max(x * x + y * y, 1e-300)

    def bearing(self, pose, goal) -> float:
        x, y = self.goal_in_travel_frame(pose, goal)
        return math.atan2(y, x)

    def lower_bound(self, pose, goal) -> float:
        """Distance over the top speed plus the bearing over the fastest turn rate (s; the bench's yardstick)."""
        d = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        return d / self.library.top_speed + abs(self.bearing(pose, goal)) / self.library.max_turn_rate


HORIZON = 4000        # cycles looked ahead by the lookahead law
PATIENCE = 2.0        # a polygon reaching the goal later than this x the lower bound is a detour (pure pursuit instead)
STRAIGHT = 1e-9       # rad per cycle: an entry turning less is a straight line to the lookahead


def first_hits(starts, geo: EntryGeometry, goal, reach: float) -> np.ndarray:
    """Per entry, the first k - 1 (k = 1 .. HORIZON) at which its polygon from ``starts`` (entries, 3)
    comes within ``reach`` of ``goal``; HORIZON where it does not.

    Entry j turning by theta_j per cycle moves the frame along z_k = c + u w^k (w = e^{i theta}: a
    regular polygon on the circle of centre c and radius |u|), so with the goal at distance d_c from
    c, |z_k - goal|^2 = (|u| - d_c)^2 + 4 |u| d_c sin^2(phi_k / 2), phi_k = phi_1 + (k - 1) theta the
    angle at c between the vertex and the goal (stable for wide circles).  The vertex is within reach
    where |phi_k| <= beta (mod 2 pi), so the first hit is where phi_k first crosses into that window,
    closed form, when a step theta cannot jump over it (|theta| <= 2 beta); otherwise every vertex is
    tested.  An entry turning less than STRAIGHT per cycle is the straight line z_k = z_0 + k e^{i theta_0} t
    (a quadratic in k).  Measured on the T-link's 17 entries x 4000 cycles: 0.1 ms against 18 ms for the
    complex powers w^k vertex by vertex (test/test_navigation.py checks them equal).
    """
    theta = 2 * np.arcsin(np.clip(0.5 * geo.curvature * geo.chord, -1, 1))     # g_theta per cycle
    t = geo.chord * np.exp(1j * (geo.tangent + 0.5 * theta))                      # g_x + i g_y
    z0 = starts[:, 0] + 1j * starts[:, 1]
    e0t = np.exp(1j * starts[:, 2]) * t
    G = complex(goal[0], goal[1])
    r2 = reach * reach
    first = np.full(len(theta), float(HORIZON + 1))                             # k; HORIZON + 1: none
    turning = np.abs(theta) > STRAIGHT
    with np.errstate(invalid='ignore', divide='ignore'):
        # straight entries: |a + k v|^2 <= r^2 between the roots of a quadratic in k
        a, v = z0 - G, e0t
        vv, b = np.abs(v) ** 2, (a * np.conj(v)).real
        disc = b * b - vv * (np.abs(a) ** 2 - r2)
        lo_k = np.maximum(1.0, np.ceil((-b - np.sqrt(disc)) / vv))
        ok = ~turning & (disc >= 0) & (lo_k <= (-b + np.sqrt(disc)) / vv)
        first[ok] = lo_k[ok]
        # turning entries: the window |phi| <= beta on the circle
        w = np.exp(1j * np.where(turning, theta, 1.0))
        u = -e0t / (1 - w)                                                     # z_k = c + u w^k
        D = G - (z0 - u)
        rho, dc = np.abs(u), np.abs(D)
        s2 = (r2 - (rho - dc) ** 2) / (4 * rho * dc)
        beta = 2 * np.arcsin(np.sqrt(np.clip(s2, 0.0, 1.0)))
        sign = np.sign(theta)
        p = np.mod(sign * (np.angle(u) - np.angle(D) + theta) + np.pi, 2 * np.pi) - np.pi   # phi_1, turning > 0
        step = np.abs(theta)
        k = np.where(np.abs(p) <= beta, 1.0, 1.0 + np.ceil(np.mod(-beta - p, 2 * np.pi) / step))
        closed = turning & (s2 >= 0) & (step <= 2 * beta)
        first[closed] = np.where(s2[closed] >= 1, 1.0, k[closed])
        skip = turning & (s2 >= 0) & ~closed                                   # narrow windows: vertex by vertex
        if skip.any():
            kk = np.arange(1, HORIZON + 1, dtype=float)[:, None]
            phi = (np.angle(u[skip]) - np.angle(D[skip]))[None, :] + kk * theta[skip][None, :]
            hit = (rho[skip] - dc[skip]) ** 2 + 4 * rho[skip] * dc[skip] * np.sin(0.5 * phi) ** 2 <= r2
            first[skip] = np.where(hit.any(axis=0), hit.argmax(axis=0) + 1.0, HORIZON + 1.0)
    first = np.where(first <= HORIZON, first, HORIZON + 1.0)
    return (first - 1).astype(int)


class Lookahead(PurePursuit):
    """Receding-horizon choice over the library: the entry whose own repeated path reaches the goal first.

    Each entry repeated k times moves the frame by g^k (a regular polygon on its circle, closed form:
    z_k = z_0 + e^{i theta_0} t (1 - e^{i k g_theta}) / (1 - e^{i g_theta}), t = g_x + i g_y).  The
    entry whose boundary positions first come within ``reach`` (0.8 x the goal tolerance) of the goal is
    swum for one cycle, then the choice is made again; if none gets there within HORIZON cycles (close
    to the goal but off to one side; or the model is off), or the first only later than ``patience`` x
    :meth:`lower_bound` (a circle wide round to a goal behind: turning first is faster), pure pursuit's
    choice, each entry against the arc through the goal in its own frame.  Given the entry
    swum in the cycle before (``running``), every other entry's polygon starts from where the switch
    to it settles (:func:`switch_offsets`), pure pursuit's arcs too: without it the T-link's polygons
    after a switch start ~0.1 rad off (its gaits' mean shapes differ), the entry chosen is not the one
    whose path the law predicted, and the choice can flip every cycle (docs/navigation.md).  It uses the same
    per-entry geometry (and the same feedback on the model, :meth:`observe`) as pure pursuit; it is
    meant for entries whose start tangents differ much (the T-link's by up to 1.1 rad), where pure
    pursuit's arcs mislead (docs/navigation.md has both measured).
    """

    def __init__(self, library, reach=0.025, adapt=True, switch=True, patience=PATIENCE):
        super().__init__(library, adapt=adapt, switch=switch)
        self.reach = float(reach)
        self.patience = None if patience is None else float(patience)
        self.periods = np.array([e.period for e in library.entries])

    def choose(self, pose, goal, running=None) -> int:
        starts = self.start_poses(pose, running)
        first = first_hits(starts, self.geo, goal, self.reach)
        time = np.where(first < HORIZON, (first + 1) * self.periods, np.inf)
        if np.isfinite(time).any() and (self.patience is None or time.min() <= self.patience * self.lower_bound(
                starts[self.straight], goal)):
            return int(np.argmin(time))
        return self._choose(starts, goal, through_goal=True)
