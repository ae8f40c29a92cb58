"""A swimmer's gait library: its speed-optimal turning gaits over curvature, stored as data.

For curvatures kappa in [-kappa_max, kappa_max] (rad per body length travelled, in the library's
frame, com-mean by default) each entry holds the speed-optimal passive gait at the library's power
budget (the straight speed optimum's average power: every gait of the family is paid the same),
its drives' Fourier coefficients and period, and what it does per cycle: speed, average power,
energy, the displacement g per cycle in the library frame and in the base-link frame (the frame
of the simulator's ``pose``), and the passive joints' angles at phase 0 on the limit cycle.

``kappa_max`` is the curvature of the gait of the largest turn rate g_theta / T at the budget
(optimize_turn_rate): sharper curves exist, but they turn the heading more slowly, so no
time-optimal manoeuvre uses them; the library records how the speed falls beyond it
(``sharper``).  The family is built by continuation from the straight optimum (each gait the
start of the next) on kappa > 0 and, the same way, on kappa < 0.  By mirror symmetry (every joint
angle negated: y -> -y, g -> (g_x, -g_y, -g_theta)) the kappa < 0 half is the mirror image of the
kappa > 0 half started half a period later (:func:`mirror_drives`), to the ~1 % by which that
later start moves the frame origin on the body (the speed of a turning gait is its origin's);
test_navigation.py checks it.

Interpolation (:meth:`GaitLibrary.gait_at`): coefficients and log-period linear in kappa between
neighbouring entries (the continuation keeps neighbours close: no phase jumps).
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..physics import fourier
from ..physics.definition import resolve_swimmer
from ..physics.frames import DEFAULT_FRAME, make_frame
from ..physics.gait import evaluate_chain

FORMAT = 'passive_swimmer_ros/gait_library'
VERSION = 1
DEFAULT_POINTS = 9          # entries on kappa in [0, kappa_max] (the same number mirrored below 0)
EVALUATION_WAYPOINTS = 128


@dataclass
class LibraryEntry:
    kappa: float                      # curvature asked for (= the achieved one to 1e-6)
    period: float
    drives: dict                      # {joint (1-based): np.ndarray series}
    speed: float                      # |g_xy| / T in the library frame
    power: float                      # average power
    energy: float                     # per cycle
    g: np.ndarray                     # per cycle, library frame
    g_base: np.ndarray                # per cycle, base-link frame (the simulator's pose)
    passive_start: np.ndarray         # passive joints' angles at phase 0 on the limit cycle
    start_shape: np.ndarray           # every joint at phase 0

    @property
    def turn_rate(self) -> float:
        return float(self.g[2] / self.period)

    def coefficient_matrix(self) -> np.ndarray:
        return np.stack([np.asarray(self.drives[k], float) for k in sorted(self.drives)])

    def to_dict(self) -> dict:
        return {'kappa': self.kappa, 'period': self.period,
                'drives': {str(k): np.asarray(v, float).tolist() for k, v in sorted(self.drives.items())},
                'speed': self.speed, 'power': self.power, 'energy': self.energy, 'turn_rate': self.turn_rate,
                'g': [float(v) for v in self.g], 'g_base': [float(v) for v in self.g_base],
                'passive_start': [float(v) for v in self.passive_start],
                'start_shape': [float(v) for v in self.start_shape]}

    @classmethod
    def from_dict(cls, d) -> 'LibraryEntry':
        return cls(float(d['kappa']), float(d['period']),
                   {int(k): np.asarray(v, float) for k, v in d['drives'].items()}, float(d['speed']),
                   float(d['power']), float(d['energy']), np.asarray(d['g'], float), np.asarray(d['g_base'], float),
                   np.asarray(d['passive_start'], float), np.asarray(d['start_shape'], float))


def entry_of(swimmer, drives, period, kappa, frame=DEFAULT_FRAME, waypoints=EVALUATION_WAYPOINTS) -> LibraryEntry:
    """A library entry from the exact evaluation of a gait (evaluate_chain in the library frame)."""
    ev = evaluate_chain(swimmer, drives, period, frame=frame, waypoints=waypoints)
    return LibraryEntry(float(kappa), float(period), {int(k): np.asarray(v, float) for k, v in drives.items()},
                        float(np.hypot(*ev.displacement[:2]) / period), ev.average_power, ev.energy,
                        np.asarray(ev.displacement, float), np.asarray(ev.displacement_middle, float),
                        ev.r[0, list(swimmer.passive_joints)].copy(), ev.r[0].copy())


def mirror_drives(drives: dict) -> dict:
    """The mirror image (y -> -y: every joint angle negated) of a gait, started half a period later.

    Both are symmetries of every swimmer here (straight links, isotropic RFT; the T-link's crossbar
    is pinned at its midpoint).  The half-period shift keeps the odd harmonics (the stroke) as they
    are and negates the mean and the even harmonics (the asymmetry that turns), so the family is
    continuous through kappa = 0 and a switch from a left to a right turn does not flip the stroke.
    """
    return {k: -fourier.time_shift(np.asarray(v, float), 0.5) for k, v in drives.items()}


def mirrored(swimmer, entry: LibraryEntry, frame=DEFAULT_FRAME) -> LibraryEntry:
    """The entry of curvature -kappa: the mirrored gait (mirror_drives), evaluated exactly."""
    return entry_of(swimmer, mirror_drives(entry.drives), entry.period, -entry.kappa, frame)


@dataclass
class GaitLibrary:
    swimmer_definition: dict          # Swimmer.describe() of the body the library was built for
    frame: str
    fourier_order: int
    joint_limit: float
    power_budget: float
    kappa_max: float
    entries: list                     # LibraryEntry, ascending kappa
    fully_actuated: list = field(default_factory=list)   # [{kappa, eta, speed_at_budget, ...}]
    sharper: list = field(default_factory=list)          # [{kappa, speed, turn_rate}] beyond kappa_max
    build: dict = field(default_factory=dict)
    switch_offsets: np.ndarray | None = None   # (entries, entries, 3): navigation/pursuit.py:switch_offsets

    # ------------------------------------------------------------------ access
    @property
    def kappas(self) -> np.ndarray:
        return np.array([e.kappa for e in self.entries])

    @property
    def top_speed(self) -> float:
        return float(max(e.speed for e in self.entries))

    @property
    def max_turn_rate(self) -> float:
        return float(max(abs(e.turn_rate) for e in self.entries))

    @property
    def straight(self) -> LibraryEntry:
        return self.entries[int(np.argmin(np.abs(self.kappas)))]

    def swimmer(self):
        """The Swimmer the library was built for."""
        d = self.swimmer_definition
        joints = [('driven' if j['driven'] else {'passive': {'stiffness': j['stiffness']}}) for j in d['joints']]
        kind = d['kind']
        definition = {'name': d['swimmer'], 'kind': kind, 'links': list(d['link_lengths']),
                      'drag': {'coefficient': d['drag_coefficient'], 'ratio': d['drag_ratio']}, 'joints': joints}
        return resolve_swimmer(definition)

    def nearest(self, kappa: float) -> int:
        return int(np.argmin(np.abs(self.kappas - float(kappa))))

    def gait_at(self, kappa: float):
        """(drives, period) interpolated at ``kappa`` (clipped to [-kappa_max, kappa_max])."""
        k = self.kappas
        kappa = float(np.clip(kappa, k[0], k[-1]))
        i = int(np.clip(np.searchsorted(k, kappa) - 1, 0, len(k) - 2))
        w = (kappa - k[i]) / (k[i + 1] - k[i])
        a, b = self.entries[i], self.entries[i + 1]
        drives = {j: (1 - w) * a.drives[j] + w * b.drives[j] for j in a.drives}
        return drives, float(math.exp((1 - w) * math.log(a.period) + w * math.log(b.period)))

    # ------------------------------------------------------------------ storage
    def to_dict(self) -> dict:
        return {'format': FORMAT, 'version': VERSION, 'swimmer': self.swimmer_definition, 'frame': self.frame,
                'fourier_order': self.fourier_order, 'joint_limit': self.joint_limit,
                'power_budget': self.power_budget, 'kappa_max': self.kappa_max,
                'top_speed': self.top_speed, 'max_turn_rate': self.max_turn_rate,
                'entries': [e.to_dict() for e in self.entries], 'fully_actuated': self.fully_actuated,
                'sharper': self.sharper, 'build': self.build,
                **({} if self.switch_offsets is None else {'switch_offsets': np.asarray(self.switch_offsets).tolist()})}

    def save(self, path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict(), indent=1) + '\n')
        return path

    @classmethod
    def from_dict(cls, d) -> 'GaitLibrary':
        if not isinstance(d, dict) or d.get('format') != FORMAT:
            raise ValueError(f'not a gait library (format {FORMAT!r} expected)')
        if int(d.get('version', 0)) != VERSION:
            raise ValueError(f'gait library version {d.get("version")} (this build reads {VERSION})')
        entries = sorted((LibraryEntry.from_dict(e) for e in d['entries']), key=lambda e: e.kappa)
        if len(entries) < 3:
            raise ValueError('a gait library needs at least 3 entries')
        offsets = d.get('switch_offsets')
        if offsets is not None:
            offsets = np.asarray(offsets, float)
            if offsets.shape != (len(entries), len(entries), 3) or not np.all(np.isfinite(offsets)):
                raise ValueError(f'gait library: switch_offsets must be {len(entries)} x {len(entries)} x 3 finite '
                                 f'numbers (got shape {offsets.shape})')
        return cls(d['swimmer'], d['frame'], int(d['fourier_order']), float(d['joint_limit']),
                   float(d['power_budget']), float(d['kappa_max']), entries, list(d.get('fully_actuated', [])),
                   list(d.get('sharper', [])), dict(d.get('build', {})), offsets)

    @classmethod
    def load(cls, path) -> 'GaitLibrary':
        p = Path(path)
        if not p.is_file():
            raise ValueError(f'gait library {path}: no such file')
        try:
            data = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f'gait library {path}: not JSON ({exc})')
        return cls.from_dict(data)


SHIPPED_DIR = Path(__file__).resolve().parent / 'libraries'


def shipped_library(name: str) -> GaitLibrary | None:
    """The library shipped for a preset (navigation/libraries/NAME.json), or None."""
    p = SHIPPED_DIR / f'{name}.json'
    return GaitLibrary.load(p) if p.is_file() else None


def build_library(swimmer, points=DEFAULT_POINTS, fourier_order=4, joint_limit=2.0, frame=DEFAULT_FRAME,
                  waypoints=100, fully_actuated=True, sharper=(), progress=None) -> GaitLibrary:
    """Build the library of ``swimmer`` (see the module docstring).  Raises RuntimeError on failure.

    ``sharper``: multiples of kappa_max (> 1) at which the speed-optimal gait is also computed and
    recorded (not used for navigation).
    """
    from ..optimize import optimize_gait
    from ..optimize.turning import optimize_turn_rate, optimize_turning, optimize_turning_fully_actuated
    if int(points) < 2:
        raise ValueError(f'points must be >= 2 (got {points})')
    make_frame(swimmer, frame)
    say = progress or (lambda text: None)
    t0 = time.perf_counter()
    straight = optimize_gait(swimmer, 'speed', fourier_order=fourier_order, joint_limit=joint_limit, frame=frame,
                             waypoints=waypoints)
    if not straight.success:
        raise RuntimeError(f'straight speed optimum failed: {straight.message}')
    ev0 = straight.evaluation
    budget = float(ev0.average_power)
    d0 = ev0.drive_coefficients
    seed = (np.stack([np.asarray(d0[k], float) for k in sorted(d0, key=int)]), float(straight.period))
    say(f'straight: speed {ev0.speed:.6g} BL/s at power {budget:.6g}')
    common = dict(fourier_order=fourier_order, joint_limit=joint_limit, frame=frame, waypoints=waypoints)
    # the fastest turn: from the straight optimum, then polished from the continuation's best
    coarse = [seed]
    k = 0.0
    turns = []
    start = seed
    for step in range(1, 40):
        k = 0.5 * step
        g = optimize_turning(swimmer, kappa=k, start=start, power_budget=budget, **common)
        if not g.success:
            break
        start = (np.stack([g.drives[j] for j in sorted(g.drives)]), g.period)
        coarse.append(start)
        turns.append((g.g[2] / g.period, start))
        say(f'coarse kappa {k:g}: speed {g.speed:.6g}, turn rate {g.g[2] / g.period:.6g} rad/s')
        if len(turns) >= 3 and turns[-1][0] < turns[-2][0] < turns[-3][0]:
            break
    if not turns:
        raise RuntimeError('no turning gait found at kappa 0.5')
    best_seed = max(turns, key=lambda t: t[0])[1]
    tr = optimize_turn_rate(swimmer, start=best_seed, power_budget=budget, **common)
    if not tr.success:
        raise RuntimeError(f'fastest turn failed: {tr.message}')
    kappa_max = float(tr.curvature)
    say(f'fastest turn: kappa {kappa_max:.6g} rad/BL, turn rate {tr.g[2] / tr.period:.6g} rad/s')
    grid = np.linspace(0.0, kappa_max, int(points))
    entries = [entry_of(swimmer, {int(j): np.asarray(c, float) for j, c in d0.items()}, straight.period, 0.0, frame)]
    start = seed
    for kk in grid[1:-1]:
        g = optimize_turning(swimmer, kappa=float(kk), start=start, power_budget=budget, **common)
        if not g.success:
            raise RuntimeError(f'turning gait at kappa {kk:.6g} failed: {g.message}')
        start = (np.stack([g.drives[j] for j in sorted(g.drives)]), g.period)
        entries.append(entry_of(swimmer, g.drives, g.period, kk, frame))
        say(f'kappa {kk:.4g}: speed {g.speed:.6g} BL/s, period {g.period:.4g} s')
    # the last entry: the speed optimum at kappa_max from the continuation (= the fastest turn)
    g = optimize_turning(swimmer, kappa=kappa_max, start=start, power_budget=budget, **common)
    last = g if (g.success and g.speed >= tr.speed) else tr
    entries.append(entry_of(swimmer, last.drives, last.period, kappa_max, frame))
    extra = {'fastest_turn': {'kappa': kappa_max, 'speed': tr.speed, 'turn_rate': float(tr.g[2] / tr.period),
                              'continuation_speed_at_kappa_max': float(g.speed) if g.success else None}}
    sharp = []
    start = (np.stack([last.drives[j] for j in sorted(last.drives)]), last.period)
    for factor in sharper:
        gs = optimize_turning(swimmer, kappa=float(factor) * kappa_max, start=start, power_budget=budget, **common)
        if not gs.success:
            break
        start = (np.stack([gs.drives[j] for j in sorted(gs.drives)]), gs.period)
        sharp.append({'kappa': float(factor) * kappa_max, 'speed': gs.speed, 'turn_rate': float(gs.g[2] / gs.period),
                      'period': gs.period})
    fa = []
    if fully_actuated:
        fstart = None
        for kk in grid:
            fg = optimize_turning_fully_actuated(swimmer, kappa=float(kk), start=fstart, power=budget, **common)
            if not fg.success:
                fa.append({'kappa': float(kk), 'eta': None, 'speed_at_budget': None, 'message': fg.message})
                continue
            fstart = np.stack([np.asarray({**fg.drives, **fg.prescribed}[j], float)
                               for j in range(1, swimmer.joint_count + 1)])
            fa.append({'kappa': float(kk), 'eta': fg.eta, 'speed_at_budget': fg.eta * math.sqrt(budget),
                       'energy_per_distance_at_budget': math.sqrt(budget) / fg.eta,
                       'image': {str(j): np.asarray(c, float).tolist() for j, c in
                                 sorted({**fg.drives, **fg.prescribed}.items())}})
            say(f'fully actuated kappa {kk:.4g}: |g|/s {fg.eta:.6g}')
    # kappa < 0: continued from the straight optimum the same way (not copied from the mirror image: a
    # straight optimum that is not half-wave symmetric has a mirror twin, and the family must pass through
    # the one gait at kappa = 0); the test compares it with the mirror image of kappa > 0
    negative = []
    start = seed
    for kk in grid[1:]:
        gm = optimize_turning(swimmer, kappa=-float(kk), start=start, power_budget=budget, **common)
        if not gm.success:
            raise RuntimeError(f'turning gait at kappa {-kk:.6g} failed: {gm.message}')
        start = (np.stack([gm.drives[j] for j in sorted(gm.drives)]), gm.period)
        negative.append(entry_of(swimmer, gm.drives, gm.period, -float(kk), frame))
        say(f'kappa {-kk:.4g}: speed {gm.speed:.6g} BL/s')
    # the two continuations may follow different local optima: each side takes the better one, the other
    # side's gait mirrored (mirror_drives) and re-optimized at its own kappa
    positive = entries[1:]
    for n_, (ep, en) in enumerate(zip(positive, negative)):
        for worse, better, side in ((ep, en, +1), (en, ep, -1)):
            if better.speed > worse.speed * (1 + 1e-3):
                m = mirror_drives(better.drives)
                gm = optimize_turning(swimmer, kappa=worse.kappa, start=(np.stack([m[j] for j in sorted(m)]),
                                                                         better.period),
                                      power_budget=budget, **common)
                if gm.success and gm.speed > worse.speed:
                    new = entry_of(swimmer, gm.drives, gm.period, worse.kappa, frame)
                    say(f'kappa {worse.kappa:.4g}: speed {worse.speed:.6g} -> {new.speed:.6g} from the mirror image')
                    if side > 0:
                        positive[n_] = new
                    else:
                        negative[n_] = new
                    break
    entries = entries[:1] + positive
    full = sorted(negative + entries, key=lambda e: e.kappa)
    fa_full = sorted([{**f, 'kappa': -f['kappa']} for f in fa if f['kappa'] > 0] + fa, key=lambda f: f['kappa'])
    build = {'seconds': time.perf_counter() - t0, 'points_per_side': int(points), 'waypoints': int(waypoints),
             'straight_speed': ev0.speed, 'straight_period': float(straight.period), **extra,
             'method': ('SLSQP with exact gradients, curvature equality g_theta = kappa |g_xy| and average power <= '
                        'budget; continuation from the straight speed optimum; kappa < 0 by mirror symmetry')}
    library = GaitLibrary(swimmer.describe(), frame, int(fourier_order), float(joint_limit), budget, kappa_max, full,
                          fa_full, sharp, build)
    from .pursuit import offset_table         # the lookahead's switch offsets, swum once here
    library.switch_offsets = offset_table(library)
    build['seconds'] = time.perf_counter() - t0
    return library


def plot_library(library: GaitLibrary, path):
    """PNG: speed against curvature, passive (the library) and fully actuated at the same power."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    k = library.kappas
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 3.6))
    ax.plot(k, [e.speed for e in library.entries], 'o-', ms=3, label='passive (library)')
    fa = [f for f in library.fully_actuated if f.get('speed_at_budget') is not None]
    if fa:
        ax.plot([f['kappa'] for f in fa], [f['speed_at_budget'] for f in fa], 's--', ms=3,
                label='fully actuated, same power')
    sharp = library.sharper
    if sharp:
        ks = [s['kappa'] for s in sharp]
        ax.plot(ks + [-v for v in ks], [s['speed'] for s in sharp] * 2, 'x', color='C0',
                label='passive, sharper than kappa_max')
    ax.axvline(library.kappa_max, color='0.7', lw=0.8)
    ax.axvline(-library.kappa_max, color='0.7', lw=0.8)
    ax.set_xlabel('curvature kappa = g_theta / |g_xy| (rad / BL)')
    ax.set_ylabel('speed |g_xy| / T (BL / s)')
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    ax.set_title(f'{library.swimmer_definition.get("swimmer")}: power {library.power_budget:.3g}', fontsize=9)
    bx.plot(k, [e.turn_rate for e in library.entries], 'o-', ms=3, label='turn rate g_theta / T (rad/s)')
    bx2 = bx.twinx()
    bx2.plot(k, [e.period for e in library.entries], 'd:', ms=3, color='C2', label='period (s)')
    bx.set_xlabel('curvature kappa (rad / BL)')
    bx.set_ylabel('turn rate (rad / s)')
    bx2.set_ylabel('period (s)', color='C2')
    bx.legend(fontsize=7, loc='upper left')
    fig.tight_layout()
    fig.savefig(Path(path), dpi=120)
    plt.close(fig)
    return Path(path)
