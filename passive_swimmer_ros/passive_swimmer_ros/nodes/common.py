"""Shared helpers of the ROS 2 nodes: parameters, QoS, fast raw CDR batches, main() wrapper.

* Parameters are described once (:class:`ParamSpec`) and declared with a full
  ``ParameterDescriptor`` (description, additional constraints, FloatingPointRange /
  IntegerRange).  :class:`ParameterSet` installs an on-set callback that refuses bad values with
  a reason naming the parameter, the allowed values and the value that stays in force.  Numeric
  ranges are also checked by rclpy itself from the descriptor (its reason also names the
  parameter and the range); everything else (choices, exclusive bounds, arrays, the swimmer
  model as a whole) is checked by the callback.
* QoS: results are latched (RELIABLE, TRANSIENT_LOCAL, depth 1); streams are RELIABLE,
  VOLATILE with a deep queue so a recorder on loopback keeps up.
* :class:`CdrBatch` fills many serialized messages of a fixed layout at once with numpy (the
  simulator publishes thousands of messages per second as raw CDR bytes).
* :func:`run_node` is every executable's main(): --help, rclpy init, a MultiThreadedExecutor,
  clean exit on Ctrl-C / SIGTERM (no traceback; ExternalShutdownException handled), a clear
  one-line error and exit code 2 for bad start-up parameters.
"""
from __future__ import annotations

import os
import sys
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from passive_swimmer_ros.parameters import MODEL_PARAMS, ParamSpec, model_error, model_from  # noqa: F401 (re-exported for the nodes)

# --------------------------------------------------------------------------------------------
# Environment (no rclpy needed): keep DDS on loopback, find the message packages.
# --------------------------------------------------------------------------------------------


