"""Installed executables (console scripts and lib/passive_swimmer_ros wrappers for `ros2 run`),
share/ files, and the launch file's structure (launch itself is not on PyPI).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import types
from pathlib import Path

import pytest

from ros_helpers import ROOT, NodeProcess, RosClient, assert_clean_exit, new_domain

from passive_swimmer_ros.nodes import EXECUTABLES
from passive_swimmer_ros.nodes.environment import ros_environment

PKG = 'passive_swimmer_ros'
MINE = {'gait_optimizer': 'passive_swimmer_ros.nodes.gait_optimizer',
        'swimmer_simulator': 'passive_swimmer_ros.nodes.swimmer_simulator',
        'passive_swimmer_bringup': 'passive_swimmer_ros.nodes.bringup'}
PREFIX = Path(sys.prefix)


def _run(argv, timeout=60):
    return subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=ros_environment(new_domain()),
                          cwd=str(ROOT))


def test_the_executables_table_is_setup_pys():
    """nodes.EXECUTABLES (whose start-up defers stop signals) names exactly setup.py's node executables."""
    import ast
    tree = ast.parse((ROOT / 'setup.py').read_text())
    table = next(n.value for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == 'EXECUTABLES')
    assert sorted(ast.literal_eval(table)) == sorted(EXECUTABLES)


def test_lib_wrappers_and_console_scripts_are_installed():
    lib = PREFIX / 'lib' / PKG
    for exe in EXECUTABLES:
        w = lib / exe
        assert w.is_file() and os.access(w, os.X_OK), f'{w} missing: run ./run setup (ros2 run looks here)'
        b = PREFIX / 'bin' / exe
        assert b.is_file() and os.access(b, os.X_OK), f'console script {b} missing'


@pytest.mark.parametrize('exe', sorted(MINE))
def test_executables_run_from_lib_bin_and_python_m(exe):
    for argv in ([str(PREFIX / 'lib' / PKG / exe), '--help'], [str(PREFIX / 'bin' / exe), '--help'],
                 [sys.executable, '-m', MINE[exe], '--help']):
        r = _run(argv)
        assert r.returncode == 0, (argv, r.stdout, r.stderr)
        assert 'usage' in r.stdout.lower() and 'Traceback' not in r.stderr, (argv, r.stdout, r.stderr)


def test_share_files_and_ament_index():
    share = PREFIX / 'share' / PKG
    assert (share / 'package.xml').is_file()
    assert (share / 'launch' / 'swimmer.launch.py').is_file()
    for cfg in ('gait_optimizer.yaml', 'swimmer_simulator.yaml'):
        assert (share / 'config' / cfg).is_file(), cfg
    assert (PREFIX / 'share' / 'ament_index' / 'resource_index' / 'packages' / PKG).is_file()
    env = ros_environment(new_domain())
    code = ('from ament_index_python.packages import get_package_prefix, get_package_share_directory;'
            f'print(get_package_prefix("{PKG}")); print(get_package_share_directory("{PKG}"))')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 0, r.stderr
    prefix, share_dir = r.stdout.split()
    assert Path(prefix).resolve() == PREFIX.resolve() and Path(share_dir).resolve() == share.resolve()


@pytest.mark.ros
def test_lib_wrapper_starts_a_node_that_answers_and_stops_on_ctrl_c():
    """What `ros2 run passive_swimmer_ros gait_optimizer` executes: wrapper -> console script -> node."""
    from std_srvs.srv import Trigger
    domain = new_domain()
    proc = NodeProcess([str(PREFIX / 'lib' / PKG / 'gait_optimizer'), '--ros-args', '-p', 'swimmer:=tlink'],
                       domain, name='lib_gait_optimizer')
    try:
        with RosClient(domain) as cl:
            cli = cl.node.create_client(Trigger, '/gait_optimizer/optimize_speed')
            cl.spin_until(cli.service_is_ready, 30, 'service of the wrapper-started node', proc)
            assert cl.get_parameters('gait_optimizer', ['swimmer'], proc=proc)['swimmer'] == 'tlink'
    finally:
        rc = proc.stop(signal.SIGINT)
    assert_clean_exit(proc, rc)


