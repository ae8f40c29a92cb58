"""The parameters of the package: one ROS-free table of every limit, choice and default.

Node descriptors (``nodes``), CLI flags (``cli``, ``analysis.cli``, ``bag.cli``) and the
bring-up's options are built from these tables of :class:`~passive_swimmer_ros.parameter_spec.ParamSpec`
entries (the machinery: ``parameter_spec.py``; ``ParamSpec.check`` is the one validation of a
value and ``ParamSpec.parse`` the one reading of a command-line text).  The frame and swimmer
choices are those of the physics core (``physics.frames.FRAMES``, ``physics.swimmer.SWIMMER_KINDS``,
the presets); the bounds are ``physics.limits``'.  Every table is built at import.  Also here:
a node's swimmer from its parameter values (:func:`node_swimmer`) and the checks that need it.
"""
from __future__ import annotations

import math
from dataclasses import replace

from .parameter_spec import ChoiceListSpec, ParamSpec, RegexListSpec, definition_text, find, shown

from .physics.definition import preset_names
from .physics.frames import DEFAULT_FRAME, FRAMES
from .physics.limits import (  # noqa: F401  (bounds and the drive check: re-exported for the tables and callers)
    MAX_JOINT_ANGLE, MIN_JOINT_LIMIT, PERIOD_RANGE, MAX_WAYPOINTS, MAX_FOURIER_ORDER, MAX_LINKS, STIFFNESS_RANGE,
    FREQUENCY_RANGE, MAX_BODE_POINTS, MAX_CCF_POINTS, MAX_SWEEP_POINTS, MAX_SCALES, MAX_SKIP_CYCLES,
    TIME_LIMIT_RANGE, drive_error, drive_peak)
from .physics.swimmer import SWIMMER_KINDS


# ------------------------------------------------------------------------------- tables
_DRIVE_LENGTH = 2 * MAX_FOURIER_ORDER + 1


def _drive_spec(name: str, default, description: str) -> ParamSpec:
    return ParamSpec(name, default, description + f' The peak |{name}(t)| must be <= pi rad (a larger joint '
                     'angle folds one link through its neighbour).', 'double_array',
                     max_length=_DRIVE_LENGTH, odd=True)


PERIOD = ParamSpec('period', 1.6, 'Gait period T (s).', 'double', lo=PERIOD_RANGE[0], hi=PERIOD_RANGE[1])
TIME_LIMIT = ParamSpec('time_limit', 30.0, 'Wall-time budget of the gait evaluation (s); beyond it the '
                       'command fails with exit code 1.', 'double', lo=TIME_LIMIT_RANGE[0], hi=TIME_LIMIT_RANGE[1])

