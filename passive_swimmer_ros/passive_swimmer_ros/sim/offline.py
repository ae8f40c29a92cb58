"""A swim written straight to a rosbag2 bag, without ROS or DDS (``passive-swimmer simulate``).

:func:`simulate_to_bag` runs the simulator's integrator (:class:`~passive_swimmer_ros.physics.
simulation.SwimmerSim`, the same drive and limit-cycle replay as the swimmer_simulator node)
over whole cycles of one gait and writes what the node publishes with ``publish_clock`` on --
``/joint_states``, ``/pose``, ``/odom``, ``/markers``, ``/clock``, the same CDR layouts
(:mod:`passive_swimmer_ros.sim.rows`) -- plus the latched gait the simulator followed
(``/gait_optimizer/optimal_gait``, ``/gait_optimizer/fourier_coefficients`` and
``/gait_optimizer/summary`` when the gait was optimized, ``/gait`` for a gait file), as a
rosbag2 (MCAP) bag with the package's bag writer.  Header stamps and /clock are simulation time
from 0, as in the bring-up's bags; log times are ``start + simulation time`` (ns since the epoch).

Messages are appended to the MCAP chunks in blocks built with numpy (one record header per row,
filled as columns), every topic's messages of one window of WINDOW output steps together, so
writing costs well under a microsecond per message instead of the per-message path of the
recorder; the file is in log-time order up to one window (5 s at 100 Hz), and its readers
(rosbags, mcap, the package's BagReader) return messages in log-time order from the indexes.
"""
from __future__ import annotations

import math
import time
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from passive_swimmer_ros.bag.metadata import TopicInfo
from passive_swimmer_ros.bag.qos import QosProfile
from passive_swimmer_ros.bag.writer import BagWriter
from passive_swimmer_ros.codec import encode_values
from passive_swimmer_ros.physics.drive import Drive, Gait
from passive_swimmer_ros.physics.simulation import SwimmerSim
from passive_swimmer_ros.sim.cdr import default_message, typestore
from passive_swimmer_ros.sim.rows import ORDER, TOPIC_NAMES, TOPIC_TYPES, OutputRows

BATCH = 2000
"""Output steps integrated and written per block."""
WINDOW = 500
"""Output steps whose messages are written together (the file is in time order up to one window)."""
STREAM = QosProfile(history='keep_last', depth=1000, reliability='reliable', durability='volatile')
"""What the simulator offers on its output topics (nodes/qos.py STREAM_QOS)."""
LATCHED = QosProfile(history='keep_last', depth=1, reliability='reliable', durability='transient_local')
"""What the optimizer offers on its results (nodes/qos.py LATCHED_QOS)."""
OPTIMIZER = '/gait_optimizer'

_RECORD = np.dtype([('op', 'u1'), ('length', '<u8'), ('channel', '<u2'), ('sequence', '<u4'),
                    ('log_time', '<u8'), ('publish_time', '<u8')])
"""An MCAP Message record header (31 bytes)."""


@dataclass
class SimulationRun:
    """What :func:`simulate_to_bag` wrote and how fast."""

    bag: Path
    cycles: int
    period: float
    sim_seconds: float
    wall_seconds: float
    message_counts: dict = field(default_factory=dict)
    final_pose: tuple = ()

    @property
    def real_time_factor(self) -> float:
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else math.inf

    @property
    def message_count(self) -> int:
        return int(sum(self.message_counts.values()))

    def to_dict(self) -> dict:
        return {'bag': str(self.bag), 'cycles': self.cycles, 'period': self.period,
                'sim_seconds': self.sim_seconds, 'wall_seconds': self.wall_seconds,
                'real_time_factor': self.real_time_factor, 'message_count': self.message_count,
                'message_counts': dict(self.message_counts), 'final_pose': list(self.final_pose)}


def _divisor(rate: float, sub_rate: float, name: str) -> int:
    if sub_rate <= 0:
        return 0
    every = rate / sub_rate
    steps = int(round(every))
    if steps < 1 or abs(every - steps) > 1e-9 * every:
        raise ValueError(f'{name} {sub_rate:g} Hz must divide rate {rate:g} Hz')
    return steps


