"""Optimal gaits cached on disk, so a run does not redo an optimization it has done before.

:func:`optimize_cached` is :func:`~passive_swimmer_ros.optimize.optimizer.optimize_gait` plus a
cache: the entry of a run is named by the SHA-256 of everything that changes the answer --

* the swimmer definition (kind, link lengths, drag coefficient and ratio, each joint driven or
  passive with its stiffness, the name that labels the result);
* every optimizer setting: objective, frame, Fourier order, joint limit(s), waypoints,
  max_iterations and any further keyword (``power``, ...);
* the code: the package version, a fingerprint of the sources of ``physics/``, ``optimize/`` and
  ``parameters.py`` (any edit of the optimizer or the physics makes new entries), and the numpy
  and scipy versions --

so an entry is never reused for a different question.  Where: ``$PASSIVE_SWIMMER_CACHE_DIR`` if
set, else ``$XDG_CACHE_HOME/passive_swimmer_ros`` (default ``~/.cache/passive_swimmer_ros``);
entries are ``<folder>/optima/<key>.json``, safe to delete at any time.

An entry holds the result's fields (message, iterations, the ``extra`` figures, ...), the gait
(drive series, prescribed series of a fully actuated gait, period, frame, waypoints) and the
evaluation's figures.  Loading rebuilds the evaluation from the gait (one ``evaluate_chain``) and
checks it against the stored figures; an entry that cannot be read, is not valid JSON, describes
another question or does not reproduce its figures is ignored and recomputed (and replaced).
Entries are written atomically (a temporary file in the same folder, then ``os.replace``), so a
reader never sees half an entry.  Only successful results are stored (a failure or a cancelled
run is always recomputed).  The entry is also a gait file: ``period`` and ``drive_coefficients``
at its top level, as ``passive-swimmer optimize --json`` writes them.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT = 2
"""Entry layout version (a change makes new keys).  2: the result holds no three-link
``alpha1_coefficients`` / ``alpha2_coefficients`` (the gait is the evaluation's, by joint)."""
ENV_VAR = 'PASSIVE_SWIMMER_CACHE_DIR'
"""Environment variable that moves the cache folder."""
SUBDIR = 'optima'
RELATIVE_TOLERANCE = 1e-9
"""How closely the rebuilt evaluation must reproduce the stored figures."""

_PACKAGE = Path(__file__).resolve().parents[1]
_CODE_PARTS = ('physics', 'optimize', 'parameters.py', 'errors.py')
_code_version: str | None = None


def default_cache_dir() -> Path:
    """``$PASSIVE_SWIMMER_CACHE_DIR``, else ``$XDG_CACHE_HOME/passive_swimmer_ros``, else ``~/.cache/...``."""
    explicit = os.environ.get(ENV_VAR, '').strip()
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get('XDG_CACHE_HOME', '').strip()
    base = Path(xdg).expanduser() if xdg and os.path.isabs(os.path.expanduser(xdg)) else Path.home() / '.cache'
    return base / 'passive_swimmer_ros'


def _library_stamp(name: str) -> str:
    """A library's version without importing it: the bytes of its ``version.py`` (numpy, scipy)."""
    import importlib.util
    try:
        spec = importlib.util.find_spec(name)
        return hashlib.sha256((Path(spec.origin).parent / 'version.py').read_bytes()).hexdigest()
    except (AttributeError, ImportError, OSError, TypeError, ValueError):
        return 'unknown'


def code_version() -> str:
    """Fingerprint of the code that makes an optimum: package version, numpy and scipy versions, and
    every source file of physics/, optimize/, parameters.py and errors.py (path, size, modification
    time in ns: an edit changes it; a fresh copy of the same code only costs one recomputation).
    """
    global _code_version
    if _code_version is None:
        from .. import __version__
        h = hashlib.sha256(f'passive_swimmer_ros {__version__} numpy {np.__version__} '
                           f'scipy {_library_stamp("scipy")}\n'.encode())
        for part in _CODE_PARTS:
            p = _PACKAGE / part
            files = sorted(p.rglob('*.py')) if p.is_dir() else [p]
            for f in files:
                try:
                    st = f.stat()
                    stamp = f'{st.st_size} {st.st_mtime_ns}'
                except OSError:
                    stamp = '?'
                h.update(f'{f.relative_to(_PACKAGE).as_posix()} {stamp}\n'.encode())
        _code_version = h.hexdigest()
    return _code_version


def swimmer_key(swimmer) -> dict:
    """The swimmer's definition as plain data (what changes its physics, and its name)."""
    return {'kind': swimmer.kind, 'name': swimmer.name,
            'link_lengths': [float(v) for v in swimmer.link_lengths],
            'drag_coefficient': float(swimmer.drag_coefficient), 'drag_ratio': float(swimmer.drag_ratio),
            'joints': [None if k is None else float(k) for k in swimmer.joints]}


def _plain(value):
    """Settings as canonical JSON data (floats exact); TypeError for what cannot be keyed."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, (bool, np.bool_, str)):
        return value if not isinstance(value, np.bool_) else bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else repr(v)
    raise TypeError(f'{type(value).__name__} is not a cacheable setting')


def question(swimmer, objective='speed', fourier_order=4, joint_limit=2.0, frame=None, waypoints=100,
             max_iterations=200, **kw) -> dict:
    """Everything that changes the optimum of :func:`optimize_gait` with these arguments (the key's text)."""
    from ..physics.frames import DEFAULT_FRAME, check_frame
    lim = np.ravel(np.asarray(joint_limit, float))
    return {'format': FORMAT, 'code': code_version(), 'swimmer': swimmer_key(swimmer),
            'objective': str(objective).strip().lower().replace('_', '-'),
            'frame': check_frame(DEFAULT_FRAME if frame is None else frame),
            'fourier_order': int(fourier_order),
            'joint_limit': [float(v) for v in (lim if lim.size > 1 else lim[:1])],
            'waypoints': int(waypoints), 'max_iterations': int(max_iterations), 'options': _plain(kw)}


def key_of(q: dict) -> str:
    return hashlib.sha256(json.dumps(q, sort_keys=True, separators=(',', ':')).encode()).hexdigest()


@dataclass
class CacheInfo:
    """What the cache did for one run: ``status`` 'hit' | 'stored' | 'off' | 'not stored'."""

    status: str
    path: Path | None = None
    note: str = ''

    @property
    def hit(self) -> bool:
        return self.status == 'hit'

    def to_dict(self) -> dict:
        return {'status': self.status, 'path': None if self.path is None else str(self.path),
                **({'note': self.note} if self.note else {})}

    def describe(self) -> str:
        where = f' {self.path}' if self.path is not None else ''
        if self.status == 'off':
            return 'cache: off (--no-cache)'
        return f'cache: {self.status}{where}' + (f' ({self.note})' if self.note else '')


# ------------------------------------------------------------------------------------------ entries
def _figures(ev) -> dict:
    return {'displacement': [float(v) for v in ev.displacement], 'energy': float(ev.energy),
            'path_length': float(ev.path_length)}


def _data(value):
    """A result field as JSON data; NaN / infinity kept (the entry is read back by Python's json)."""
    if isinstance(value, dict):
        return {str(k): _data(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_data(v) for v in value]
    if isinstance(value, np.ndarray):
        return _data(value.tolist())
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    raise TypeError(f'{type(value).__name__} cannot be stored')


def entry_of(result, q: dict) -> dict:
    """The JSON document of a successful result (TypeError if a field cannot be stored)."""
    ev = result.evaluation
    fields = {}
    for f in dataclasses.fields(result):
        if f.name != 'evaluation':
            fields[f.name] = _data(getattr(result, f.name))
    prescribed = None if ev.passive else {str(j): [float(v) for v in c]
                                         for j, c in ev.passive_coefficients.items()}
    drives = {str(j): [float(v) for v in c] for j, c in ev.drive_coefficients.items()}
    return {'format': FORMAT, 'key': key_of(q), 'question': q, 'swimmer': q['swimmer']['name'],
            'period': float(result.period), 'drive_coefficients': drives,
            'gait': {'drives': drives, 'prescribed': prescribed, 'period': float(ev.period), 'frame': ev.frame,
                     'waypoints': int(np.asarray(ev.tau).size)},
            'figures': _figures(ev), 'result': fields}


def result_of(doc: dict, swimmer, q: dict):
    """The OptimizationResult of an entry, its evaluation rebuilt and checked; ValueError if it is not."""
    from .postprocess import evaluate
    from .result import OptimizationResult
    if not isinstance(doc, dict) or doc.get('format') != FORMAT:
        raise ValueError('not an entry of this format')
    if doc.get('question') != q or doc.get('key') != key_of(q):
        raise ValueError('the entry answers another question')
    g, fields = doc['gait'], dict(doc['result'])
    drives = {int(j): np.asarray(c, float) for j, c in g['drives'].items()}
    prescribed = None if g['prescribed'] is None else {int(j): np.asarray(c, float)
                                                       for j, c in g['prescribed'].items()}
    ev = evaluate(swimmer, drives, float(g['period']), prescribed, frame=g['frame'], waypoints=int(g['waypoints']))
    want, got = doc['figures'], _figures(ev)
    scale = max(1e-300, float(np.max(np.abs(want['displacement']))))
    if not (np.allclose(got['displacement'], want['displacement'], rtol=RELATIVE_TOLERANCE,
                        atol=RELATIVE_TOLERANCE * scale)
            and math.isclose(got['energy'], want['energy'], rel_tol=RELATIVE_TOLERANCE)
            and math.isclose(got['path_length'], want['path_length'], rel_tol=RELATIVE_TOLERANCE)):
        raise ValueError('the stored gait does not reproduce its figures')
    known = {f.name for f in dataclasses.fields(OptimizationResult)}
    if not known.issuperset(fields) or not {'success', 'message', 'objective'} <= set(fields):
        raise ValueError('the entry has other fields than this OptimizationResult')
    return OptimizationResult(evaluation=ev, **fields)


def write_atomically(path: Path, text: str) -> None:
    """``path`` holds ``text`` or its old content, never a part (temporary file, fsync, os.replace)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', suffix='.tmp', dir=path.parent)
    try:
        with os.fdopen(fd, 'w') as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def entry_path(q: dict, cache_dir=None) -> Path:
    folder = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    return folder / SUBDIR / f'{key_of(q)}.json'


def lookup(swimmer, cache_dir=None, **settings):
    """(result or None, path, note): the cached optimum of these settings, if there is a valid one."""
    q = question(swimmer, **settings)
    path = entry_path(q, cache_dir)
    try:
        text = path.read_text()
    except FileNotFoundError:
        return None, path, ''
    except OSError as exc:
        return None, path, f'entry unreadable ({exc.strerror}), recomputed'
    try:
        return result_of(json.loads(text), swimmer, q), path, ''
    except Exception as exc:  # noqa: BLE001 -- any defect of an entry means: recompute
        return None, path, f'entry ignored ({" ".join(str(exc).split())[:120] or type(exc).__name__}), recomputed'


def store(result, swimmer, path: Path, **settings) -> str:
    """Write the entry of a successful result; returns '' or why it was not stored."""
    try:
        text = json.dumps(entry_of(result, question(swimmer, **settings)), indent=1)
        write_atomically(path, text + '\n')
    except (OSError, TypeError, ValueError) as exc:
        return f'not stored: {getattr(exc, "strerror", None) or " ".join(str(exc).split())}'
    return ''


def optimize_cached(swimmer, objective='speed', *, cache: bool = True, cache_dir=None, progress=None,
                    should_stop=lambda: False, announce=None, **settings):
    """(OptimizationResult, CacheInfo): ``optimize_gait(swimmer, objective, **settings)`` through the cache.

    ``cache=False`` neither reads nor writes (status 'off').  A hit returns the stored result (its
    ``wall_time`` is the original optimization's) without calling ``progress``.  Bad settings raise
    ValueError as optimize_gait does; a cache folder that cannot be written never fails the run.
    ``announce(note)`` is called just before an optimization starts (``note``: why an entry was
    ignored, or '').
    """
    from .optimizer import optimize_gait
    settings = dict(settings, objective=objective)
    announce = announce or (lambda _note: None)
    if not cache:
        announce('')
        return optimize_gait(swimmer, progress=progress, should_stop=should_stop, **settings), CacheInfo('off')
    try:
        question(swimmer, **settings)
    except TypeError:                     # a setting that has no canonical text (e.g. a callable): no cache
        announce('')
        return (optimize_gait(swimmer, progress=progress, should_stop=should_stop, **settings),
                CacheInfo('off', note='settings cannot be keyed'))
    found, path, note = lookup(swimmer, cache_dir, **settings)
    if found is not None:
        return found, CacheInfo('hit', path)
    announce(note)
    result = optimize_gait(swimmer, progress=progress, should_stop=should_stop, **settings)
    if not result.success or result.evaluation is None:
        return result, CacheInfo('not stored', path, 'no optimum to store' + (f'; {note}' if note else ''))
    why = store(result, swimmer, path, **settings)
    if why:
        return result, CacheInfo('not stored', path, why + (f'; {note}' if note else ''))
    return result, CacheInfo('stored', path, note)


# ------------------------------------------------------------------------------------------ gait files
@dataclass
class SavedGait:
    """A gait read from a file: its period and the Fourier series of its driven joints (1-based keys)."""

    period: float
    drives: dict
    source: str = ''

    def joints(self) -> tuple:
        return tuple(sorted(self.drives))

    def samples(self):
        """(names, t, alpha, alpha_dot): the driven joints sampled uniformly over one period (n >= 64 and
        >= 4 order + 4, exact samples of the Fourier series), as a gait trajectory publishes them.
        """
        from ..physics import fourier
        joints = self.joints()
        order = max((c.size - 1) // 2 for c in self.drives.values())
        t, a, da = fourier.period_samples([self.drives[j] for j in joints], self.period, max(64, 4 * order + 4))
        return [f'alpha{j}' for j in joints], t, a, da


def read_gait_file(path, swimmer=None) -> SavedGait:
    """The gait of a JSON / YAML file, as ``passive-swimmer optimize --json`` writes it (and a cache entry is).

    ``period`` (s) and ``drive_coefficients`` ({joint (1-based): [c0, c1, s1, ...]}, any chain); the
    three-link ``alpha1_coefficients`` (or ``alpha1``) of files of earlier versions is joint 1's drive.
    With ``swimmer`` the driven joints must be the swimmer's, and a file that names the swimmer it was
    made for (``swimmer``) must name this one.  YAML is read by the package's bounded reader
    (safe_yaml).  Raises ValueError with the reason (the caller's refusal, exit 2).
    """
    from ..parameters import MAX_FOURIER_ORDER, PERIOD_RANGE
    from .. import safe_yaml
    where = f'--gait {path}'
    text = safe_yaml.read_text(path, what=where)             # BadInput (a ValueError): one line
    try:
        data = json.loads(text)                              # what optimize --json writes: no YAML parser needed
    except ValueError:
        data = safe_yaml.load(text, what=where)
    if not isinstance(data, dict) or 'period' not in data or \
            not any(k in data for k in ('drive_coefficients', 'alpha1_coefficients', 'alpha1')):
        raise ValueError(f'{where}: expected a mapping with period and drive_coefficients (or alpha1_coefficients), '
                         f'as `passive-swimmer optimize --json` writes')
    try:
        period = float(data['period'])
        raw = data.get('drive_coefficients')
        if raw is None:
            raw = {1: data.get('alpha1_coefficients', data.get('alpha1'))}
        if not isinstance(raw, dict) or not raw:
            raise TypeError
        drives = {int(j): np.asarray(c, float).reshape(-1) for j, c in raw.items()}
    except (TypeError, ValueError):
        raise ValueError(f'{where}: period must be a number and drive_coefficients a mapping of joint -> list of '
                         f'numbers') from None
    if not (PERIOD_RANGE[0] <= period <= PERIOD_RANGE[1]):
        raise ValueError(f'{where}: period must be in [{PERIOD_RANGE[0]:g}, {PERIOD_RANGE[1]:g}] s (got {period:g})')
    for j, c in drives.items():
        if c.size < 3 or c.size % 2 == 0 or (c.size - 1) // 2 > MAX_FOURIER_ORDER or not np.all(np.isfinite(c)):
            raise ValueError(f'{where}: the series of joint {j} must be 2n+1 finite numbers c0, c1, s1, ... with '
                             f'1 <= n <= {MAX_FOURIER_ORDER} (got {c.size})')
    if swimmer is not None:
        made_for = data.get('swimmer')
        if isinstance(made_for, str) and made_for.replace('_', '-') != str(swimmer.name).replace('_', '-'):
            raise ValueError(f'{where} was made for the {made_for[:40]} swimmer, not {swimmer.name}: pass '
                             f'--swimmer {made_for[:40]} (or a gait of this swimmer)')
        want = tuple(j + 1 for j in swimmer.driven_joints)
        if tuple(sorted(drives)) != want:
            raise ValueError(f'{where}: it drives joint(s) {", ".join(map(str, sorted(drives)))}; swimmer '
                             f'{swimmer.name} drives joint(s) {", ".join(map(str, want))}')
    return SavedGait(period, drives, str(path))