# Inputs of the offline command-line tools (``passive-swimmer SUBCOMMAND``), per subcommand.
CLI_PARAMS: dict[str, tuple[ParamSpec, ...]] = {
    'swimmer': (    # the chain flags beside MODEL_PARAMS (model, evaluate, bode, ccf, optimize)
        ParamSpec('passive', None, 'Chain: the passive joints, 1-based (the others are driven); without it every '
                  'joint is driven.', 'double_array', lo=1, hi=MAX_LINKS - 1, max_length=MAX_LINKS - 2),
        ParamSpec('stiffnesses', None, 'Stiffness of every passive joint, or one per joint of --passive.',
                  'double_array', lo=STIFFNESS_RANGE[0], hi=STIFFNESS_RANGE[1], max_length=MAX_LINKS - 2),
    ),
    'model': (
        ParamSpec('shape', None, 'Joint angles alpha1 ... alpha{N-1} at which to evaluate (rad).', 'double_array',
                  lo=-MAX_JOINT_ANGLE, hi=MAX_JOINT_ANGLE, max_length=MAX_LINKS - 1),
    ),
    'evaluate': (
        PERIOD,
        _drive_spec('alpha1', None, 'Drive coefficients c0,c1,s1,c2,s2,... of alpha1(t) (rad).'),
        _drive_spec('alpha2', None, 'Prescribed second joint c0,c1,s1,... (fully actuated); omit for the '
                    'passive joint.'),
        ParamSpec('waypoints', 128, 'Samples per period of the evaluation.', 'int', lo=16, hi=MAX_WAYPOINTS),
        TIME_LIMIT,
    ),
    'bode': (
        ParamSpec('wmin', 1e-2, 'Lowest drive frequency omega (rad/s).', 'double',
                  lo=FREQUENCY_RANGE[0], hi=FREQUENCY_RANGE[1]),
        ParamSpec('wmax', 1e2, 'Highest drive frequency omega (rad/s), above --wmin.', 'double',
                  lo=FREQUENCY_RANGE[0], hi=FREQUENCY_RANGE[1]),
        ParamSpec('points', 200, 'Frequencies, log-spaced from --wmin to --wmax.', 'int', lo=2, hi=MAX_BODE_POINTS),
    ),
    'ccf': (
        ParamSpec('component', 'x', 'Component of D(-A) to map.', 'string', choices=('x', 'y', 'theta')),
        ParamSpec('extent', 2.5, 'Half-width of the shape-space square |alpha1|, |alpha2| <= extent (rad).',
                  'double', lo=0.0, hi=MAX_JOINT_ANGLE, lo_open=True),
        ParamSpec('points', 101, 'Grid points per axis.', 'int', lo=3, hi=MAX_CCF_POINTS),
        _drive_spec('alpha1', None, 'Overlay the gait with this drive c0,c1,s1,... (needs --period).'),
        _drive_spec('alpha2', None, 'Second joint c0,c1,s1,... of the overlay (fully actuated; needs --alpha1).'),
        ParamSpec('period', None, 'Period T of the overlaid gait (s; needs --alpha1).', 'double',
                  lo=PERIOD_RANGE[0], hi=PERIOD_RANGE[1]),
        TIME_LIMIT,
    ),
    'optimize': (
        ParamSpec('power', 1e-3, 'Fully actuated: execute the optimal gait at this constant power; speed-at-power: '
                  'the average power budget.', 'double',
                  lo=0.0, hi=1e6, lo_open=True),
    ),
    'study': (      # compare and figures
        ParamSpec('swimmer', 'both', 'Swimmer(s) to compare: purcell, tlink, both (the two), or any swimmer with a '
                  'passive joint: a preset of config/swimmers, a definition file PATH.yaml or the definition text '
                  '(the CCF predictions and maps need three links: docs/results.md).', 'string'),
        ParamSpec('frequencies', 31, 'Gaits per frequency sweep (odd, so the reference gait is one of them).',
                  'int', lo=3, hi=MAX_SWEEP_POINTS, odd=True),
        ParamSpec('frequency_span', 1.5, 'Decades either side of the reference frequency.', 'double',
                  lo=0.0, hi=4.0, lo_open=True),
        ParamSpec('scales', [0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2],
                  'Comma-separated scale factors of the optimal drive.', 'double_array',
                  lo=0.0, hi=10.0, lo_open=True, max_length=MAX_SCALES),
        ParamSpec('dpi', 130, 'Resolution of the figures (dots per inch).', 'int', lo=30, hi=600),
    ),
    'pareto': (
        ParamSpec('swimmer', 'purcell', 'Swimmer(s) of the front: purcell, tlink, both (the two), or any swimmer '
                  'with a passive joint: a preset of config/swimmers or a definition file PATH.yaml.', 'string'),
        ParamSpec('points', 8, 'Points of the front.', 'int', lo=2, hi=40),
    ),
    'convergence': (
        ParamSpec('swimmer', 'both', 'Swimmer(s): purcell, tlink, both (the two), or any swimmer with a passive '
                  'joint: a preset of config/swimmers or a definition file PATH.yaml.', 'string'),
        ParamSpec('orders', [2, 4, 6, 8, 12, 16], 'Fourier orders, each optimization warm-started from the '
                  'previous one.', 'double_array', lo=1, hi=MAX_FOURIER_ORDER, max_length=MAX_FOURIER_ORDER),
    ),
    'chains': (
        ParamSpec('fourier_order', 4, 'Fourier order of the four-link optima.', 'int', lo=1, hi=MAX_FOURIER_ORDER),
        ParamSpec('sweep_order', 2, 'Fourier order of the stiffness and link-length sweeps.', 'int',
                  lo=1, hi=MAX_FOURIER_ORDER),
    ),
    'analyze': (
        ParamSpec('skip_cycles', 1, 'Complete cycles left out at the start (the blend into a new gait); fewer '
                  'than the recording holds.', 'int', lo=0, hi=MAX_SKIP_CYCLES),
    ),
}