class _BlockWriter:
    """Appends rows of serialized messages to a BagWriter's current MCAP file, many at once."""

    def __init__(self, bag: BagWriter):
        self.bag = bag

    def write(self, blocks: list[tuple[int, np.ndarray, np.ndarray]], steps: np.ndarray) -> None:
        """``blocks``: (channel id, log times int64 (n,), rows uint8 (n, size), step of each row (n,)).

        Written in windows of WINDOW steps, every topic's rows of a window together (topics in the
        given order), so the file is in time order up to one window.
        """
        blocks = [b for b in blocks if b[1].size]
        if not blocks:
            return
        records = []
        for channel, log_times, rows, _ in blocks:
            n, size = rows.shape
            head = np.zeros(n, _RECORD)
            head['op'] = 5
            head['length'] = 22 + size
            head['channel'] = channel
            head['log_time'] = log_times
            head['publish_time'] = log_times
            records.append(np.concatenate([head.view(np.uint8).reshape(n, _RECORD.itemsize), rows], axis=1))
        edges = np.arange(int(steps[0]), int(steps[-1]) + WINDOW, WINDOW)
        cuts = [np.searchsorted(b[3], edges) for b in blocks]
        for w in range(edges.size - 1):
            for (channel, log_times, _, _), rec, cut in zip(blocks, records, cuts):
                i, j = cut[w], cut[w + 1]
                if j > i:
                    self._append(channel, log_times[i:j], rec[i:j])

    def _append(self, channel: int, log_times: np.ndarray, records: np.ndarray) -> None:
        """Records of one channel into the current chunk of the bag's McapFileWriter, with the
        message index entries add_message keeps (log time, offset; held in an array('Q') instead of
        a list: McapFileWriter's chunk writer reads either); the chunk is closed (and the next
        begun) whenever a message starts at or beyond the chunk size.
        """
        f = self.bag._file
        n, size = records.shape
        i = 0
        while i < n:
            base = len(f._chunk)
            j = min(n, i + max(0, -(-(f._chunk_size - base) // size)) + 1)   # through the closing message
            f._chunk += memoryview(records[i:j]).cast('B')
            pairs = np.empty(2 * (j - i), np.uint64)
            pairs[0::2] = log_times[i:j]
            pairs[1::2] = base + size * np.arange(j - i)
            index = f._index[channel]
            if not isinstance(index, array):       # a list after each chunk: the same entries as an array
                index = f._index[channel] = array('Q', index)
            index.frombytes(pairs.astype('<u8', copy=False).tobytes())
            if int(pairs[-1]) >= f._chunk_size:
                f._write_chunk()
            i = j


def _trajectory_message(joint_names, t, r, r_dot, period: float):
    """trajectory_msgs/JointTrajectory of one period, endpoint included (as the optimizer's)."""
    store = typestore()
    msg = default_message('trajectory_msgs/msg/JointTrajectory')
    msg.joint_names = list(joint_names)
    t = np.append(np.asarray(t, float), period)
    r = np.vstack([r, r[:1]])
    r_dot = np.vstack([r_dot, r_dot[:1]])
    Point = store.types['trajectory_msgs/msg/JointTrajectoryPoint']
    Duration = store.types['builtin_interfaces/msg/Duration']
    for tk, rk, vk in zip(t, r, r_dot):
        ns = int(round(tk * 1e9))
        msg.points.append(Point(positions=np.asarray(rk, float), velocities=np.asarray(vk, float),
                                accelerations=np.zeros(0), effort=np.zeros(0),
                                time_from_start=Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
    return msg


def _coefficients_message(alpha1, alpha2, period: float, joint_names):
    """std_msgs/Float64MultiArray in the optimizer's labelled layout (2 x (2n+2))."""
    store = typestore()
    a1 = [float(x) for x in alpha1]
    a2 = [float(x) for x in alpha2]
    n = max(len(a1), len(a2))
    a1 += [0.0] * (n - len(a1))
    a2 += [0.0] * (n - len(a2))
    order = (n - 1) // 2
    labels = ['period', 'c0'] + [f'{p}{i}' for i in range(1, order + 1) for p in ('c', 's')]
    Dim = store.types['std_msgs/msg/MultiArrayDimension']
    msg = default_message('std_msgs/msg/Float64MultiArray')
    msg.layout.dim = [Dim(label='joint:' + ','.join(joint_names), size=2, stride=2 * (n + 1)),
                      Dim(label=','.join(labels), size=n + 1, stride=n + 1)]
    msg.data = np.array([float(period)] + a1 + [float(period)] + a2)
    return msg


def _summary_message(result, values: dict):
    """diagnostic_msgs/DiagnosticStatus as the optimizer's ~/summary (level OK, the codec's values)."""
    store = typestore()
    KeyValue = store.types['diagnostic_msgs/msg/KeyValue']
    msg = default_message('diagnostic_msgs/msg/DiagnosticStatus')
    msg.level = 0 if result.converged else 1
    msg.name = OPTIMIZER
    msg.message = result.message if result.converged else f'not converged: {result.message}'
    msg.hardware_id = str(values.get('swimmer', ''))
    msg.values = [KeyValue(key=k, value=v) for k, v in encode_values(values)]
    return msg


def _summary_values(result, params: dict) -> dict:
    """The figures of ~/summary (gait_optimizer._publish_summary's keys)."""
    from passive_swimmer_ros.nodes.optimize_interface import summary_figures
    values = {'objective': result.objective}
    for k, v in summary_figures(result).items():
        if isinstance(v, dict):
            for kk, vv in v.items():
                values.setdefault(kk if kk not in values else f'{k}.{kk}', vv)
        else:
            values[k] = v
    values['period'] = result.period
    values['alpha1_coefficients'] = result.alpha1_coefficients
    values['alpha2_coefficients'] = result.alpha2_coefficients
    for k, v in params.items():
        values.setdefault(k, v)
    return {k: v for k, v in values.items() if v is not None}


def simulate_to_bag(swimmer, gait: Gait, cycles: int, bag_dir, *, rate: float = 100.0, pose_rate: float = 0.0,
                    marker_rate: float = 10.0, clock: bool = True, world_frame: str = 'world',
                    body_frame: str = 'middle_link', tolerance: float = 1e-9, integrator: str = 'collocation',
                    optimization=None, params: dict | None = None, trajectory=None, compression: str = 'none',
                    progress=None) -> SimulationRun:
    """Swim ``cycles`` whole cycles of ``gait`` from rest and write the bag ``bag_dir``.

    ``optimization`` (an OptimizationResult) adds the optimizer's latched topics; otherwise
    ``trajectory`` ((joint names, t, r, r_dot)) is written as the latched ``/gait``.
    Raises ValueError for bad arguments (BagError for a bag directory that cannot be made).
    """
    if not 1 <= int(cycles) <= 10 ** 7:
        raise ValueError(f'cycles must be in 1..1e7 (got {cycles})')
    if not 0 < rate <= 1e5:
        raise ValueError(f'rate must be in (0, 1e5] Hz (got {rate:g})')
    pose_every = _divisor(rate, pose_rate, 'pose_rate') or 1
    marker_every = _divisor(rate, marker_rate, 'marker_rate')
    period = float(gait.period)
    t_finish = int(cycles) * period
    n_steps = int(math.floor(t_finish * rate + 1e-9)) + 1
    out_rows = OutputRows(swimmer, world_frame, body_frame)
    sim = SwimmerSim(swimmer, tolerance=tolerance, integrator=integrator)
    sim.start(Drive(gait, 0.0), 0.0)
    counts = {}
    wall0 = time.perf_counter()
    start_ns = time.time_ns()
    with BagWriter(bag_dir, compression=compression) as bag:
        blocks = _BlockWriter(bag)
        latched = []
        if optimization is not None:
            res = optimization
            t, r, r_dot = res.sample(int((params or {}).get('waypoints', 100)))
            names = list(swimmer.joint_names)
            latched = [(f'{OPTIMIZER}/optimal_gait', 'trajectory_msgs/msg/JointTrajectory',
                        _trajectory_message(names, t, r, r_dot, float(res.period))),
                       (f'{OPTIMIZER}/fourier_coefficients', 'std_msgs/msg/Float64MultiArray',
                        _coefficients_message(res.alpha1_coefficients, res.alpha2_coefficients, res.period, names)),
                       (f'{OPTIMIZER}/summary', 'diagnostic_msgs/msg/DiagnosticStatus',
                        _summary_message(res, _summary_values(res, params or {})))]
        elif trajectory is not None:
            names, t, r, r_dot = trajectory
            latched = [('/gait', 'trajectory_msgs/msg/JointTrajectory',
                        _trajectory_message(names, t, r, r_dot, period))]
        store = typestore()
        for topic, type_name, msg in latched:
            tid = bag.add_topic(TopicInfo(topic, type_name, (LATCHED,)))
            bag.write(tid, bytes(store.serialize_cdr(msg, type_name)), start_ns, start_ns)
            counts[topic] = 1
        keys = [k for k in ORDER if k != 'clock' or clock]
        if marker_every == 0:
            keys.remove('markers')
        ids = {}
        for key in keys:
            name = TOPIC_NAMES[key]
            name = name if name.startswith('/') else '/' + name
            ids[key] = bag.add_topic(TopicInfo(name, TOPIC_TYPES[key], (STREAM,)))
            counts[name] = 0
        pose = (0.0, 0.0, 0.0)
        for k0 in range(0, n_steps, BATCH):
            k = np.arange(k0, min(n_steps, k0 + BATCH))
            times = k / rate
            out = sim.outputs(times)
            stamps = np.round(times * 1e9).astype(np.int64)
            rows = out_rows.serialize(out, stamps, k0, pose_every, marker_every, clock)
            block = []
            for key in keys:
                if rows.get(key) is None:
                    continue
                idx = rows['index_' + key]
                block.append((ids[key], start_ns + stamps[idx], rows[key], k[idx]))
                name = TOPIC_NAMES[key]
                counts[name if name.startswith('/') else '/' + name] += int(idx.size)
            blocks.write(block, k)
            sim.forget_before(float(times[-1]) - 1.5 * period)
            pose = tuple(float(x) for x in out['pose'][-1])
            if progress is not None:
                progress(float(times[-1]), t_finish)
    wall = time.perf_counter() - wall0
    return SimulationRun(Path(bag_dir), int(cycles), period, float((n_steps - 1) / rate), wall, counts, pose)
