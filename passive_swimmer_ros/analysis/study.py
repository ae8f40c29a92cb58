"""One analysis run: validated options, swimmers and the optimizer results, each computed once."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from ..physics import make_swimmer
from ..physics.frames import check_frame
from ..physics.passive import TransferMatrix
from .predictions import one_to_one
from .sweeps import SCALES

POWER_FACTORS = (0.5, 1.0, 2.0, 4.0)


class AnalysisError(RuntimeError):
    """A comparison could not be computed (e.g. an optimization failed); message is one line."""


# --------------------------------------------------------------------------- options
@dataclass(frozen=True)
class StudyOptions:
    stiffness: float = 0.01
    frame: str = 'com-mean'
    fourier_order: int = 4
    joint_limit: float = 2.0
    waypoints: int = 100            # optimizer waypoints
    max_iterations: int = 200
    quick: bool = False             # one seed per passive optimization, loose efficiency continuation
    frequencies: int = 31           # points per frequency sweep
    frequency_span: float = 1.5     # decades either side of the reference frequency
    scales: tuple = SCALES
    power_factors: tuple = POWER_FACTORS
    evaluation_waypoints: int = 128
    transient_cycles: int = 6
    ccf_points: int = 161           # CCF heat-map grid (per axis)

    def validated(self) -> 'StudyOptions':
        k = float(self.stiffness)
        if not math.isfinite(k) or k <= 0:
            raise ValueError(f'--stiffness must be > 0 (got {self.stiffness!r})')
        frame = check_frame(self.frame)
        order = int(self.fourier_order)
        if not 1 <= order <= 8:
            raise ValueError(f'--fourier-order must be in 1..8 (got {self.fourier_order})')
        jl = float(self.joint_limit)
        if not (0 < jl <= math.pi):
            raise ValueError(f'--joint-limit must be in (0, pi] rad (got {self.joint_limit})')
        nf = int(self.frequencies)
        if nf < 3:
            raise ValueError(f'--frequencies must be >= 3 (got {self.frequencies})')
        span = float(self.frequency_span)
        if not (0 < span <= 4):
            raise ValueError(f'--frequency-span must be in (0, 4] decades (got {self.frequency_span})')
        scales = tuple(float(s) for s in self.scales)
        if not scales or min(scales) <= 0 or not all(map(math.isfinite, scales)):
            raise ValueError(f'--scales must be positive numbers (got {self.scales!r})')
        factors = tuple(float(p) for p in self.power_factors)
        if not factors or min(factors) <= 0 or not all(map(math.isfinite, factors)):
            raise ValueError(f'power factors must be positive (got {self.power_factors!r})')
        if int(self.max_iterations) < 1:
            raise ValueError(f'--max-iterations must be >= 1 (got {self.max_iterations})')
        if not 16 <= int(self.waypoints) <= 1024:
            raise ValueError(f'--waypoints must be in 16..1024 (got {self.waypoints})')
        if int(self.evaluation_waypoints) < 32:
            raise ValueError(f'evaluation waypoints must be >= 32 (got {self.evaluation_waypoints})')
        return replace(self, stiffness=k, frame=frame, fourier_order=order, joint_limit=jl, frequencies=nf,
                       frequency_span=span, scales=scales, power_factors=factors,
                       max_iterations=int(self.max_iterations), waypoints=int(self.waypoints),
                       evaluation_waypoints=int(self.evaluation_waypoints),
                       transient_cycles=max(2, int(self.transient_cycles)), ccf_points=max(21, int(self.ccf_points)))

    def to_dict(self) -> dict:
        return {'stiffness': self.stiffness, 'frame': self.frame, 'fourier_order': self.fourier_order,
                'joint_limit': self.joint_limit, 'optimizer_waypoints': self.waypoints,
                'max_iterations': self.max_iterations, 'quick': self.quick, 'frequencies': self.frequencies,
                'frequency_span_decades': self.frequency_span, 'scales': list(self.scales),
                'power_factors': list(self.power_factors), 'evaluation_waypoints': self.evaluation_waypoints}


def _quick_seed(swimmer, order, joint_limit, objective='speed'):
    """The one start gait of a --quick passive optimization: the corner-period sinusoid of one driven and one
    passive joint; otherwise the middle-period seed of the chain seeds (optimize/seeds.py).
    """
    if not one_to_one(swimmer):
        from ..optimize.seeds import _chain_seeds
        seeds = _chain_seeds(swimmer, order, joint_limit, objective)
        per_period = 1 if len(swimmer.driven_joints) == 1 else 2      # one seed per phase of the drives
        return seeds[per_period * (len(seeds) // per_period // 2)]
    tm = TransferMatrix.of(swimmer)
    C_eq, wc = tm.C_eq, tm.corner_frequency
    c = np.zeros(2 * order + 1)
    c[2] = 0.85 * joint_limit / max(1.0, 1.0 / abs(C_eq))
    return c, 2 * np.pi / wc


class Study:
    """One analysis run: options, swimmers and the optimizer results, each computed once."""

    def __init__(self, options: StudyOptions | None = None, progress=None):
        self.options = (options or StudyOptions()).validated()
        self._progress = progress
        self._optima = {}
        self._swimmers = {}
        self._cache = {}

    def say(self, message: str):
        if self._progress is not None:
            self._progress(message)

    def swimmer(self, kind):
        """The swimmer called ``kind``: one added (:meth:`add`), else purcell / tlink at the options' stiffness."""
        if kind not in self._swimmers:
            self._swimmers[kind] = make_swimmer(kind, stiffness=self.options.stiffness)
        return self._swimmers[kind]

    def add(self, swimmer) -> str:
        """Study a built swimmer (any chain with a passive joint) under its name; returns the name."""
        if not swimmer.passive_joints:
            raise ValueError(f'swimmer {swimmer.name}: every joint is driven (a comparison needs a passive joint)')
        key = swimmer.name
        if key in self._swimmers and self._swimmers[key] != swimmer:
            raise ValueError(f'two different swimmers are both called {key!r}')
        self._swimmers[key] = swimmer
        return key

    def optimum(self, kind, objective):
        """Cached OptimizationResult; raises AnalysisError if the optimizer fails."""
        key = (kind, objective)
        if key in self._optima:
            return self._optima[key]
        from ..optimize import optimize_gait
        o = self.options
        sw = self.swimmer(kind)
        kw = {}
        if o.quick and objective != 'fully-actuated':
            kw['seeds'] = [_quick_seed(sw, o.fourier_order, o.joint_limit, objective)]
            if objective == 'efficiency':
                kw['efficiency_tolerance'] = 0.05
        last = {'t': time.perf_counter()}

        def progress(it, value, message):
            now = time.perf_counter()
            if now - last['t'] >= 2.0:
                last['t'] = now
                self.say(f'  {kind} {message}: iteration {it}, objective {value:.6g}')

        self.say(f'{kind}: optimizing {objective} ...')
        t0 = time.perf_counter()
        res = optimize_gait(sw, objective, fourier_order=o.fourier_order, joint_limit=o.joint_limit, frame=o.frame,
                            waypoints=o.waypoints, max_iterations=o.max_iterations, progress=progress, **kw)
        if not res.success or res.evaluation is None:
            raise AnalysisError(f'{kind} {objective} optimization failed: {res.message}')
        self.say(f'{kind}: {res.message} [{time.perf_counter() - t0:.1f} s]')
        self._optima[key] = res
        return res

    def cached(self, key, fn):
        if key not in self._cache:
            self._cache[key] = fn()
        return self._cache[key]