def cli_param(command: str, name: str) -> ParamSpec:
    """The spec of a subcommand's input (``cli_param('bode', 'points')``)."""
    return find(CLI_PARAMS[command], name)


def swimmer_choices(kinds, presets) -> tuple:
    """The swimmer names: the physics kinds, then the presets not already among them."""
    return tuple(kinds) + tuple(p for p in presets if p not in kinds)


# The model of a swimmer: the table every node and swimmer command shares.
MODEL_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('swimmer', 'purcell', 'Swimmer: purcell (three collinear links), tlink (link 3 is a crossbar '
              'pinned at its midpoint, perpendicular at rest), chain (serial links of link_lengths; on the command '
              'line the joints listed in --passive are passive and the others driven, in the nodes joint 1 is '
              'driven and the others passive with stiffness), a preset of config/swimmers, a definition file '
              'PATH.yaml or the definition text itself (config/swimmers schema; a preset, file or text defines '
              'links, drag and every joint itself).', 'string',
              choices=swimmer_choices(SWIMMER_KINDS, preset_names()), paths=True),
    ParamSpec('stiffness', 0.01, 'Torsional spring stiffness k of the passive joints '
              '(torque per rad, in the units of the drag model; c = 1, total length 1).', 'double',
              lo=STIFFNESS_RANGE[0], hi=STIFFNESS_RANGE[1]),
    ParamSpec('drag_ratio', 2.0, 'Resistive force theory ratio of lateral to tangential drag per '
              'unit length (2 for slender bodies).', 'double', lo=1e-3, hi=1e3),
    ParamSpec('drag_coefficient', 1.0, 'Tangential drag force per unit length and unit speed, c.',
              'double', lo=1e-6, hi=1e6),
    ParamSpec('link_lengths', [1 / 3, 1 / 3, 1 / 3], 'Lengths of links 1..N (purcell and tlink: three, '
              'link 2 the middle one; chain: N >= 2).', 'double_array', lo=1e-3, hi=1e3,
              min_length=2, max_length=MAX_LINKS),
)
# The gait_optimizer node.
OPTIMIZER_PARAMS: tuple[ParamSpec, ...] = MODEL_PARAMS + (
    ParamSpec('fourier_order', 4, 'Number of harmonics n of each drive alpha_j(t) = a0 + sum_i '
              'a_i cos(2 pi i t/T) + b_i sin(2 pi i t/T).', 'int', lo=1, hi=MAX_FOURIER_ORDER),
    ParamSpec('joint_limit', 2.0, 'Bound on every |alpha_j| along the whole cycle (rad).',
              'double', lo=MIN_JOINT_LIMIT, hi=MAX_JOINT_ANGLE),
    ParamSpec('frame', DEFAULT_FRAME, 'Body frame in which displacement and speed are measured and '
              'optimized.', 'string', choices=tuple(FRAMES)),
    ParamSpec('waypoints', 100, 'Samples per period of the published ~/optimal_gait.', 'int',
              lo=16, hi=MAX_WAYPOINTS),
    ParamSpec('max_iterations', 200, 'Iteration limit of the optimizer.', 'int', lo=1, hi=100000),
    ParamSpec('time_limit', 3600.0, 'Wall-time budget of one optimization (s); beyond it the run stops at its '
              'next objective evaluation and fails (CLI: exit code 1; node: success false, the latched results '
              'unchanged).', 'double', lo=TIME_LIMIT_RANGE[0], hi=86400.0),
)

