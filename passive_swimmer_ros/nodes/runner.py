"""The one main() of every node: start-up, signals, the parent watch, a bounded shutdown.

:func:`run_node` serves gait_optimizer, swimmer_simulator, bag_recorder and bag_player:

* ``--help`` (or the node's own argparse) before rclpy starts;
* the command line's ``--ros-args`` are checked first: a malformed rule (trailing ``-p``, a bad
  remap, an empty value) or a params file that is missing, not a regular file, not UTF-8 or
  beyond the package's YAML limits (:mod:`passive_swimmer_ros.safe_yaml`: no aliases, bounded
  size and nesting) is one line on stderr and exit code 2, before rclpy starts;
* start-up: ``build(options)`` creates the node; a :class:`StartupError` or ``ValueError`` raised
  there (bad parameter, missing bag, ...) is one line on stderr and exit code 2;
* run: ``work(node, executor)`` (default: spin until a stop is asked for); an exception raised at
  run time (a callback, writing the bag, ...) is one line and exit code 1, never reported as a
  start-up error;
* SIGINT and SIGTERM ask the node to stop (:meth:`RunnableNode.request_stop`); so does the death
  of the parent process (``ros2 run`` does not forward SIGTERM): PR_SET_PDEATHSIG plus a poll of
  the parent pid.  If the node has not exited ``STOP_GRACE`` seconds after the first stop
  request, the process exits anyway (one line, exit code 1): a node never outlives a stop by
  more than about 2 s, whatever it is doing.
"""
from __future__ import annotations

import ctypes
import os
import re
import signal
import sys
import threading
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from passive_swimmer_ros.nodes import startup_signal
from passive_swimmer_ros.nodes.environment import ensure_ament_prefix

STOP_GRACE = 1.7          # s from the first stop request to a forced exit
PARENT_POLL = 0.2         # s between checks of the parent pid
SPIN_SLICE = 0.1          # s: the default work loop checks for a stop this often
PR_SET_PDEATHSIG = 1


class StartupError(RuntimeError):
    """A node cannot start (bad parameter override, ...): printed as one line, exit code 2."""


class _NoDiagnostics:
    """Stands in for nodes/diagnostics.Diagnostics when diagnostic_msgs is not installed."""

    def update(self, *args, **kwargs) -> None:
        return None

    update_status = publish = update


class RunnableNode(Node):
    """A node run by :func:`run_node`: a stop event, ``request_stop()``, ``close()`` and its
    /diagnostics entry (``self.diagnostics``, nodes/diagnostics.py).
    """

    def __init__(self, node_name: str, **kwargs):
        super().__init__(node_name, **kwargs)
        self.stop_event = threading.Event()
        try:
            from passive_swimmer_ros.nodes.diagnostics import Diagnostics
            self.diagnostics = Diagnostics(self)     # /diagnostics: 1 Hz and on change
        except ImportError:                          # no diagnostic_msgs: the node runs without it
            self.diagnostics = _NoDiagnostics()

    def request_stop(self) -> None:
        """Called on SIGINT / SIGTERM / parent death (in the main thread, from a signal handler)."""
        self.stop_event.set()

    def close(self) -> None:
        """Stop worker threads and release resources before destroy_node()."""


def wants_help(argv: Sequence[str]) -> bool:
    args = list(argv[1:])
    if '--ros-args' in args:
        args = args[:args.index('--ros-args')]
    return any(a in ('-h', '--help') for a in args)


PARAMS_FILE_MAX_BYTES = 4 << 20
"""A --params-file beyond this size is refused (a node's parameters take a few kilobytes)."""


def _rcl_reason(exc: Exception) -> str:
    """rcl's argument error as one line without its source locations."""
    text = ' '.join(str(exc).split())
    text = re.sub(r',? at /\S+:\d+', '', text)
    text = text.replace('Failed to parse ROS arguments: ', '')
    return text[:300]


def check_ros_args(argv: Sequence[str]) -> list[str]:
    """The non-ROS arguments of ``argv``; StartupError (one line) for malformed ``--ros-args``.

    Every ``--params-file`` is read with the package's bounded YAML reader first (rcl's own
    parser has no alias or nesting limit), then rcl parses the whole command line.
    """
    from passive_swimmer_ros.errors import BadInput
    from passive_swimmer_ros.safe_yaml import load_file
    argv = list(argv)
    in_ros = False
    for i, arg in enumerate(argv):
        if arg == '--ros-args':
            in_ros = True
        elif arg == '--' and in_ros:
            in_ros = False
        elif in_ros and arg == '--params-file':
            if i + 1 >= len(argv) or argv[i + 1] in ('--', '--ros-args'):
                raise StartupError('invalid --ros-args: --params-file needs a file')
            try:
                load_file(argv[i + 1], what=f'--params-file {argv[i + 1]}', max_bytes=PARAMS_FILE_MAX_BYTES)
            except BadInput as exc:
                raise StartupError(str(exc)) from None
    try:
        return remove_ros_args(argv)[1:]
    except Exception as exc:  # noqa: BLE001 - rclpy's RCLInvalidROSArgsError and relatives
        raise StartupError(f'invalid --ros-args: {_rcl_reason(exc)}') from None