def test_launch_file_describes_the_nodes(monkeypatch):
    """launch/launch_ros are not on PyPI: import the launch file against minimal stand-ins."""
    made = []

    class Thing:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs
            made.append(self)

    def module(name, **attrs):
        m = types.ModuleType(name)
        m.__dict__.update(attrs)
        monkeypatch.setitem(sys.modules, name, m)
        return m

    module('launch', LaunchDescription=Thing)
    module('launch.actions', DeclareLaunchArgument=Thing, OpaqueFunction=Thing, RegisterEventHandler=Thing,
           Shutdown=Thing, GroupAction=Thing, LogInfo=Thing)
    module('launch.event_handlers', OnProcessExit=Thing, OnProcessIO=Thing)
    module('launch.conditions', IfCondition=Thing)
    module('launch.substitutions', LaunchConfiguration=Thing)
    module('launch_ros')
    module('launch_ros.actions', Node=Thing, PushROSNamespace=Thing)
    module('launch_ros.parameter_descriptions', ParameterValue=Thing)
    import importlib.util
    spec = importlib.util.spec_from_file_location('swimmer_launch', ROOT / 'launch' / 'swimmer.launch.py')
    mod = importlib.util.module_from_spec(spec)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(PREFIX))
    spec.loader.exec_module(mod)
    ld = mod.generate_launch_description()
    top = ld.args[0]
    groups = [a for a in top if a in made and a.args and isinstance(a.args[0], list)]
    assert len(groups) == 1, 'the nodes sit in one group under the namespace argument'
    actions = [a for a in top if a not in groups] + groups[0].args[0]
    push = [a for a in actions if a in made and a.args and getattr(a.args[0], 'args', None) == ('namespace',)]
    assert len(push) == 1 and push[0] is groups[0].args[0][0], 'PushROSNamespace(namespace) opens the group'
    nodes = [a for a in actions if a in made and a.kwargs.get('executable')]
    by = {n.kwargs['executable']: n for n in nodes}
    assert set(by) == {'gait_optimizer', 'swimmer_simulator', 'foxglove_server', 'navigator'}
    fox = by.pop('foxglove_server')             # foxglove:=true starts it (port, address from the arguments)
    assert fox.kwargs['package'] == PKG and fox.kwargs['condition'].args[0].args == ('foxglove',)
    assert set(fox.kwargs['parameters'][0]) == {'port', 'address', 'use_sim_time'}
    for exe, node in by.items():
        assert node.kwargs['package'] == PKG and node.kwargs['name'] == exe
        cfg = node.kwargs['parameters'][0]
        assert Path(cfg).is_file() and Path(cfg).name == f'{exe}.yaml'
    assert ('gait', 'gait_optimizer/optimal_gait') in by['swimmer_simulator'].kwargs['remappings']
    # navigate:=true adds the navigator, its gaits on the simulator's topic
    assert by['navigator'].kwargs['condition'].args[0].args == ('navigate',)
    assert ('gait', 'gait_optimizer/optimal_gait') in by['navigator'].kwargs['remappings']
    opaque = [a for a in actions if a in made and 'function' in a.kwargs]
    assert len(opaque) == 1
    declared = {a.args[0] for a in actions if a in made and a.args and isinstance(a.args[0], str)}
    assert {'namespace', 'swimmer', 'stiffness', 'real_time_factor', 'record', 'use_sim_time', 'foxglove', 'navigate',
            'foxglove_port', 'foxglove_address'} <= declared
    # a node that dies (e.g. stiffness:=-1 at start-up) shuts the launch down with its reason
    handlers = [a.args[0] for a in actions if a in made and a.args and isinstance(a.args[0], Thing)]
    for node in by.values():
        io = next(h for h in handlers if h.kwargs.get('target_action') is node and 'on_stderr' in h.kwargs)
        ex = next(h for h in handlers if h.kwargs.get('target_action') is node and 'on_exit' in h.kwargs)
        on_exit = ex.kwargs['on_exit']
        assert on_exit(types.SimpleNamespace(returncode=0, action=node), None) is None
        io.kwargs['on_stderr'](types.SimpleNamespace(text=b'swimmer_simulator: error: bad parameter override: '
                                                          b'stiffness must be > 0 (got -1.0)\n'))
        action = types.SimpleNamespace(name=node.kwargs['executable'])
        (log, shutdown) = on_exit(types.SimpleNamespace(returncode=2, action=action), None)
        reason = shutdown.kwargs['reason']
        assert log.kwargs['msg'] == reason          # printed where the launch user sees it
        assert reason.startswith(f"{node.kwargs['executable']} exited with code 2: ") and 'got -1.0' in reason