# The swimmer_simulator node: the model, output rates, pacing, initial state, integration.
SIMULATOR_PARAMS: tuple[ParamSpec, ...] = MODEL_PARAMS + (
    ParamSpec('swimmer_file', '', 'Deprecated alias of swimmer (a PATH.yaml or a preset name), accepted for '
              'one more release: when set it is used instead of swimmer, with a warning. Empty: swimmer.',
              'string'),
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
    ParamSpec('initial_shape', [], 'Initial joint angles alpha1 .. alpha{N-1} (rad), one per joint of the '
              'swimmer (empty: every joint at 0); the driven joints\' entries are ignored (they follow the '
              'drive from the gait\'s first point).', 'double_array',
              lo=-math.pi, hi=math.pi, min_length=0, max_length=MAX_LINKS - 1),
    ParamSpec('transition_time', 1.0, 'A new gait is blended in over this time (s, C2 smooth) '
              'from the running one.', 'double', lo=0.0, hi=1e4),
    ParamSpec('gait_switch', 'nearest_phase', 'When a new gait takes over a running one: nearest_phase (at once, '
              'joining at the phase whose angles and rates are closest to the running drive\'s) or '
              'cycle_boundary (at the running gait\'s next phase 0, the new gait from its own phase 0: the '
              'switch of the offline navigator); either way blended over transition_time.', 'string',
              choices=('nearest_phase', 'cycle_boundary')),
    ParamSpec('max_cycles', 0, 'Stop (hold, stop publishing) after this many whole cycles of the '
              'current gait; 0 = run forever.  A new gait or ~/reset restarts.', 'int', lo=0, hi=10 ** 9),
    replace(find(OPTIMIZER_PARAMS, 'frame'), description='Body frame of the per-cycle displacement and speed in '
            '~/status (compare with the optimizer in the same frame).'),
    ParamSpec('integrator', 'collocation', 'collocation (adaptive Chebyshev collocation, fast) or '
              'dop853 (scipy solve_ivp, slow reference).', 'string', choices=('collocation', 'dop853')),
    ParamSpec('tolerance', 1e-9, 'Integration error tolerance (rad; position per body length).',
              'double', lo=1e-13, hi=1e-3),
    ParamSpec('integration_budget', 10.0, 'Wall seconds the integrator may spend on one output batch; '
              'beyond it the swim stops with status ERROR.', 'double', lo=0.0, hi=3600.0, lo_open=True),
    ParamSpec('adopt_gait_swimmer', False, 'A gait made for another swimmer (its header.frame_id '
              'swimmer:NAME) switches the model to that swimmer; false: such a gait is refused.', 'bool'),
    ParamSpec('world_frame', 'world', 'frame_id of pose, odom, markers and the root of /tf.', 'string'),
    ParamSpec('body_frame', 'middle_link', 'child_frame_id of odom (the middle link).', 'string'),
)


MODEL_OVERRIDES = ('link_lengths', 'drag_ratio', 'drag_coefficient', 'stiffness')
"""MODEL_PARAMS that build a purcell, tlink or chain swimmer (a preset or file defines them itself)."""


def model_from(values: dict):
    """The physics Swimmer for a dict of MODEL_PARAMS values (raises ValueError with a reason).

    purcell | tlink | chain are built from link_lengths, drag and stiffness (chain: joint 1 driven,
    every other joint passive); a preset name, PATH.yaml or definition text through ``physics.resolve_swimmer`` (its
    definition holds the geometry, drag and joints, and the other model values are not used).
    """
    from passive_swimmer_ros.physics import make_swimmer, resolve_swimmer
    name = str(values['swimmer']).strip()
    if name.lower() in ('purcell', 'tlink', 'chain'):
        return make_swimmer(name.lower(), link_lengths=tuple(values['link_lengths']),
                            drag_ratio=values['drag_ratio'], drag_coefficient=values['drag_coefficient'],
                            stiffness=values['stiffness'])
    return resolve_swimmer(name)


