"""Serialized (CDR) messages of a fixed layout, many at once, without ROS (rosbags' type store).

:class:`CdrLayout` builds a message of a ROS 2 Jazzy type with every field at its default,
lets the caller fix strings and sequence lengths, finds the byte offset of each varying field
once (unique sentinel values, verified by deserialising) and then fills rows of a uint8 array
with numpy: row i is one complete CDR message (encapsulation header included), the layout
rclpy's ``serialize_message`` gives for the same message (alignment padding is zero here; rclpy
leaves it unset).
"""
from __future__ import annotations

from functools import lru_cache
from typing import Any, Callable

import numpy as np

_SLOT_DTYPES = {'f8': np.dtype('<f8'), 'i4': np.dtype('<i4'), 'u4': np.dtype('<u4')}
_NUMPY_BASE = {'float64': np.float64, 'float32': np.float32, 'int8': np.int8, 'int16': np.int16,
               'int32': np.int32, 'int64': np.int64, 'uint8': np.uint8, 'uint16': np.uint16,
               'uint32': np.uint32, 'uint64': np.uint64, 'byte': np.uint8, 'char': np.uint8}


@lru_cache(maxsize=1)
def typestore():
    """The ROS 2 Jazzy message types (rosbags' built-in store: no ROS installation needed)."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def _default(desc) -> Any:
    from rosbags.typesys.base import Nodetype
    kind, rest = desc
    if kind == Nodetype.NAME:
        return default_message(rest)
    if kind == Nodetype.BASE:
        base = rest[0]
        if base == 'string':
            return ''
        if base == 'bool':
            return False
        if base in ('float64', 'float32'):
            return 0.0
        return 0
    inner, count = rest
    if kind == Nodetype.ARRAY:
        if inner[0] == Nodetype.BASE and inner[1][0] in _NUMPY_BASE:
            return np.zeros(count, dtype=_NUMPY_BASE[inner[1][0]])
        return [_default(inner) for _ in range(count)]
    if inner[0] == Nodetype.BASE and inner[1][0] in _NUMPY_BASE:   # SEQUENCE
        return np.zeros(0, dtype=_NUMPY_BASE[inner[1][0]])
    return []


def default_message(type_name: str):
    """A message of ``type_name`` (e.g. 'sensor_msgs/msg/JointState') with every field at its default."""
    store = typestore()
    _, fields = store.fielddefs[type_name]
    return store.types[type_name](**{name: _default(desc) for name, desc in fields})


def _walk(msg, path: str):
    """(object, last attribute or index) of a dotted path with optional [i] indices."""
    obj = msg
    parts = path.split('.')
    for part in parts[:-1]:
        if '[' in part:
            attr, idx = part[:-1].split('[')
            obj = getattr(obj, attr)[int(idx)]
        else:
            obj = getattr(obj, part)
    last = parts[-1]
    if '[' in last:
        attr, idx = last[:-1].split('[')
        return getattr(obj, attr), int(idx)
    return obj, last


def get_path(msg, path: str):
    obj, key = _walk(msg, path)
    return obj[key] if isinstance(key, int) else getattr(obj, key)


def set_path(msg, path: str, value) -> None:
    obj, key = _walk(msg, path)
    if isinstance(key, int):
        obj[key] = value
    else:
        setattr(obj, key, value)


class CdrLayout:
    """Many serialized messages of one layout.

    ``template`` is a message from :func:`default_message` with its strings and sequence lengths
    set; ``slots`` maps a name to (attribute path, dtype 'f8' | 'i4' | 'u4').  ``fill(n, name=array,
    ...)`` returns an (n, size) uint8 array of complete CDR messages.
    """

    def __init__(self, type_name: str, template, slots: dict[str, tuple[str, str]], seed: int = 12345):
        store = typestore()
        self.type_name = type_name
        self.slots = dict(slots)
        serialize: Callable = store.serialize_cdr
        rng = np.random.default_rng(seed)
        for _ in range(20):
            sentinels = {}
            for name, (path, dt) in self.slots.items():
                if dt == 'f8':
                    v = float(rng.uniform(1.0, 2.0) * 10.0 ** rng.integers(-200, 200))
                elif dt == 'i4':
                    v = int(rng.integers(1 << 24, (1 << 31) - 1))
                else:
                    v = int(rng.integers(1 << 24, 999_999_999))
                sentinels[name] = v
                set_path(template, path, v)
            raw = bytes(serialize(template, type_name))
            offsets = {}
            for name, (_, dt) in self.slots.items():
                pattern = np.array([sentinels[name]], dtype=_SLOT_DTYPES[dt]).tobytes()
                pos = raw.find(pattern)
                if pos < 0 or raw.find(pattern, pos + 1) >= 0:
                    break
                offsets[name] = pos
            else:
                break
        else:  # pragma: no cover - practically impossible
            raise RuntimeError(f'cannot locate the CDR slots of {type_name}')
        self.template = np.frombuffer(raw, dtype=np.uint8).copy()
        self.size = len(raw)
        self.offsets = offsets
        test = {name: np.array([i + 0.5 if dt == 'f8' else i + 1])
                for i, (name, (_, dt)) in enumerate(self.slots.items())}
        back = store.deserialize_cdr(self.fill(1, **test)[0].tobytes(), type_name)
        for name, (path, _) in self.slots.items():
            if float(get_path(back, path)) != float(test[name][0]):
                raise RuntimeError(f'CDR slot {name} of {type_name} did not round-trip')

    def fill(self, n: int, **values) -> np.ndarray:
        """(n, size) uint8: the template n times with the named slots set (arrays of n or scalars)."""
        out = np.empty((n, self.size), np.uint8)
        out[:] = self.template
        for name, arr in values.items():
            dt = _SLOT_DTYPES[self.slots[name][1]]
            off = self.offsets[name]
            # the slot's bytes of every row seen as one (unaligned) column of its type: numpy casts in place
            out[:, off:off + dt.itemsize].view(dt)[:, 0] = arr
        return out


def stamp_parts(t_ns) -> tuple[np.ndarray, np.ndarray]:
    """int64 nanoseconds -> (sec int32, nanosec uint32) arrays."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    sec = np.floor_divide(t_ns, 1_000_000_000)
    return sec.astype(np.int32), (t_ns - sec * 1_000_000_000).astype(np.uint32)