def die_with_parent() -> int:
    """Ask the kernel for SIGTERM when the parent dies; returns the parent pid to watch."""
    parent = os.getppid()
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):    # not Linux: the poll below still works
        pass
    return parent


class _Stopper:
    """Signal handler and parent watch: ask the node to stop, then bound the shutdown."""

    def __init__(self, name: str):
        self.name = name
        self.node: RunnableNode | None = None
        self.requested = threading.Event()
        self.finished = threading.Event()
        self._lock = threading.Lock()
        self._timer: threading.Timer | None = None

    def __call__(self, signum=None, frame=None) -> None:
        self.request()

    def request(self) -> None:
        self.requested.set()
        if self.node is not None:
            self.node.request_stop()
        with self._lock:
            if self._timer is None:
                self._timer = threading.Timer(STOP_GRACE, self._force_exit)
                self._timer.daemon = True
                self._timer.start()

    def _force_exit(self) -> None:
        try:
            sys.stderr.write(f'{self.name}: error: did not stop within {STOP_GRACE:g} s of the stop '
                             f'request: exiting\n')
            sys.stderr.flush()
        finally:
            os._exit(1)

    def watch_parent(self, parent: int) -> None:
        def poll():
            while not (self.requested.wait(PARENT_POLL) or self.finished.is_set()):
                if os.getppid() != parent:
                    self.request()
        if parent > 1:
            threading.Thread(target=poll, name='parent-watch', daemon=True).start()

    def cancel(self) -> None:
        self.finished.set()
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()


def _drain(executor, timeout: float) -> None:
    """Let the callbacks already handed to the executor's pool finish (nothing spins any more, so
    no new ones start).  rclpy's Executor.shutdown destroys its guard condition without waiting for
    them, and each then fails on it ("The following exception was never retrieved").
    """
    import time
    deadline = time.monotonic() + timeout
    for task in list(getattr(executor, '_futures', ())):
        while not task.done() and time.monotonic() < deadline:
            time.sleep(0.005)


def spin_until_stopped(node: RunnableNode, executor) -> None:
    """The default work: serve callbacks until a stop is asked for."""
    while not node.stop_event.is_set():
        executor.spin_once(timeout_sec=SPIN_SLICE)


def run_node(name: str, build: Callable[[list], RunnableNode], args: Sequence[str] | None = None, *,
             usage: str | None = None, parse: Callable[[list], object] | None = None,
             work: Callable | None = None, num_threads: int = 4) -> int:
    """Run one node until a stop; returns the exit code (0 success, 1 failure, 2 bad input).

    ``parse(non_ros_args)`` (optional, e.g. argparse: it handles --help and usage errors itself)
    turns the command line into the options handed to ``build(options)``; without it, ``usage``
    is printed for --help and ``build`` gets the non-ROS arguments.  ``work(node, executor)``
    runs in the main thread (default :func:`spin_until_stopped` on a MultiThreadedExecutor with
    ``num_threads``; with ``num_threads=1`` a SingleThreadedExecutor).
    """
    argv = list(sys.argv if args is None else args)
    try:
        non_ros = check_ros_args(argv)
    except StartupError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr, flush=True)
        return 2
    if parse is None:
        if wants_help(argv):
            print(usage or name)
            return 0
        options = non_ros
    else:
        options = parse(non_ros)
    ensure_ament_prefix()
    stopper = _Stopper(name)
    previous = {s: signal.signal(s, stopper) for s in (signal.SIGINT, signal.SIGTERM)}
    if startup_signal() is not None:      # stopped while the node's modules imported: nothing runs yet
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_IGN if args is None else handler)
        print(f'{name}: interrupted during start-up', file=sys.stderr, flush=True)
        return 0
    stopper.watch_parent(die_with_parent())
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - an argument rcl refuses only at init
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        stopper.cancel()
        print(f'{name}: error: invalid --ros-args: {_rcl_reason(exc)}', file=sys.stderr, flush=True)
        return 2
    node = executor = None
    rc = 0
    try:
        try:
            node = build(options)
        except (StartupError, ValueError) as exc:
            print(f'{name}: error: {exc}', file=sys.stderr)
            return 2
        stopper.node = node
        if stopper.requested.is_set():
            node.request_stop()
        executor = SingleThreadedExecutor() if num_threads == 1 else MultiThreadedExecutor(num_threads=num_threads)
        executor.add_node(node)
        (work or spin_until_stopped)(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - a run-time failure: one line, exit 1
        print(f'{name}: error: {exc}', file=sys.stderr)
        rc = 1
    finally:
        try:
            if executor is not None:
                _drain(executor, 1.0)
                executor.shutdown(timeout_sec=1.0)
            if node is not None:
                node.close()
                node.destroy_node()
        except KeyboardInterrupt:
            pass
        except Exception as exc:  # noqa: BLE001 - never a traceback on the way out
            print(f'{name}: error during shutdown: {exc}', file=sys.stderr)
            rc = rc or 1
        finally:
            rclpy.try_shutdown()
            stopper.cancel()
            for sig, handler in previous.items():
                # a process on its way out ignores further stop signals (a second or third Ctrl-C,
                # launch's SIGTERM after SIGINT): SIG_IGN, which Python keeps while it finalizes
                signal.signal(sig, signal.SIG_IGN if args is None else handler)
    return rc