def model_error(values: dict) -> str | None:
    """Why a node's set of model values (MODEL_PARAMS, swimmer_file) does not make a swimmer, or None."""
    try:
        node_swimmer(values)
    except ValueError as exc:
        return f'swimmer model refused: {exc}'
    return None


PER_JOINT_PARAMS = ('initial_shape',)
"""Node parameters holding one value per joint (N-1 of the current swimmer; empty = the default)."""


def joint_count_error(values: dict, swimmer) -> str | None:
    """Why a per-joint parameter of ``values`` does not have one value per joint of ``swimmer``, or None."""
    n = swimmer.joint_count
    for name in PER_JOINT_PARAMS:
        got = values.get(name)
        if got and len(got) != n:
            return (f'{name} must have {n} values, one per joint of swimmer {swimmer.name} (alpha1..alpha{n}), '
                    f'or be empty (got {len(got)})')
    return None


def swimmer_label(values: dict) -> str:
    """The node's swimmer for a log line: its value, or for a definition text the definition's name."""
    text = str(values.get('swimmer_file') or values.get('swimmer') or '').strip()
    if not definition_text(text):
        return text
    try:
        return f'{node_swimmer(values).name} (definition text)'
    except ValueError:
        return shown(text)


# bag_player's playback window (rosbag2 PlayOptions playback_duration / playback_until_timestamp).
PLAYBACK_WINDOW_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('playback_duration', -1.0, 'Play at most this many seconds of the bag, counted from the '
              'start (start_offset included) in bag time; negative = no limit; 0 = nothing (unless '
              'playback_until_timestamp is later). With playback_until_timestamp the later of the two '
              'ends playback (rosbag2\'s rule).', 'double', lo=-1.0, hi=1e9, read_only=True),
    ParamSpec('playback_until_timestamp', -1, 'Play no message recorded after this time (nanoseconds '
              'since the epoch, in the bag\'s time); negative = no limit.', 'int', lo=-1, hi=2 ** 63 - 1,
              read_only=True),
)


# foxglove_server (nodes/foxglove_server.py); read only: restart the node to change them.  The names
# and defaults follow foxglove_bridge's where it has one (docs/ros.md lists the differences).
FOXGLOVE_CAPABILITIES = ('clientPublish', 'parameters', 'parametersSubscribe', 'services', 'connectionGraph')
"""foxglove_bridge's capability names that foxglove_server offers ('time' joins with use_sim_time)."""

FOXGLOVE_PARAMS = (
    ParamSpec('port', 8765, 'WebSocket port of the Foxglove server (0: any free port, logged at start).', 'int',
              lo=0, hi=65535, read_only=True),
    ParamSpec('address', '127.0.0.1', 'Address the WebSocket server binds (default 127.0.0.1: nothing is '
              'exposed beyond this machine unless asked).', 'string', read_only=True),
    RegexListSpec('topic_whitelist', ['.*'], 'Topics served as channels: a topic whose whole name matches one '
                  'of these is served (default: every topic of the graph).', read_only=True),
    RegexListSpec('topic_blacklist', [], 'Topics never served: a topic whose whole name matches one of these is '
                  'left out even if topic_whitelist takes it.', read_only=True),
    RegexListSpec('service_whitelist', ['.*'], 'Services a client may call (whole-name matches).', read_only=True),
    RegexListSpec('param_whitelist', ['.*'], "Parameters a client may get, set and subscribe, as "
                  "'/node.parameter' (whole-name matches).", read_only=True),
    RegexListSpec('client_topic_whitelist', ['.*'], 'Topics a client may publish on (whole-name matches).',
                  read_only=True),
    ChoiceListSpec('capabilities', list(FOXGLOVE_CAPABILITIES), 'Capabilities offered to clients (time is '
                   'added when use_sim_time is true).', choices=FOXGLOVE_CAPABILITIES, read_only=True),
    ParamSpec('include_hidden', False, 'Also serve hidden topics and services (a name part starting with _).',
              'bool', read_only=True),
    ParamSpec('min_qos_depth', 1, 'Smallest history depth of a subscription.', 'int', lo=1, hi=100000,
              read_only=True),
    ParamSpec('max_qos_depth', 25, 'Largest history depth of a subscription.', 'int', lo=1, hi=100000,
              read_only=True),
    ParamSpec('message_backlog_size', 1024, 'Messages buffered per client; a client that reads slower than '
              'the data arrives loses the oldest ones (the send buffer is bounded).', 'int', lo=1, hi=1000000,
              read_only=True),
)


