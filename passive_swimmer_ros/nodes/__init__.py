"""Thin rclpy adapters over the physics core, the optimizer and the bag writer.

Executables (console scripts; also installed to lib/passive_swimmer_ros for `ros2 run`):
gait_optimizer, swimmer_simulator, navigator, bag_recorder, bag_player, foxglove_server,
passive_swimmer_bringup.
Each module also runs with `python -m passive_swimmer_ros.nodes.<name>`.
"""

import sys as _sys


def _interrupted_quietly(hook):
    """An excepthook that reports a Ctrl-C before the node's own handler is installed (while
    numpy, scipy, rclpy import) as one line instead of a traceback; other errors go to ``hook``.
    """
    def excepthook(kind, value, tb):
        if issubclass(kind, KeyboardInterrupt):
            name = (_sys.argv[0].rsplit('/', 1)[-1] if _sys.argv and _sys.argv[0] else 'node').removesuffix('.py')
            _sys.stderr.write(f'{name}: interrupted during start-up\n')
            _sys.stderr.flush()
            import os
            os._exit(0)         # stopped as asked, like a running node on SIGINT (nothing to clean up yet)
        hook(kind, value, tb)
    excepthook.passive_swimmer_ros = True
    return excepthook


if not getattr(_sys.excepthook, 'passive_swimmer_ros', False):
    _sys.excepthook = _interrupted_quietly(_sys.excepthook)


# Executables whose start-up (the imports of numpy, scipy, rclpy and the message packages) must not be
# broken by a KeyboardInterrupt: measured, a Ctrl-C 0.1-0.2 s after the start landed inside rclpy's
# import of its C extension, which reported "_rclpy_pybind11 ... isn't present on the system" (exit 1),
# or was swallowed there (the node came up and never stopped).  While such a process imports, SIGINT
# and SIGTERM are only recorded; the node's runner acts on them once it has its own handlers.
EXECUTABLES = ('gait_optimizer', 'swimmer_simulator', 'bag_recorder', 'bag_player', 'passive_swimmer_bringup',
               'foxglove_server', 'navigator')
_STARTUP = {'signal': None}


def _executable_start() -> bool:
    """This process runs one of EXECUTABLES (console script, ros2 run wrapper or python -m)."""
    argv = list(getattr(_sys, 'orig_argv', None) or [])
    if '-m' in argv[:-1]:
        return argv[argv.index('-m') + 1].rsplit('.', 1)[-1] in EXECUTABLES
    return bool(_sys.argv) and _sys.argv[0].rsplit('/', 1)[-1] in EXECUTABLES


def _record(signum, frame):
    _STARTUP['signal'] = signum


def startup_signal():
    """The stop signal received while the executable imported (None if none)."""
    return _STARTUP['signal']


if _executable_start():
    import signal as _signal
    try:
        for _s in (_signal.SIGINT, _signal.SIGTERM):
            _signal.signal(_s, _record)
    except ValueError:          # not the main thread: nothing to defer
        pass
