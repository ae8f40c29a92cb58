"""passive_swimmer_bringup: optimizer + simulator + recorder in one command.

Starts gait_optimizer, swimmer_simulator (its ``gait`` remapped to the optimizer's latched
``gait_optimizer/optimal_gait``), bag_recorder and with ``--foxglove`` foxglove_server (on
127.0.0.1, ``--foxglove-port``) as child processes on loopback
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a ROS_DOMAIN_ID of its own unless ROS_DOMAIN_ID is
set), asks for the optimal gait (or, with ``--gait FILE``, publishes a saved gait on ``/bringup/gait``
and starts no optimizer), lets the simulator swim ``--cycles`` whole cycles, stops the
children cleanly (SIGINT, then wait; the recorder last so the bag is finalised) and prints
predicted vs simulated speed, power and efficiency and where the outputs are:

  OUTPUT/bag/          rosbag2 (MCAP) bag of every topic of the run (if bag_recorder exists)
  OUTPUT/summary.json  every figure printed, machine readable
  OUTPUT/swim.gif      the swim, rendered from the bag (--no-gif skips it)
  OUTPUT/logs/*.log    the children's output
"""
from __future__ import annotations

import argparse
import ctypes
import json
import signal
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

from passive_swimmer_ros.cli.contract import Parser, UsageError
from passive_swimmer_ros.codec import SIMULATOR_STATUS_KEYS, dumps, read_values
from passive_swimmer_ros.nodes.environment import ros_environment, session_domain
from passive_swimmer_ros.parameter_spec import ParamSpec, definition_text
from passive_swimmer_ros.parameters import FOXGLOVE_PARAMS, OPTIMIZER_PARAMS, SIMULATOR_PARAMS, swimmer_label

GAIT_TOPIC = '/bringup/gait'    # --gait FILE: the saved gait, latched, the simulator's ``gait``
OBJECTIVES = {'speed': 'optimize_speed', 'efficiency': 'optimize_efficiency',
              'fully-actuated': 'optimize_fully_actuated'}
RECORDED_TOPICS = ['/joint_states', '/pose', '/odom', '/markers', '/gait_optimizer/optimal_gait',
                   '/gait_optimizer/fourier_coefficients', '/gait_optimizer/summary', '/gait_optimizer/progress',
                   '/swimmer_simulator/status', '/rosout']
DEFAULT_RTF = 20.0
SUMMARY_SIMULATION_KEYS = ('mean_over_cycles', 'cycle_speeds', 'last_cycle_displacement', 'frame')


class BringupError(RuntimeError):
    pass


GIF_FPS, GIF_MAX_FRAMES, GIF_DPI = 20.0, 200, 70   # swim.gif: 10 s of bag time at most, small frames

OPTIMIZER_SPEC = {s.name: s for s in OPTIMIZER_PARAMS}
SIMULATOR_SPEC = {s.name: s for s in SIMULATOR_PARAMS}
FOXGLOVE_SPEC = {s.name: s for s in FOXGLOVE_PARAMS}


def _checked(spec: ParamSpec):
    """An argparse type: the value as the node parameter would take it, or the table's reason."""
    def convert(text: str):
        try:
            value = int(text) if spec.kind == 'int' else float(text) if spec.kind == 'double' else text
        except ValueError:
            raise argparse.ArgumentTypeError(f'{spec.name} must be {spec.allowed()} (got {text!r})') from None
        value, err = spec.check(value)
        if err:
            raise argparse.ArgumentTypeError(err)
        return value
    convert.__name__ = spec.kind
    return convert


def _option(ap, flag: str, spec: ParamSpec, default=None, what: str = ''):
    """A bring-up option of a node parameter: type, range, choices and default from the table."""
    default = spec.default if default is None else default
    extra = f' ({spec.allowed()}; default {default:g})' if isinstance(default, float) else \
        f' ({spec.allowed()}; default {default})'
    ap.add_argument(flag, type=_checked(spec), default=default, help=(what or spec.description) + extra)


def _swimmer_type(text: str):
    """--swimmer: a value of the nodes' swimmer parameter (a kind, a preset or a PATH.yaml, made
    absolute); a preset, file or text is read here, so a bad one is refused before any node starts.
    """
    value = _checked(OPTIMIZER_SPEC['swimmer'])(text)
    if value in KINDS:
        return value
    from passive_swimmer_ros.physics.definition import resolve_swimmer
    try:
        resolve_swimmer(value)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return str(Path(value).expanduser().resolve()) if value.lower().endswith(('.yaml', '.yml')) else value