def _shipped_libraries() -> tuple:
    """The swimmers with a gait library shipped in navigation/libraries (NAME.json), read from the folder."""
    from pathlib import Path
    folder = Path(__file__).resolve().parent / 'navigation' / 'libraries'
    return tuple(sorted(p.stem for p in folder.glob('*.json')))


# navigator (nodes/navigator.py): the gait library, the feedback law and the goal defaults.
NAVIGATOR_PARAMS = (
    ParamSpec('swimmer', 'purcell', 'Swimmer whose shipped gait library is used (the simulator must run the same '
              'swimmer: its gaits are tagged swimmer:NAME).', 'string', choices=_shipped_libraries()),
    ParamSpec('library_file', '', 'A gait library JSON (passive-swimmer library --out FILE) that replaces the '
              'shipped one; empty: the shipped library of swimmer.', 'string'),
    ParamSpec('law', 'auto', 'Feedback law: pursuit (pure pursuit on curvature), lookahead (the library gait whose '
              'repeated path reaches the goal first) or auto (the one measured for the body: lookahead for the '
              'T-link, else pursuit).', 'string', choices=('auto', 'pursuit', 'lookahead')),
    ParamSpec('tolerance', 0.05, 'Default goal tolerance: reached when the body centroid is this close at a '
              'decision (BL).', 'double', lo=0.0, hi=10.0, lo_open=True, hi_open=True),
    ParamSpec('heading_tolerance', 0.3, 'Default heading tolerance of a goal with use_heading (rad).', 'double',
              lo=0.0, hi=math.pi, lo_open=True),
    ParamSpec('max_cycles', 3000, 'Default limit of a goal: not reached after this many gait cycles.', 'int',
              lo=1, hi=10 ** 6),
    ParamSpec('pose_timeout', 10.0, 'A goal fails (no pose) when the simulator has published no pose for this '
              'many wall seconds while it runs.', 'double', lo=0.0, hi=3600.0, lo_open=True),
    ParamSpec('waypoints', 64, 'Samples per period of the published gait (uniform; the simulator interpolates '
              'them trigonometrically, exact for the library\'s Fourier drives).', 'int', lo=16, hi=MAX_WAYPOINTS),
    ParamSpec('world_frame', 'world', 'The frame of goals (an empty frame_id means it), pose, paths and markers.',
              'string'),
    ParamSpec('simulator_status', 'swimmer_simulator/status', "The simulator's ~/status topic: a gait it rejects or "
              'a failed simulation ends the goal.', 'string', read_only=True),
    ParamSpec('hold_at_end', False, "When a goal ends (reached, cancelled, not reached, failed; not when a new goal "
              "preempts it) call the simulator's ~/hold: the swimmer stops at its gait's next phase 0; the next "
              'goal swims again.', 'bool'),
    ParamSpec('simulator_hold', 'swimmer_simulator/hold', "The simulator's ~/hold service (std_srvs/Trigger), "
              'called with hold_at_end.', 'string', read_only=True),
)


def node_swimmer(values: dict):
    """A node's Swimmer: ``swimmer`` (a kind with the model parameters, a preset, a PATH.yaml or the
    definition text); the deprecated alias ``swimmer_file``, when set, instead.

    Raises ValueError with a reason.
    """
    alias = str(values.get('swimmer_file') or '').strip()
    if not alias:
        return model_from(values)
    from passive_swimmer_ros.physics.definition import resolve_swimmer
    return resolve_swimmer(alias)