def ros_environment(domain_id: int | None = None, base: dict | None = None) -> dict:
    """Environment for a child ROS process: loopback-only discovery, a domain, AMENT_PREFIX_PATH.

    ``domain_id=None`` keeps ROS_DOMAIN_ID from ``base`` (default os.environ) if set.
    """
    env = dict(os.environ if base is None else base)
    prefix = sys.prefix
    ament = [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if prefix not in ament:
        ament.insert(0, prefix)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(ament)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') or 'LOCALHOST'
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(int(domain_id))
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.setdefault('MPLBACKEND', 'Agg')
    return env


def ensure_ament_prefix() -> None:
    """Make the venv prefix an ament prefix for this process (the PyPI wheels do not set it)."""
    ament = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in ament:
        os.environ['AMENT_PREFIX_PATH'] = os.pathsep.join([sys.prefix] + ament)


# --------------------------------------------------------------------------------------------
# rclpy side
# --------------------------------------------------------------------------------------------

import rclpy  # noqa: E402
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,  # noqa: E402
                                ParameterType, SetParametersResult)
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""Results: a subscriber that starts later still gets the last message."""

STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
"""joint_states, pose, odom, markers, /clock, progress: reliable with a deep queue."""

_PTYPE = {'double': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
          'string': ParameterType.PARAMETER_STRING, 'bool': ParameterType.PARAMETER_BOOL,
          'double_array': ParameterType.PARAMETER_DOUBLE_ARRAY}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    d = ParameterDescriptor(name=spec.name, type=_PTYPE[spec.kind], description=spec.description,
                            additional_constraints=spec.allowed(), read_only=spec.read_only)
    if spec.kind == 'double' and spec.lo is not None and spec.hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi),
                                                     step=0.0)]
    elif spec.kind == 'int' and spec.lo is not None and spec.hi is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return d


class StartupError(RuntimeError):
    """A node cannot start (bad parameter override, ...): printed as one line, exit code 2."""


class ParameterSet:
    """Declares ParamSpecs on a node and guards them with an on-set callback.

    ``cross_check(candidate: dict) -> reason | None`` validates the whole set (e.g. the swimmer
    model); ``on_change(changed: dict)`` runs after a successful set.
    """

    def __init__(self, node, specs: Iterable[ParamSpec], cross_check: Callable | None = None,
                 on_change: Callable | None = None):
        self.node = node
        self.specs = {s.name: s for s in specs}
        self.cross_check = cross_check
        self.on_change = on_change
        self.values: dict = {}
        from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
        for spec in self.specs.values():
            try:
                p = node.declare_parameter(spec.name, spec.default, descriptor(spec))
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                raise StartupError(f'bad parameter {spec.name}: {exc}; {spec.name} must be '
                                   f'{spec.allowed()} (default {spec.default!r})') from None
            value, err = spec.check(p.value)
            if err:
                raise StartupError(f'bad parameter override: {err}')
            self.values[spec.name] = value
        if cross_check is not None:
            err = cross_check(dict(self.values))
            if err:
                raise StartupError(f'bad parameters: {err}')
        node.add_on_set_parameters_callback(self._on_set)
        if hasattr(node, 'add_post_set_parameters_callback'):
            node.add_post_set_parameters_callback(self._post_set)
        self._pending: dict = {}

    def snapshot(self) -> dict:
        return {k: (list(v) if isinstance(v, list) else v) for k, v in self.values.items()}

    def _on_set(self, params) -> SetParametersResult:
        candidate = dict(self.values)
        changed = {}
        for p in params:
            spec = self.specs.get(p.name)
            if spec is None:
                continue   # use_sim_time and other rclpy parameters
            value, err = spec.check(p.value)
            if err:
                old = self.values.get(p.name)
                return SetParametersResult(successful=False, reason=f'{err}; keeping {p.name} = {old!r}')
            candidate[p.name] = value
            changed[p.name] = value
        if changed and self.cross_check is not None:
            err = self.cross_check(dict(candidate))
            if err:
                return SetParametersResult(successful=False, reason=f'{err}; keeping the previous values')
        self._pending = changed
        return SetParametersResult(successful=True)

    def _post_set(self, params) -> None:
        changed, self._pending = self._pending, {}
        if not changed:
            return
        self.values.update(changed)
        self.node.get_logger().info('parameters set: ' + ', '.join(f'{k}={v}' for k, v in changed.items()))
        if self.on_change is not None:
            self.on_change(changed)

    def usage(self) -> str:
        return format_parameters(self.specs.values())


def format_parameters(specs: Iterable[ParamSpec]) -> str:
    lines = []
    for s in specs:
        lines.append(f'  {s.name} ({s.kind}, default {s.default!r}): {s.description} '
                     f'Allowed: {s.allowed()}.')
    return '\n'.join(lines)


# --------------------------------------------------------------------------------------------
# Raw CDR batches
# --------------------------------------------------------------------------------------------

_SLOT_DTYPES = {'f8': np.dtype('<f8'), 'i4': np.dtype('<i4'), 'u4': np.dtype('<u4')}


def _set_path(msg, path: str, value):
    """Set msg.a.b[i].c = value for a dotted path with optional [i] indices."""
    obj = msg
    parts = path.split('.')
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if '[' in part:
            attr, idx = part[:-1].split('[')
            seq = getattr(obj, attr)
            if last:
                seq[int(idx)] = value
                setattr(obj, attr, seq)
            else:
                obj = seq[int(idx)]
        elif last:
            setattr(obj, part, value)
        else:
            obj = getattr(obj, part)


class CdrBatch:
    """Serialized messages of one fixed layout, many at once.

    ``template`` is a fully populated message (strings and sequence lengths fixed);
    ``slots`` maps a name to (attribute path, dtype 'f8' | 'i4' | 'u4').  The byte offset of each
    slot in the CDR payload is found by serializing the template with unique sentinel values,
    then verified by deserializing a filled message.  ``fill(n, name=array, ...)`` returns a
    (n, size) uint8 array: row i is a complete serialized message.
    """

    def __init__(self, template, slots: dict[str, tuple[str, str]], seed: int = 12345):
        from rclpy.serialization import deserialize_message, serialize_message
        self.msg_type = type(template)
        self.slots = dict(slots)
        rng = np.random.default_rng(seed)
        for attempt in range(20):
            sentinels = {}
            for name, (path, dt) in self.slots.items():
                if dt == 'f8':
                    v = float(rng.uniform(1.0, 2.0) * 10.0 ** rng.integers(-200, 200))
                elif dt == 'i4':
                    v = int(rng.integers(1 << 24, (1 << 31) - 1))
                else:
                    v = int(rng.integers(1 << 24, 999_999_999))
                sentinels[name] = v
                _set_path(template, path, v)
            raw = serialize_message(template)
            offsets = {}
            ok = True
            for name, (path, dt) in self.slots.items():
                pattern = np.array([sentinels[name]], dtype=_SLOT_DTYPES[dt]).tobytes()
                pos = raw.find(pattern)
                if pos < 0 or raw.find(pattern, pos + 1) >= 0:
                    ok = False
                    break
                offsets[name] = pos
            if ok:
                break
        else:  # pragma: no cover - practically impossible
            raise RuntimeError(f'cannot locate CDR slots of {self.msg_type.__name__}')
        self.template = np.frombuffer(raw, dtype=np.uint8).copy()
        self.size = len(raw)
        self.offsets = offsets
        # verify: fill with distinct values and read them back
        test = {name: np.array([i + 0.5 if dt == 'f8' else i + 1]) for i, (name, (_, dt)) in enumerate(self.slots.items())}
        back = deserialize_message(self.fill(1, **test)[0].tobytes(), self.msg_type)
        for name, (path, dt) in self.slots.items():
            got = eval('back.' + path)  # noqa: S307 - path is our own constant
            if float(got) != float(test[name][0]):
                raise RuntimeError(f'CDR slot {name} of {self.msg_type.__name__} did not round-trip')

    def fill(self, n: int, **values) -> np.ndarray:
        out = np.tile(self.template, (n, 1))
        for name, arr in values.items():
            dt = _SLOT_DTYPES[self.slots[name][1]]
            off = self.offsets[name]
            col = np.ascontiguousarray(np.broadcast_to(np.asarray(arr).astype(dt, copy=False), (n,)))
            out[:, off:off + dt.itemsize] = col.view(np.uint8).reshape(n, dt.itemsize)
        return out


def stamp_parts(t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """int64 nanoseconds -> (sec int32, nanosec uint32) arrays."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    sec = np.floor_divide(t_ns, 1_000_000_000)
    return sec.astype(np.int32), (t_ns - sec * 1_000_000_000).astype(np.uint32)