KINDS = ('purcell', 'tlink', 'chain')
"""swimmer values built from the model parameters (stiffness, ...); the others define the swimmer whole."""


def _model_args(swimmer: str, stiffness: float) -> list:
    """The nodes' swimmer parameters: swimmer:=, and stiffness:= for a kind built from the model."""
    if swimmer in KINDS:
        return ['-p', f'swimmer:={swimmer}', '-p', f'stiffness:={float(stiffness)!r}']
    if definition_text(swimmer):        # -p values are YAML: a definition text goes as one quoted string
        return ['-p', f'swimmer:={json.dumps(swimmer)}']
    return ['-p', f'swimmer:={swimmer}']


def parse_args(argv):
    ap = Parser(
        prog='passive_swimmer_bringup',
        description='Run the gait optimizer, the swimmer simulator and the bag recorder together: '
                    'optimize a gait, swim it for a few cycles, record everything, print a summary.')
    sp = OPTIMIZER_SPEC['swimmer']
    ap.add_argument('--swimmer', type=_swimmer_type, default=sp.default,
                    help=f'swimmer geometry ({sp.allowed()}: any chain, e.g. a preset such as four_link_j1; '
                         f'default {sp.default})')
    ap.add_argument('--objective', default='speed', choices=tuple(OBJECTIVES),
                    help='gait to optimize (default speed); fully-actuated gaits are swum with alpha2 passive')
    _option(ap, '--stiffness', OPTIMIZER_SPEC['stiffness'], what='passive joint stiffness k')
    ap.add_argument('--cycles', type=int, default=5, help='whole gait cycles to simulate (default 5)')
    ap.add_argument('--output', default=None,
                    help='output directory (default out/bringup-YYYYmmdd-HHMMSS; must not exist or be empty)')
    _option(ap, '--real-time-factor', SIMULATOR_SPEC['real_time_factor'], DEFAULT_RTF,
            'simulated seconds per wall second (0 = as fast as possible, which can outrun the recorder '
            'on long gaits)')
    _option(ap, '--rate', SIMULATOR_SPEC['rate'], what='simulator output rate in Hz')
    _option(ap, '--frame', OPTIMIZER_SPEC['frame'], what='body frame of displacement and speed')
    _option(ap, '--fourier-order', OPTIMIZER_SPEC['fourier_order'], what='harmonics of the drive')
    _option(ap, '--joint-limit', OPTIMIZER_SPEC['joint_limit'], what='joint limit in rad')
    ap.add_argument('--no-record', action='store_true', help='do not start the bag recorder')
    ap.add_argument('--no-gif', action='store_true', help='do not render swim.gif from the bag')
    ap.add_argument('--foxglove', action='store_true',
                    help='also start foxglove_server (Foxglove WebSocket on 127.0.0.1) to watch the run live')
    _option(ap, '--foxglove-port', FOXGLOVE_SPEC['port'], what='port of foxglove_server')
    ap.add_argument('--domain-id', type=int, default=None,
                    help='ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else one of the session range, see '
                         'nodes/environment.py)')
    ap.add_argument('--timeout', type=float, default=300.0, help='limit for the optimization in s (default 300)')
    ap.add_argument('--json', action='store_true', help='print the summary as JSON instead of a table')
    ap.add_argument('--goal', default=None, metavar='X,Y[,HEADING]',
                    help='swim to this goal (world frame, BL; heading in rad) with the navigator and the gait library '
                         'instead of optimizing (the optimizer is not started; --objective and --cycles do not apply)')
    ap.add_argument('--gait', default=None, metavar='FILE',
                    help='swim this saved gait (JSON / YAML with period and drive_coefficients, as '
                         '`passive-swimmer optimize --json` or the optimum cache writes) instead of optimizing '
                         '(the optimizer is not started; --objective does not apply)')
    a = ap.parse_args(argv)
    a.saved_gait = None
    if a.gait is not None:
        if a.goal is not None:
            ap.error('--gait and --goal do not go together (a goal is swum with the gait library)')
        a.gait = str(Path(a.gait).expanduser().resolve())
        a.saved_gait = _saved_gait(a.gait, a.swimmer, a.stiffness, ap)
    if a.goal is not None:
        from passive_swimmer_ros.cli.navigation import _goal
        from passive_swimmer_ros.parameters import NAVIGATOR_PARAMS
        try:
            a.goal = _goal(a.goal)
        except ValueError as exc:
            ap.error(str(exc))
        if a.swimmer not in NAVIGATOR_PARAMS[0].choices:
            ap.error(f'--goal: no gait library shipped for --swimmer {a.swimmer} (one of '
                     f'{", ".join(NAVIGATOR_PARAMS[0].choices)})')
    if not 1 <= a.cycles <= SIMULATOR_SPEC['max_cycles'].hi:
        ap.error(f'--cycles must be in 1..{SIMULATOR_SPEC["max_cycles"].hi} (got {a.cycles})')
    if not 0 < a.timeout <= 1e6:
        ap.error(f'--timeout must be in (0, 1e6] s (got {a.timeout:g})')
    if a.domain_id is not None and not (0 <= a.domain_id <= 232):
        ap.error(f'--domain-id must be in 0..232 (got {a.domain_id})')
    return a


