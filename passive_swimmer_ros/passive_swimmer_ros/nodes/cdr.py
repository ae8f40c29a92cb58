"""Raw CDR batches: many serialized messages of one fixed layout at once, filled with numpy.

The simulator publishes thousands of messages per second as raw CDR bytes; :class:`CdrBatch`
finds the byte offset of each varying field once and then fills rows of a uint8 array.
"""
from __future__ import annotations

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

_SLOT_DTYPES = {'f8': np.dtype('<f8'), 'i4': np.dtype('<i4'), 'u4': np.dtype('<u4')}


def _get_path(msg, path: str):
    """msg.a.b[i].c for a dotted path with optional [i] indices."""
    obj = msg
    for part in path.split('.'):
        if '[' in part:
            attr, idx = part[:-1].split('[')
            obj = getattr(obj, attr)[int(idx)]
        else:
            obj = getattr(obj, part)
    return obj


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
        test = {name: np.array([i + 0.5 if dt == 'f8' else i + 1])
                for i, (name, (_, dt)) in enumerate(self.slots.items())}
        back = deserialize_message(self.fill(1, **test)[0].tobytes(), self.msg_type)
        for name, (path, dt) in self.slots.items():
            got = _get_path(back, path)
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


def raw_publisher(publisher):
    """publisher.publish for serialized bytes without the per-call Python checks of rclpy.

    rclpy's Publisher.publish(bytes) ends in the pybind11 ``publish_raw``; calling it directly
    halves the cost per message.  The caller must stop using it before the publisher is
    destroyed.  Falls back to the public method if this rclpy version is laid out differently.
    """
    inner = getattr(publisher, '_Publisher__publisher', None)
    fn = getattr(inner, 'publish_raw', None)
    return fn if callable(fn) else publisher.publish
