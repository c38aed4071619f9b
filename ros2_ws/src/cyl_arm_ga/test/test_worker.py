"""The `worker` executable's command line (its run over the network: tests/test_hosts.py)."""

import pytest

from cyl_arm_ga.commands.worker import parse


def test_namespace_and_scenario_from_ros_arguments():
    args = parse(['--ros-args', '-r', '__ns:=/w1', '-p', 'scenario:=1khz_quick'])
    assert (args.namespace, args.scenario) == ('/w1', '1khz_quick')


def test_own_options_and_the_default_scenario():
    args = parse(['--namespace', '/h2'])
    assert (args.namespace, args.scenario) == ('/h2', '1khz')


def test_a_worker_is_one_pair_process_unless_separate_is_asked_for():
    assert parse(['--namespace', '/w1']).composed is True
    assert parse(['--namespace', '/w1', '--composed']).composed is True
    assert parse(['--namespace', '/w1', '--separate']).composed is False


@pytest.mark.parametrize('argv, problem', [
    ([], 'needs a namespace'), (['--namespace', 'w1'], 'needs a namespace'),
    (['--namespace', '/w1', '--scenario', 'nope'], "unknown scenario 'nope'"),
    (['--namespace', '/w1', '--separate', '--composed'], 'not allowed with argument')])
def test_bad_command_lines_are_refused_with_the_reason(argv, problem, capsys):
    with pytest.raises(SystemExit):
        parse(argv)
    assert problem in capsys.readouterr().err
