"""The parameters of the package: one ROS-free table of every limit, choice and default.

Node descriptors (``nodes``), CLI flags and the bring-up's options are built from these
:class:`ParamSpec` entries; :meth:`ParamSpec.check` is the one validation of a value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

# Physical and computational bounds of every input (CLI, nodes, physics API refuse beyond them).
MAX_JOINT_ANGLE = math.pi
"""rad: a drive whose joint angle exceeds pi folds one link through its neighbour."""
PERIOD_RANGE = (1e-4, 1e6)
"""s: gait periods accepted (the dynamics depend on k T only; this spans 10 decades)."""
MAX_WAYPOINTS = 4096
"""samples per period of any evaluation or published trajectory."""
MAX_FOURIER_ORDER = 32
"""harmonics of a drive."""


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: type, default, description and the allowed values."""

    name: str
    default: Any
    description: str
    kind: str                       # 'double' | 'int' | 'string' | 'bool' | 'double_array'
    lo: float | None = None         # numeric bounds (of each element for arrays)
    hi: float | None = None
    lo_open: bool = False           # lo excluded (e.g. stiffness > 0)
    hi_open: bool = False
    choices: tuple = ()             # strings: allowed values
    length: int | None = None       # arrays: required length
    read_only: bool = False

    def allowed(self) -> str:
        """Human text of the allowed values, used in descriptors and refusal reasons."""
        if self.kind == 'string':
            return ('one of ' + ', '.join(self.choices)) if self.choices else 'a string'
        if self.kind == 'bool':
            return 'true or false'
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        rng = ' and '.join(parts)
        if self.kind == 'double_array':
            n = f'{self.length} ' if self.length else ''
            return f'{n}numbers' + (f', each {rng}' if rng else '')
        what = 'an integer' if self.kind == 'int' else 'a number'
        return what + (f' {rng}' if rng else '')

    def check(self, value) -> tuple[Any, str | None]:
        """(normalised value, None) or (None, reason)."""
        name = self.name
        try:
            if self.kind == 'string':
                if not isinstance(value, str):
                    raise TypeError
                v = value.strip()
                if self.choices:
                    v = v.lower().replace('_', '-') if '-' in ''.join(self.choices) else v.lower()
                if self.choices and v not in self.choices:
                    return None, f'{name} must be {self.allowed()} (got {value!r})'
                return v, None
            if self.kind == 'bool':
                if not isinstance(value, bool):
                    raise TypeError
                return value, None
            if self.kind == 'double_array':
                vals = [float(v) for v in value]
                if self.length is not None and len(vals) != self.length:
                    return None, f'{name} must be {self.allowed()} (got {len(vals)} values: {vals})'
                for v in vals:
                    err = self._range_error(v)
                    if err:
                        return None, f'{name} must be {self.allowed()} (got {vals})'
                return vals, None
            if self.kind == 'int':
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                    raise TypeError
                v = int(value)
            else:
                if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
                    raise TypeError
                v = float(value)
            err = self._range_error(v)
            if err:
                return None, f'{name} must be {self.allowed()} (got {value!r})'
            return v, None
        except (TypeError, ValueError):
            return None, f'{name} must be {self.allowed()} (got {value!r} of type {type(value).__name__})'

    def _range_error(self, v: float) -> bool:
        if not math.isfinite(v):
            return True
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            return True
        if self.hi is not None and (v > self.hi or (self.hi_open and v == self.hi)):
            return True
        return False


# The swimmer model, shared by the optimizer and the simulator (SPEC section 1 defaults).
MODEL_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('swimmer', 'purcell', 'Swimmer geometry: purcell (three collinear links) or tlink '
              '(link 3 is a crossbar pinned at its midpoint, perpendicular at rest).', 'string',
              choices=('purcell', 'tlink')),
    ParamSpec('stiffness', 0.01, 'Torsional spring stiffness k of the passive joint alpha2 '
              '(torque per rad, in the units of the drag model; c = 1, total length 1).', 'double',
              lo=0.0, hi=1e6, lo_open=True),
    ParamSpec('drag_ratio', 2.0, 'Resistive force theory ratio of lateral to tangential drag per '
              'unit length (2 for slender bodies).', 'double', lo=0.0, hi=1e3, lo_open=True),
    ParamSpec('drag_coefficient', 1.0, 'Tangential drag force per unit length and unit speed, c.',
              'double', lo=0.0, hi=1e6, lo_open=True),
    ParamSpec('link_lengths', [1 / 3, 1 / 3, 1 / 3], 'Lengths of links 1, 2 (middle) and 3.',
              'double_array', lo=0.0, hi=1e3, lo_open=True, length=3),
)


def model_from(values: dict):
    """The physics Swimmer for a dict of MODEL_PARAMS values (raises ValueError with a reason)."""
    from passive_swimmer_ros.physics import make_swimmer
    return make_swimmer(values['swimmer'], link_lengths=tuple(values['link_lengths']),
                        drag_ratio=values['drag_ratio'], drag_coefficient=values['drag_coefficient'],
                        stiffness=values['stiffness'])


def model_error(values: dict) -> str | None:
    try:
        model_from(values)
    except ValueError as exc:
        return f'swimmer model refused: {exc}'
    return None