def optimum_summary(res) -> dict:
    """JSON-ready summary of an OptimizationResult (every figure of evaluate, plus extras)."""
    ev = res.evaluation
    d = {'objective': res.objective, 'period': res.period, 'frequency': 1 / res.period,
         'frame': ev.frame, 'direction': ev.direction, 'forward_displacement': ev.forward_displacement,
         'forward_speed': ev.forward_speed, 'net_speed': ev.net_speed, 'speed': ev.speed,
         'displacement': ev.displacement.tolist(), 'energy': ev.energy,
         'average_power': ev.average_power, 'efficiency': ev.efficiency, 'path_length': ev.path_length,
         'displacement_per_path_length': ev.forward_displacement / ev.path_length if ev.path_length else 0.0,
         'lighthill_efficiency': ev.lighthill_efficiency, 'max_abs_alpha': ev.max_abs_alpha.tolist(),
         'max_abs_torque': ev.max_abs_torque.tolist(),
         'drive_coefficients': ev.drive_coefficients, 'passive_coefficients': ev.passive_coefficients,
         'iterations': res.iterations,
         'evaluations': res.evaluations, 'wall_time': res.wall_time, 'message': res.message}
    for k, v in res.extra.items():
        if isinstance(v, (int, float, np.floating, str, bool)):
            d[k] = float(v) if isinstance(v, np.floating) else v
    return d


def public(d):
    """Copy of a result dict without private ('_'-prefixed) plot samples; numpy -> Python; NaN -> None."""
    if isinstance(d, dict):
        return {k: public(v) for k, v in d.items() if not str(k).startswith('_')}
    if isinstance(d, (list, tuple)):
        return [public(v) for v in d]
    if isinstance(d, np.ndarray):
        return public(d.tolist())
    if isinstance(d, (np.floating, float)):
        v = float(d)
        return v if math.isfinite(v) else None
    if isinstance(d, np.integer):
        return int(d)
    if isinstance(d, np.bool_):
        return bool(d)
    return d
