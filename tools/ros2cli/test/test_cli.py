"""`ros2 --help`, `ros2 interface show`, `ros2 pkg` and `ros2 run` (no ROS graph needed)."""

import os
import pathlib
import stat

import pytest


def test_help_lists_only_the_implemented_commands(ros2):
    result = ros2('--help')
    assert result.returncode == 0
    assert result.stdout.startswith('usage: ros2 [-h] [--use-python-default-buffering]')
    listing, footer = result.stdout.split('Commands:\n', 1)[1].split('\n\n')
    assert footer == '  Call `ros2 <command> -h` for more detailed usage.\n'
    commands = {line.split()[0]: line for line in listing.splitlines()}
    for line in [
            '  daemon     Various daemon related sub-commands',
            '  interface  Show information about ROS interfaces',
            '  node       Various node related sub-commands',
            '  param      Various param related sub-commands',
            '  pkg        Various package related sub-commands',
            '  run        Run a package specific executable',
            '  service    Various service related sub-commands',
            '  topic      Various topic related sub-commands']:
        assert commands[line.split()[0]] == line
    # every listed command is one of the project's modules; nothing of ros2cli is faked
    from cyl_arm_ros2 import command
    from cyl_arm_ros2.api.verbs import modules_of
    assert sorted(commands) == sorted(modules_of(command))
    assert not {'action', 'launch', 'doctor'} & set(commands)


VERBS = {
    'topic': ['echo', 'hz', 'info', 'list', 'pub', 'type'],
    'param': ['describe', 'dump', 'get', 'list', 'load', 'set'],
    'node': ['info', 'list'],
    'service': ['call', 'list'],
    'interface': ['show'],
    'daemon': ['start', 'status', 'stop'],
}


def test_verb_help(ros2_many):
    results = ros2_many([(command, '--help') for command in VERBS])
    for (command, verbs), result in zip(VERBS.items(), results):
        assert result.returncode == 0
        listed = result.stdout.split('Commands:\n', 1)[1].split('\n\n')[0].splitlines()
        assert [line.split()[0] for line in listed] == verbs
        assert f'Call `ros2 {command} <command> -h` for more detailed usage.' in result.stdout


def test_command_without_verb_prints_its_help(ros2):
    result = ros2('param')
    assert result.returncode == 0
    assert result.stdout.startswith('usage: ros2 param [-h]')


JOINT_STATE_DEFINITION_TAIL = """\
std_msgs/Header header
\tbuiltin_interfaces/Time stamp
\t\tint32 sec
\t\tuint32 nanosec
\tstring frame_id

string[] name
float64[] position
float64[] velocity
float64[] effort
"""


def test_interface_show_expands_nested_types(ros2_many):
    result, no_comments = ros2_many([
        ('interface', 'show', 'sensor_msgs/msg/JointState'),
        ('interface', 'show', '--no-comments', 'sensor_msgs/msg/JointState')])
    assert result.returncode == 0
    assert result.stdout.startswith('# This is a message that holds data to describe the state')
    assert result.stdout.endswith('\n\n' + JOINT_STATE_DEFINITION_TAIL)
    result = no_comments
    # rosidl_adapter's parser (which ros2interface uses) does not see a bare '#' line as a
    # comment, so ros2cli keeps the four of JointState.msg's header comment
    assert result.stdout == '#\n' * 4 + JOINT_STATE_DEFINITION_TAIL.replace('\n\n', '\n')


def test_interface_show_service_and_errors(ros2_many):
    result, unknown_package, unknown_type = ros2_many([
        ('interface', 'show', 'std_srvs/srv/Trigger'),
        ('interface', 'show', 'no_such_pkg/msg/X'),
        ('interface', 'show', 'std_msgs/msg/NoSuch')])
    assert result.stdout == ('---\nbool success   # indicate successful run of triggered service\n'
                             'string message # informational, e.g. for error messages\n')
    assert (unknown_package.returncode, unknown_package.stderr) == (
        1, "Unknown package 'no_such_pkg'\n")
    assert unknown_type.returncode == 1
    assert unknown_type.stderr.startswith("Could not find the interface '")


@pytest.fixture
def fake_prefix(tmp_path):
    """An ament prefix with package `fake_pkg` and executables `ok`, `fail3`, `echo_args`."""
    prefix = tmp_path / 'install'
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'fake_pkg').write_text('')
    lib = prefix / 'lib' / 'fake_pkg'
    lib.mkdir(parents=True)
    scripts = {'ok': 'exit 0', 'fail3': 'exit 3', 'echo_args': 'echo "args: $*"'}
    for name, body in scripts.items():
        path = lib / name
        path.write_text(f'#!/bin/sh\n{body}\n')
        path.chmod(path.stat().st_mode | stat.S_IXUSR)
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = f"{prefix}{os.pathsep}{env.get('AMENT_PREFIX_PATH', '')}"
    return pathlib.Path(prefix), env


def test_pkg_executables_and_prefix(ros2_many, fake_prefix):
    prefix, env = fake_prefix
    executables, package_prefix, unknown = ros2_many([
        ('pkg', 'executables', 'fake_pkg'),
        ('pkg', 'prefix', 'fake_pkg'),
        ('pkg', 'executables', 'no_such_pkg')], env=env)
    assert executables.stdout == 'fake_pkg echo_args\nfake_pkg fail3\nfake_pkg ok\n'
    assert package_prefix.stdout == f'{prefix}\n'
    assert (unknown.returncode, unknown.stderr) == (1, 'Package not found\n')


def test_pkg_executables_of_the_workspace(ros2):
    # `make test` builds the workspace and sources it (env.sh): a failure here is a defect
    result = ros2('pkg', 'executables', 'cyl_arm_sim')
    assert result.returncode == 0, result
    assert 'cyl_arm_sim sim\n' in result.stdout


def test_run_passes_arguments_and_returns_exit_codes(ros2_many, fake_prefix):
    _, env = fake_prefix
    echo, failing, no_package, no_executable = ros2_many([
        ('run', 'fake_pkg', 'echo_args', 'a', '--ros-args', '-p', 'x:=1'),
        ('run', 'fake_pkg', 'fail3'),
        ('run', 'no_such_pkg', 'x'),
        ('run', 'fake_pkg', 'no_such_exe')], env=env)
    assert (echo.returncode, echo.stdout) == (0, 'args: a --ros-args -p x:=1\n')
    assert failing.returncode == 3
    assert failing.stdout == '[ros2run]: Process exited with failure 3\n'
    assert (no_package.returncode, no_package.stderr) == (
        1, "Package 'no_such_pkg' not found\n")
    assert (no_executable.returncode, no_executable.stderr) == (1, 'No executable found\n')