# --------------------------------------------------------------------------------------------
# main() wrapper
# --------------------------------------------------------------------------------------------

def wants_help(argv: Sequence[str]) -> bool:
    args = list(argv[1:])
    if '--ros-args' in args:
        args = args[:args.index('--ros-args')]
    return any(a in ('-h', '--help') for a in args)


def run_node(factory: Callable[[list], Any], name: str, usage: str, args: Sequence[str] | None = None,
             num_threads: int = 4) -> int:
    """Run one node until Ctrl-C / SIGTERM / external shutdown; returns the exit code.

    ``factory(non_ros_args)`` builds the node (may raise StartupError or ValueError).  A node
    may define ``close()``: it is called before destroy_node() to stop worker threads.
    """
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(usage)
        return 0
    ensure_ament_prefix()
    node = None
    executor = None
    rc = 0
    try:
        rclpy.init(args=argv)
        from rclpy.utilities import remove_ros_args
        node = factory(remove_ros_args(argv)[1:])
        executor = MultiThreadedExecutor(num_threads=num_threads)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (StartupError, ValueError) as exc:
        print(f'{name}: error: {exc}', file=sys.stderr)
        rc = 2
    finally:
        try:
            if node is not None:
                close = getattr(node, 'close', None)
                if close is not None:
                    close()
                node.destroy_node()
            if executor is not None:
                executor.shutdown(timeout_sec=2.0)
        except KeyboardInterrupt:
            pass
        except Exception as exc:  # noqa: BLE001 - never a traceback on the way out
            print(f'{name}: error during shutdown: {exc}', file=sys.stderr)
        finally:
            rclpy.try_shutdown()
    return rc