OPTIMIZER_PARAMS = MODEL_PARAMS + (
    ParamSpec('fourier_order', 4, 'Number of harmonics n of the drive alpha1(t) = a0 + sum_i '
              'a_i cos(2 pi i t/T) + b_i sin(2 pi i t/T).', 'int', lo=1, hi=8),
    ParamSpec('joint_limit', 2.0, 'Bound on |alpha1| and |alpha2| along the whole cycle (rad).',
              'double', lo=0.0, hi=math.pi, lo_open=True),
    ParamSpec('frame', 'com-mean', 'Body frame in which displacement and speed are measured and '
              'optimized.', 'string', choices=('middle', 'com-mean', 'min-perturbation')),
    ParamSpec('waypoints', 100, 'Samples per period of the published ~/optimal_gait.', 'int',
              lo=16, hi=1024),
    ParamSpec('max_iterations', 200, 'Iteration limit of the optimizer.', 'int', lo=1, hi=100000),
)

_OPTIMIZER_SPEC = {s.name: s for s in OPTIMIZER_PARAMS}

# The swimmer_simulator node: the model, output rates, pacing, initial state, integration.
SIMULATOR_PARAMS = MODEL_PARAMS + (
    ParamSpec('rate', 100.0, 'Output rate of joint_states, pose, odom (and /clock) in simulated '
              'time (Hz).', 'double', lo=0.0, hi=10000.0, lo_open=True),
    ParamSpec('real_time_factor', 1.0, 'Simulated seconds per wall-clock second; 0 = as fast as '
              'possible.', 'double', lo=0.0, hi=1e6),
    ParamSpec('publish_clock', False, 'Publish rosgraph_msgs/Clock on /clock (stamps then start '
              'at 0 s).', 'bool'),
    ParamSpec('pose_rate', 0.0, 'Rate of pose and odom (Hz of simulated time, a divisor of rate; '
              '0 = every output, i.e. rate).', 'double', lo=0.0, hi=10000.0),
    ParamSpec('marker_rate', 10.0, 'Rate of the markers (Hz of simulated time, a divisor of rate; '
              '0 = no markers).', 'double', lo=0.0, hi=10000.0),
    ParamSpec('initial_pose', [0.0, 0.0, 0.0], 'World pose x, y, theta of the middle link when '
              'the first gait starts (or after ~/reset).', 'double_array', lo=-1e6, hi=1e6, length=3),
    ParamSpec('initial_shape', [0.0, 0.0], 'Initial joint angles alpha1, alpha2 (rad); alpha1 is '
              'ignored (it follows the drive from the gait\'s first point).', 'double_array',
              lo=-math.pi, hi=math.pi, length=2),
    ParamSpec('transition_time', 1.0, 'A new gait is blended in over this time (s, C2 smooth) '
              'from the running one.', 'double', lo=0.0, hi=1e4),
    ParamSpec('max_cycles', 0, 'Stop (hold, stop publishing) after this many whole cycles of the '
              'current gait; 0 = run forever.  A new gait or ~/reset restarts.', 'int', lo=0, hi=10 ** 9),
    replace(_OPTIMIZER_SPEC['frame'], description='Body frame of the per-cycle displacement and speed in '
            '~/status (compare with the optimizer in the same frame).'),
    ParamSpec('integrator', 'collocation', 'collocation (adaptive Chebyshev collocation, fast) or '
              'dop853 (scipy solve_ivp, slow reference).', 'string', choices=('collocation', 'dop853')),
    ParamSpec('tolerance', 1e-9, 'Integration error tolerance (rad; position per body length).',
              'double', lo=1e-13, hi=1e-3),
    ParamSpec('integration_budget', 10.0, 'Wall seconds the integrator may spend on one output batch; '
              'beyond it the swim stops with status ERROR.', 'double', lo=0.0, hi=3600.0, lo_open=True),
    ParamSpec('world_frame', 'world', 'frame_id of pose, odom and markers.', 'string'),
    ParamSpec('body_frame', 'middle_link', 'child_frame_id of odom (the middle link).', 'string'),
)


# foxglove_server (nodes/foxglove_server.py); read only: restart the node to change them.
class StringListSpec(ParamSpec):
    """A parameter holding a non-empty list of non-empty strings (kind 'string_array')."""

    def allowed(self) -> str:
        return 'a non-empty list of non-empty strings'

    def check(self, value) -> tuple[Any, str | None]:
        if isinstance(value, str) or not isinstance(value, (list, tuple)) or not value or \
                not all(isinstance(v, str) and v.strip() for v in value):
            return None, f'{self.name} must be {self.allowed()} (got {value!r})'
        return [v.strip() for v in value], None


FOXGLOVE_TOPICS = [
    'joint_states', 'pose', 'odom', 'markers', 'gait', '/clock',
    'gait_optimizer/optimal_gait', 'gait_optimizer/fourier_coefficients', 'gait_optimizer/summary',
    'gait_optimizer/progress', 'swimmer_simulator/status',
]
"""The swimmer's topics (names as the simulator and the optimizer publish them)."""

FOXGLOVE_PARAMS = (
    ParamSpec('port', 8765, 'WebSocket port of the Foxglove server (0: any free port, logged at start).', 'int',
              lo=0, hi=65535, read_only=True),
    ParamSpec('address', '127.0.0.1', 'Address the WebSocket server binds (default 127.0.0.1: nothing is '
              'exposed beyond this machine unless asked).', 'string', read_only=True),
    StringListSpec('topics', list(FOXGLOVE_TOPICS), 'ROS topics served as Foxglove channels (relative names '
                   "resolve in the node's namespace).", 'string_array', read_only=True),
)