def _saved_gait(path: str, swimmer: str, stiffness: float, ap):
    """The --gait file read and checked against the swimmer (a refusal names the reason: exit 2)."""
    from passive_swimmer_ros.optimize.cache import read_gait_file
    from passive_swimmer_ros.parameters import model_from
    values = {name: spec.default for name, spec in OPTIMIZER_SPEC.items()}
    values.update(swimmer=swimmer, stiffness=stiffness)
    try:
        return read_gait_file(path, model_from(values))
    except ValueError as exc:
        ap.error(' '.join(str(exc).split()))


def _domain(args) -> int:
    return args.domain_id if args.domain_id is not None else session_domain()


def _die_with_parent():
    """In the child before exec: default SIGINT/SIGTERM (a background shell job inherits SIGINT
    ignored) and SIGTERM if the bring-up itself dies (Linux prctl; best effort).
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(1, signal.SIGTERM)    # PR_SET_PDEATHSIG
    except Exception:  # noqa: BLE001
        pass


class Child:
    def __init__(self, name, module, ros_args, env, log_dir: Path):
        self.name = name
        self.log_path = log_dir / f'{name}.log'
        self._log = open(self.log_path, 'w')
        argv = [sys.executable, '-m', module, '--ros-args', *ros_args]
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT, env=env,
                                     start_new_session=True, preexec_fn=_die_with_parent)

    def alive(self):
        return self.proc.poll() is None

    def tail(self, n=20) -> str:
        try:
            self._log.flush()
            return '\n'.join(self.log_path.read_text(errors='replace').splitlines()[-n:])
        except OSError:
            return ''

    def stop(self, timeout=15.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                print(f'[bringup] {self.name} did not stop within {timeout:g} s after SIGINT: SIGTERM', file=sys.stderr)
                self.proc.terminate()
                try:
                    self.proc.wait(5)
                except subprocess.TimeoutExpired:
                    self.proc.kill()
                    self.proc.wait(5)
        self._log.close()
        return self.proc.returncode


def _status_values(msg) -> dict:
    """The decoded key/values of a DiagnosticStatus (the package's one codec)."""
    return read_values(msg.values)


def _num(v, default=float('nan')) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else default


class Bringup:
    def __init__(self, args):
        self.args = args
        self.children: dict[str, Child] = {}
        self.domain = _domain(args)
        stamp = datetime.now().strftime('%Y%m%d-%H%M%S')
        self.out = Path(args.output or Path('out') / f'bringup-{stamp}').resolve()
        if self.out.exists() and any(self.out.iterdir()):
            raise BringupError(f'output directory {self.out} exists and is not empty (choose another --output)')
        self.logs = self.out / 'logs'
        self.logs.mkdir(parents=True, exist_ok=True)
        self.bag_dir = self.out / 'bag'
        self.env = ros_environment(self.domain)
        self.node = None
        self.context = None

    def say(self, text):
        print(f'[bringup] {text}', file=sys.stderr, flush=True)

    # ------------------------------------------------------------------ children
    def start_children(self):
        a = self.args
        model = _model_args(a.swimmer, a.stiffness)
        if not a.no_record:
            recorded = RECORDED_TOPICS + ([GAIT_TOPIC] if a.saved_gait else [])
            topics = '[' + ', '.join(f"'{t}'" for t in recorded) + ']'
            self.children['bag_recorder'] = Child('bag_recorder', 'passive_swimmer_ros.nodes.bag_recorder',
                                                  ['-p', f'output:={self.bag_dir}', '-p', f'topics:={topics}'],
                                                  self.env, self.logs)
        if a.saved_gait is None:
            self.children['gait_optimizer'] = Child(
                'gait_optimizer', 'passive_swimmer_ros.nodes.gait_optimizer',
                model + ['-p', f'frame:={a.frame}', '-p', f'fourier_order:={a.fourier_order}',
                         '-p', f'joint_limit:={float(a.joint_limit)!r}'], self.env, self.logs)
        self.children['swimmer_simulator'] = Child(
            'swimmer_simulator', 'passive_swimmer_ros.nodes.swimmer_simulator',
            model + ['-p', f'real_time_factor:={float(a.real_time_factor)!r}', '-p', f'max_cycles:={a.cycles}',
                     '-p', 'publish_clock:=true',      # stamps = simulation time (for the bag's analysis)
                     '-p', f'rate:={float(a.rate)!r}', '-p', f'frame:={a.frame}',
                     '-r', f'gait:={GAIT_TOPIC if a.saved_gait else "gait_optimizer/optimal_gait"}'],
            self.env, self.logs)
        if a.foxglove:
            self.children['foxglove_server'] = Child(
                'foxglove_server', 'passive_swimmer_ros.nodes.foxglove_server',
                ['-p', f'port:={a.foxglove_port}', '-p', 'address:=127.0.0.1'], self.env, self.logs)
            self.say(f'foxglove_server: open ws://127.0.0.1:{a.foxglove_port} in Foxglove '
                     f'(Open connection -> Foxglove WebSocket)')
        pids = ', '.join(f'{n} (pid {c.proc.pid})' for n, c in self.children.items())
        self.say(f"started {pids} (ROS_DOMAIN_ID={self.domain}, loopback only); "
                 f'logs in {self.logs}')

    def stop_children(self):
        order = [n for n in ('swimmer_simulator', 'gait_optimizer', 'navigator', 'foxglove_server', 'bag_recorder')
                 if n in self.children]
        codes = {}
        for name in order:
            codes[name] = self.children[name].stop()
        bad = {n: c for n, c in codes.items() if c not in (0, None)}
        if bad:
            self.say(f'children exited with {bad}: see {self.logs}')
        return codes

    def check_children(self, what):
        for name, ch in self.children.items():
            if not ch.alive():
                if name == 'foxglove_server':
                    self.say(f'foxglove_server exited early ({ch.proc.returncode}); continuing without it:\n'
                             + ch.tail())
                    self.children.pop(name)
                    return self.check_children(what)
                if name == 'bag_recorder':
                    self.say(f'bag recorder exited early ({ch.proc.returncode}); continuing without a bag:\n'
                             + ch.tail())
                    self.children.pop(name)
                    return self.check_children(what)
                raise BringupError(f'{name} exited ({ch.proc.returncode}) while {what}:\n{ch.tail()}')

    # ------------------------------------------------------------------ ROS side
    def init_ros(self):
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('passive_swimmer_bringup', context=self.context)
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close_ros(self):
        import rclpy
        if self.node is not None:
            try:
                self.executor.shutdown(timeout_sec=1.0)
                self.node.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        if self.context is not None:
            rclpy.try_shutdown(context=self.context)

    def spin_until(self, predicate, timeout, what):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            self.check_children(what)
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def run(self) -> dict:
        from diagnostic_msgs.msg import DiagnosticStatus
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        from passive_swimmer_ros.nodes.qos import LATCHED_QOS, STREAM_QOS
        a = self.args
        if a.goal is not None:              # a swim to a goal (nodes/bringup_navigation.py)
            from passive_swimmer_ros.nodes.bringup_navigation import run_goal
            return run_goal(self)
        t_start = time.monotonic()
        self.start_children()
        self.init_ros()
        opt_summary, sim_status, progress = [], [], []
        self.node.create_subscription(DiagnosticStatus, '/gait_optimizer/summary', opt_summary.append, LATCHED_QOS)
        self.node.create_subscription(DiagnosticStatus, '/swimmer_simulator/status', sim_status.append, LATCHED_QOS)
        self.node.create_subscription(String, '/gait_optimizer/progress', progress.append, STREAM_QOS)
        gait_topic = GAIT_TOPIC if a.saved_gait else '/gait_optimizer/optimal_gait'
        if a.saved_gait is None:
            cli = self.node.create_client(Trigger, f'/gait_optimizer/{OBJECTIVES[a.objective]}')
            if not self.spin_until(cli.service_is_ready, 60, 'starting'):
                raise BringupError('gait_optimizer service did not appear within 60 s')
        if not self.spin_until(lambda: self.node.count_subscribers(gait_topic) >= 1 and sim_status, 60, 'starting'):
            raise BringupError('swimmer_simulator did not come up within 60 s')
        if 'bag_recorder' in self.children:
            def recording():
                infos = self.node.get_subscriptions_info_by_topic('/joint_states')
                return any(i.node_name == 'bag_recorder' for i in infos)
            if not self.spin_until(recording, 30, 'starting the recorder'):
                self.say('bag recorder is not subscribed to /joint_states after 30 s: recording may be incomplete')
        if a.saved_gait is not None:
            return self._swim_saved_gait(sim_status, t_start)
        self.say(f'optimizing the {a.objective} gait of the {swimmer_label(vars(a))} swimmer '
                 f'(k = {a.stiffness:g}) ...')
        t_opt = time.monotonic()
        future = cli.call_async(Trigger.Request())
        last_print = 0.0
        while not future.done():
            if time.monotonic() - t_opt > a.timeout:
                raise BringupError(f'optimization did not finish within {a.timeout:g} s')
            self.check_children('optimizing')
            self.executor.spin_once(timeout_sec=0.05)
            if progress and time.monotonic() - last_print > 1.0:
                p = json.loads(progress[-1].data)
                self.say(f"  iteration {p['iteration']}: {p['objective']} {p['value']:.6g} ({p.get('message', '')})")
                last_print = time.monotonic()
        res = future.result()
        t_opt = time.monotonic() - t_opt
        if not res.success:
            raise BringupError(f'optimization failed: {res.message}')
        self.say(f'optimizer: {res.message}')
        if not self.spin_until(lambda: opt_summary and any(s.level == DiagnosticStatus.OK for s in opt_summary),
                               10, 'reading the summary'):
            raise BringupError('no ~/summary from the optimizer')
        opt = _status_values([s for s in opt_summary if s.level == DiagnosticStatus.OK][-1])
        return self._swim(opt, res.message, t_opt, sim_status, t_start)

    def _swim_saved_gait(self, sim_status, t_start) -> dict:
        """--gait FILE: publish the saved gait (latched) to the simulator and swim it."""
        from trajectory_msgs.msg import JointTrajectory

        from passive_swimmer_ros.nodes.qos import LATCHED_QOS
        from passive_swimmer_ros.nodes.optimize_interface import joint_trajectory
        saved = self.args.saved_gait
        names, t, r, r_dot = saved.samples()
        pub = self.node.create_publisher(JointTrajectory, GAIT_TOPIC, LATCHED_QOS)
        pub.publish(joint_trajectory(names, t, r, r_dot, saved.period, self.node.get_clock().now().to_msg()))
        message = f'gait from {saved.source} (not optimized): period {saved.period:.6g} s'
        self.say(message)
        return self._swim({'period': saved.period, 'gait_file': saved.source}, message, 0.0, sim_status, t_start)

    def _swim(self, opt, message, t_opt, sim_status, t_start) -> dict:
        """Wait for ``--cycles`` whole cycles of the simulator, stop the nodes and summarise."""
        a = self.args
        seq = lambda s: int(_num(_status_values(s).get('sequence'), 0))  # noqa: E731
        period = _num(opt.get('period'))
        rtf = a.real_time_factor
        expect = a.cycles * period / rtf if rtf > 0 else a.cycles * period / 200.0
        self.say(f'swimming {a.cycles} cycles of {period:.4g} s (real-time factor '
                 f"{'max' if rtf == 0 else f'{rtf:g}'}) ...")

        def finished():
            if not sim_status:
                return False
            v = _status_values(max(sim_status, key=seq))
            return v.get('state') == 'finished' and int(_num(v.get('cycles_completed'), 0)) >= a.cycles \
                and 'predicted_speed' in v
        if not self.spin_until(finished, expect * 3 + 60, 'simulating'):
            raise BringupError('the simulator did not finish its cycles in time')
        sim = _status_values(max(sim_status, key=seq))
        self.spin_until(lambda: False, 0.5, 'flushing')   # let the recorder take the last messages
        self.close_ros()
        self.node = None
        codes = self.stop_children()
        return self.summarise(opt, sim, message, t_opt, time.monotonic() - t_start, codes)

    # ------------------------------------------------------------------ summary
    def summarise(self, opt, sim, message, t_opt, wall, codes) -> dict:
        a = self.args
        optimizer = dict(opt)
        simulated = {k: sim.get(k) for k in SIMULATOR_STATUS_KEYS if k in SUMMARY_SIMULATION_KEYS}
        simulated['cycles'] = int(_num(sim.get('cycles_completed'), 0))
        for k in ('mean_speed', 'mean_forward_speed', 'mean_net_speed', 'mean_average_power', 'mean_efficiency',
                  'predicted_speed', 'predicted_forward_speed', 'predicted_net_speed',
                  'predicted_average_power', 'predicted_efficiency', 'speed_error_percent',
                  'achieved_real_time_factor'):
            simulated[k] = _num(sim.get(k))
        bag = self._bag_info()
        gif = self._swim_gif(bag)
        summary = {
            'swimmer': a.swimmer, 'objective': None if a.saved_gait else a.objective, 'gait_file': a.gait,
            'stiffness': a.stiffness, 'frame': a.frame,
            'cycles': a.cycles, 'real_time_factor': a.real_time_factor, 'rate': a.rate,
            'domain_id': self.domain, 'optimizer_message': message, 'optimization_wall_time': t_opt,
            'wall_time': wall, 'optimizer': optimizer, 'simulation': simulated, 'bag': bag,
            'output': str(self.out), 'summary_json': str(self.out / 'summary.json'), 'logs': str(self.logs),
            'exit_codes': codes, 'swim_gif': gif,
        }
        (self.out / 'summary.json').write_text(dumps(summary, indent=2) + '\n')
        return summary

    def _swim_gif(self, bag) -> dict | None:
        """swim.gif beside the bag (analysis.animation), or None; a failure is reported, not fatal."""
        if bag is None or not bag.get('finalised') or self.args.no_gif:
            return None
        from passive_swimmer_ros.analysis.animation import motion_from_bag, render_gif
        path = self.out / 'swim.gif'
        try:
            motion = motion_from_bag(bag['path'], fps=GIF_FPS, max_frames=GIF_MAX_FRAMES)
            self.say(f'rendering {path} ({len(motion.t)} frames; --no-gif skips it)')
            t0 = time.monotonic()
            render_gif(motion, path, fps=GIF_FPS, dpi=GIF_DPI, progress=lambda m: self.say(f'swim.gif: {m}'))
            self.say(f'swim.gif written in {time.monotonic() - t0:.1f} s')
        except (OSError, ValueError, RuntimeError) as exc:
            return {'path': None, 'error': ' '.join(str(exc).split())}
        return {'path': str(path), 'error': None}

    def _bag_info(self):
        if 'bag_recorder' not in self.children:
            return None
        meta = self.bag_dir / 'metadata.yaml'
        info = {'path': str(self.bag_dir), 'finalised': meta.exists(), 'message_count': None, 'topics': {}}
        if meta.exists():
            try:
                from passive_swimmer_ros.safe_yaml import load_file
                m = load_file(meta, max_bytes=16 << 20)['rosbag2_bagfile_information']
                info['message_count'] = m.get('message_count')
                for t in m.get('topics_with_message_count', []):
                    info['topics'][t['topic_metadata']['name']] = t['message_count']
            except Exception as exc:  # noqa: BLE001
                info['error'] = f'could not read metadata.yaml: {exc}'
        return info


def print_table(s: dict):
    o, m = s['optimizer'], s['simulation']
    fa = s['objective'] == 'fully-actuated'
    what = f"gait {s['gait_file']}" if s.get('gait_file') else f"{s['objective']}-optimal gait"
    print(f"passive swimmer bring-up: {swimmer_label(s)}, {what}, stiffness {s['stiffness']:g}, frame {s['frame']}")
    if s.get('gait_file'):
        print(f"  gait: {s['optimizer_message']}")
    else:
        print(f"  optimizer: {s['optimizer_message']}  [{s['optimization_wall_time']:.2f} s]")
    cyc = m.get('mean_over_cycles') or []
    label = f'simulated (cycles {cyc[0]}-{cyc[-1]})' if len(cyc) > 1 else 'simulated'
    print(f"  {'':22s}{'predicted':>14s}  {label:>24s}  {'difference':>10s}")
    rows = (('forward speed |g_x|/T', 'forward_speed', 'mean_forward_speed'),
            ('net speed |g|/T [L/s]', 'speed', 'mean_speed'),
            ('average power', 'average_power', 'mean_average_power'),
            ('efficiency g_x/E', 'efficiency', 'mean_efficiency'))
    for name, pk, sk in rows:
        pred = m.get('predicted_' + pk) if fa else o.get(pk, m.get('predicted_' + pk))
        sim = m.get(sk)
        try:
            diff = f'{(sim - pred) / pred * 100:+.4f} %'
        except (TypeError, ZeroDivisionError):
            diff = ''
        print(f'  {name:22s}{pred:>14.6g}  {sim:>24.6g}  {diff:>10s}')
    print(f"  period {o.get('period', float('nan')):.6g} s; per-cycle speeds "
          + ', '.join(f'{v:.6g}' for v in (m.get('cycle_speeds') or [])))
    if fa:
        print('  note: the simulator drives alpha1 only and keeps alpha2 passive; "predicted" is the physics\' '
              'passive response to this drive, not the fully actuated optimum')
    print(f"  simulation ran at {m.get('achieved_real_time_factor', float('nan')):.3g}x real time "
          f"(requested {'max' if s['real_time_factor'] == 0 else format(s['real_time_factor'], 'g')})")
    print_outputs(s)


def print_outputs(s: dict):
    """The summary's last lines: where the bag, the animation, the summary and the logs are."""
    bag = s['bag']
    if bag is None:
        print('  bag: none (recorder not run)')
    else:
        n = bag.get('message_count')
        state = 'finalised' if bag.get('finalised') else 'NOT finalised (see logs)'
        print(f"  bag: {bag['path']} ({state}{f', {n} messages' if n is not None else ''})")
    gif = s.get('swim_gif')
    if gif is not None:
        print(f"  animation: {gif['path']}" if gif['path'] else f"  animation: not written ({gif['error']})")
    print(f"  summary: {s['summary_json']}")
    print(f"  logs: {s['logs']}")


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main(args=None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    try:
        a = parse_args(argv)
    except UsageError as exc:      # bad input: one line, exit 2 (the CLI contract)
        print(exc, file=sys.stderr)
        return 2
    # Ctrl-C and SIGTERM both stop the run cleanly (also when started as a background job,
    # which inherits SIGINT ignored)
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    from passive_swimmer_ros.nodes import startup_signal
    if startup_signal() is not None:        # stopped while the modules imported: no child started yet
        print('passive_swimmer_bringup: interrupted during start-up', file=sys.stderr)
        return 130
    try:
        b = Bringup(a)
    except BringupError as exc:
        print(f'passive_swimmer_bringup: error: {exc}', file=sys.stderr)
        return 2
    try:
        summary = b.run()
    except KeyboardInterrupt:
        signal.signal(signal.SIGINT, signal.SIG_IGN)    # cleanup is bounded by timeouts
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        b.say('interrupted: stopping the nodes')
        b.close_ros()
        b.stop_children()
        return 130
    except BringupError as exc:
        print(f'passive_swimmer_bringup: error: {exc}', file=sys.stderr)
        b.close_ros()
        b.stop_children()
        return 1
    if a.json:
        print(dumps(summary, indent=2))
    elif a.goal is not None:
        from passive_swimmer_ros.nodes.bringup_navigation import print_goal_table
        print_goal_table(summary)
    else:
        print_table(summary)
    return 0 if a.goal is None or summary['reached'] else 1


if __name__ == '__main__':
    sys.exit(main())
