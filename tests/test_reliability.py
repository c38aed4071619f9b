"""Faults and bad input injected for real into the optimizer over ROS.

Real processes, real signals, real namespaces: a worker's `sim` or `smc` is killed or stopped
mid-episode (one worker's, or two workers' at once), the optimizer itself is killed,
interrupted or runs out of disk, and every parameter is tried with values it must refuse.
The fault-free result these runs must end
with is that of the same settings and seed on the twin, which a fault-free run over ROS equals
bit for bit (test_optimizer). Each run has a namespace of its own (`-r __ns:=/rel_...`, so its
workers are /rel_.../w1 and /w2) and its processes are found by their command lines in /proc.
"""

import concurrent.futures
import csv
import json
import os
import re
import signal
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticStatus
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rosbags.rosbag2 import Reader

from cyl_arm_ga.workers.processes import executable


SMALL = ('scenario:=1khz_quick', 'population_size:=6', 'max_generations:=3', 'seed:=7',
         'verify:=none')
OVER_ROS = ('evaluation:=ros', 'workers:=2')
WORKER_PROCESSES = 2  # of OVER_ROS: one pair process per worker (compose_workers)
STALL_TIMEOUT = 3.0
RESULT_KEYS = ('best_fitness', 'best_genes', 'generations', 'evaluations', 'stop_reason')
RUN_TIMEOUT = 300.0  # s: a small run takes seconds alone, minutes on a loaded machine
FAILED = re.compile(r'\[WARN\] \[(\d+\.\d+)\] \[[^\]]*\]: worker (\S+) failed \((.*)\); '
                    r'replacing it')


def diverged_rows(run_directory):
    """The rows of a run's diverged.csv (one per diverged episode)."""
    with open(run_directory / 'diverged.csv', newline='') as stream:
        return list(csv.DictReader(stream))


def optimizer_command(output_dir, *parameters, namespace=None):
    command = [executable('cyl_arm_ga', 'optimizer'), '--ros-args']
    if namespace:
        command += ['-r', f'__ns:={namespace}']
    command += ['-p', f'output_dir:={output_dir}']
    for parameter in parameters:
        command += ['-p', parameter]
    return command


def run_optimizer(output_dir, *parameters, namespace=None, timeout=RUN_TIMEOUT, env=None):
    return subprocess.run(optimizer_command(output_dir, *parameters, namespace=namespace),
                          capture_output=True, text=True, timeout=timeout, env=env,
                          stdin=subprocess.DEVNULL)


def start_optimizer(processes, tmp_path, name, *parameters, namespace=None, env=None):
    """An optimizer in the background, its output in <name>.log; returns (process, dir, log)."""
    log = tmp_path / f'{name}.log'
    with open(log, 'w') as stream:
        process = processes.start(
            optimizer_command(tmp_path / name, *parameters, namespace=namespace),
            stdout=stream, stdin=subprocess.DEVNULL, env=env)
    return process, tmp_path / name, log


def result_of(output_dir):
    return json.loads((output_dir / 'result.json').read_text())


def assert_same_result(result, reference):
    for key in RESULT_KEYS:
        assert result[key] == reference[key], key


def checkpoint_generation(output_dir):
    """The last generation in checkpoint.json, -1 before the first (it is never half-written)."""
    try:
        return json.loads((output_dir / 'checkpoint.json').read_text())['ga']['generation']
    except (OSError, ValueError, KeyError):
        return -1


# -- processes, from /proc ------------------------------------------------------------------
def command_lines():
    """{pid: [arguments]} of every process that has a command line (zombies have none)."""
    lines = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/cmdline', 'rb') as stream:
                    arguments = stream.read().split(b'\0')
            except OSError:
                continue
            if arguments and arguments[0]:
                lines[int(entry)] = [a.decode(errors='replace') for a in arguments if a]
    return lines


CHECKOUT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def processes_of(namespace):
    """Pids of this checkout's processes started with `__ns:=<namespace>` or below it (a
    test session of another checkout on this machine may use the same namespaces)."""
    def inside(argument):
        return argument == f'__ns:={namespace}' or argument.startswith(f'__ns:={namespace}/')
    return sorted(pid for pid, arguments in command_lines().items()
                  if any(inside(a) for a in arguments)
                  and any(a.startswith(CHECKOUT + os.sep) for a in arguments[:2]))


WORKER_EXECUTABLES = {'sim': 'cyl_arm_sim/sim', 'smc': 'cyl_arm_smc/smc',
                      'pair': 'cyl_arm_ga/pair'}


def worker_process(namespace, node):
    """The pid of the worker's `sim`, `smc` or `pair` in `namespace` (exactly), or None."""
    for pid, arguments in command_lines().items():
        if f'__ns:={namespace}' in arguments and any(
                a.endswith(WORKER_EXECUTABLES[node]) for a in arguments):
            return pid
    return None


def gone(pid):
    """True once `pid` has ended and been reaped (a zombie still has its /proc entry)."""
    return not os.path.exists(f'/proc/{pid}')


def zombie_children(pid):
    zombies = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as stream:
                    fields = stream.read().rpartition(')')[2].split()
            except OSError:
                continue
            if fields[0] == 'Z' and int(fields[1]) == pid:
                zombies.append(int(entry))
    return zombies


@pytest.fixture(scope='module')
def reference(tmp_path_factory):
    """The fault-free result of SMALL (on the twin, equal to the same run over ROS)."""
    output = tmp_path_factory.mktemp('reference') / 'run'
    completed = run_optimizer(output, *SMALL, 'record:=none')
    assert completed.returncode == 0, completed.stderr
    return result_of(output)


# -- a worker killed or hung mid-episode ---------------------------------------------------
# On each layout, two runs at once: in one a worker's process exits (SIGKILL), in the other it
# stalls (SIGSTOP). composed: its pair (the default); separate: its sim in one, its smc in the
# other. `make soak` (CYL_ARM_SOAK=1) runs each signal on each of the three processes, alone.
FAULTS = {'composed': [('pair', signal.SIGKILL), ('pair', signal.SIGSTOP)],
          'separate': [('sim', signal.SIGKILL), ('smc', signal.SIGSTOP)]}
if os.environ.get('CYL_ARM_SOAK'):
    FAULTS = {f'{signum.name}-{node}': [(node, signum)] for node in ('pair', 'sim', 'smc')
              for signum in (signal.SIGKILL, signal.SIGSTOP)}


def start_faulty_run(processes, tmp_path, wait_until, namespace, composed):
    """A SMALL run over ROS in `namespace`, from its first checkpoint on, when both workers
    are busy with generation 1; returns (optimizer, output directory, log)."""
    optimizer, output, log = start_optimizer(
        processes, tmp_path, namespace[1:], *SMALL, *OVER_ROS, 'record:=none',
        f'stall_timeout:={STALL_TIMEOUT}',
        'compose_workers:=' + ('true' if composed else 'false'), namespace=namespace)
    assert wait_until(lambda: checkpoint_generation(output) >= 0, RUN_TIMEOUT), log.read_text()
    return optimizer, output, log


def assert_replaced(wait_until, log, faults, injected):
    """Each worker of `faults` ({worker: (node, victim pid, signal)}), from the moment the
    signals were sent: its failure is found in the run's log within its bound, its `node`
    process ended and reaped (a stopped one too), a new one started. All are watched at once:
    a replacement lives only as long as the run."""
    found = {worker: {} for worker in faults}

    def watch():
        text = log.read_text()
        for worker, (node, victim, _) in faults.items():
            seen = found[worker]
            for match in FAILED.finditer(text):
                if match.group(2) == worker and float(match.group(1)) >= injected - 0.5:
                    seen.setdefault('failure', (float(match.group(1)), match.group(3)))
            if worker_process(worker, node) not in (None, victim):
                seen['started'] = True
            if gone(victim):
                seen['gone'] = True
        return all(len(seen) == 3 for seen in found.values())
    assert wait_until(watch, STALL_TIMEOUT + 60), (
        f'not every worker was found failed, its process gone and a new one started (seen: '
        f'{found})\n{log.read_text()}')
    for worker, (_, _, signum) in faults.items():
        stamp, reason = found[worker]['failure']
        if signum == signal.SIGKILL:
            assert 'process exited' in reason
            assert stamp - injected < 5.0, reason
        else:
            assert f'no progress for {STALL_TIMEOUT:g} s' in reason
            assert stamp - injected < STALL_TIMEOUT + 5.0, reason


def assert_ends_with_the_reference(optimizer, output, log, namespace, reference, replaced):
    assert zombie_children(optimizer.pid) == []
    assert optimizer.wait(timeout=RUN_TIMEOUT) == 0, log.read_text()
    result = result_of(output)
    assert_same_result(result, reference)
    assert result['worker_replacements'] >= replaced
    assert processes_of(namespace) == []


def a_worker_fails_mid_episode(processes, tmp_path, wait_until, reference, node, signum):
    """A run whose worker w1 gets `signum` on its `node` process in generation 1: the failure
    is found, the process ended and replaced, and the run ends with the fault-free result."""
    namespace = f'/rel_{node}_{signum.name.lower()}'
    optimizer, output, log = start_faulty_run(processes, tmp_path, wait_until, namespace,
                                              composed=node == 'pair')
    victim = worker_process(f'{namespace}/w1', node)
    assert victim is not None, command_lines()
    injected = time.time()
    os.kill(victim, signum)
    assert_replaced(wait_until, log, {f'{namespace}/w1': (node, victim, signum)}, injected)
    assert_ends_with_the_reference(optimizer, output, log, namespace, reference, replaced=1)


@pytest.mark.parametrize('faults', FAULTS.values(), ids=FAULTS.keys())
def test_a_killed_or_hung_worker_is_replaced_and_its_episode_run_again(
        processes, tmp_path, wait_until, reference, faults):
    with concurrent.futures.ThreadPoolExecutor(len(faults)) as runs:
        started = [runs.submit(a_worker_fails_mid_episode, processes, tmp_path, wait_until,
                               reference, node, signum) for node, signum in faults]
        for run in started:
            run.result()  # its failed assertion, if any


def test_two_workers_failing_at_once_are_both_replaced(
        processes, tmp_path, wait_until, reference):
    """w1's pair killed and w2's stopped at the same moment, in generation 1: whichever
    failure is found first, its replacement starting does not stop the other's being found,
    and both are replaced."""
    namespace = '/rel_two_failures'
    optimizer, output, log = start_faulty_run(processes, tmp_path, wait_until, namespace,
                                              composed=True)
    faults = {'w1': signal.SIGKILL, 'w2': signal.SIGSTOP}
    victims = {worker: worker_process(f'{namespace}/{worker}', 'pair') for worker in faults}
    assert None not in victims.values(), command_lines()
    injected = time.time()
    for worker, signum in faults.items():
        os.kill(victims[worker], signum)
    assert_replaced(wait_until, log, {f'{namespace}/{worker}': ('pair', victims[worker], signum)
                                      for worker, signum in faults.items()}, injected)
    assert_ends_with_the_reference(optimizer, output, log, namespace, reference, replaced=2)


# -- the optimizer killed, interrupted, out of disk ----------------------------------------
def test_a_killed_optimizer_leaves_no_worker_and_resumes_to_the_same_result(
        processes, tmp_path, wait_until, reference):
    namespace = '/rel_kill9'
    optimizer, output, log = start_optimizer(
        processes, tmp_path, 'run', *SMALL, *OVER_ROS, 'record:=all', namespace=namespace)
    assert wait_until(lambda: checkpoint_generation(output) >= 1, RUN_TIMEOUT), log.read_text()
    workers = [pid for pid in processes_of(namespace) if pid != optimizer.pid]
    assert len(workers) == WORKER_PROCESSES, command_lines()
    os.kill(optimizer.pid, signal.SIGKILL)
    optimizer.wait(timeout=10)
    killed_at = checkpoint_generation(output)
    assert 1 <= killed_at < 3, 'the run finished before it could be killed'
    # PR_SET_PDEATHSIG: the workers end with the optimizer, even when it cannot stop them.
    assert wait_until(lambda: all(gone(pid) for pid in workers), 15), command_lines()
    assert processes_of(namespace) == []
    assert not (output / 'bag' / 'metadata.yaml').exists()  # killed: never closed

    resumed = run_optimizer(output, *SMALL, *OVER_ROS, 'record:=all', 'resume:=true',
                            namespace=namespace)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert_same_result(result_of(output), reference)
    assert 'recovered the bag of the interrupted run' in resumed.stderr
    # The interrupted run's bag is whole again (reindexed) and a new one holds the rest.
    assert (output / 'bag' / 'metadata.yaml').is_file()
    with Reader(output / 'bag') as bag:
        recovered = {c.topic: c.msgcount for c in bag.connections}
        assert sum(recovered.values()) == bag.message_count > 0
    assert recovered.get(f'{namespace}/w1/joint_states', 0) + \
        recovered.get(f'{namespace}/w2/joint_states', 0) > 0
    with Reader(output / 'bag_resumed_1') as bag:
        counts = {c.topic: c.msgcount for c in bag.connections}
    # Progress and episode markers under the optimizer's name, as they are published.
    assert counts[f'{namespace}/optimizer/best_fitness'] == 3 - killed_at
    assert counts[f'{namespace}/optimizer/episode'] >= 1
    assert processes_of(namespace) == []


def episode_starts(ros_context, namespaces):
    """{namespace: receive times (ns) of the 'running' statuses of its workers' sims}: the
    episode starts of the runs in `namespaces`, and the executor that receives them."""
    node = rclpy.create_node('episode_watch', context=ros_context)
    starts = {namespace: [] for namespace in namespaces}

    def status_callback(namespace, message):
        if dict((v.key, v.value) for v in message.values).get('status') == 'running':
            starts[namespace].append(time.time_ns())
    for namespace in namespaces:
        for worker in ('w1', 'w2'):
            node.create_subscription(
                DiagnosticStatus, f'{namespace}/{worker}/sim/status',
                lambda message, namespace=namespace: status_callback(namespace, message),
                QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    return starts, executor


def stop_watching(executor):
    """End the watch of `episode_starts`: its node leaves the graph (later tests list every
    node of the domain)."""
    nodes = executor.get_nodes()
    executor.shutdown()
    for node in nodes:
        node.destroy_node()


def checkpoint_written(output_dir):
    """The modification time (ns) of a run's checkpoint.json, None before the first."""
    try:
        return (output_dir / 'checkpoint.json').stat().st_mtime_ns
    except FileNotFoundError:
        return None


STOP_SIGNALS = {signal.SIGINT: '/rel_sigint', signal.SIGTERM: '/rel_sigterm'}


def test_sigint_and_sigterm_stop_cleanly_and_the_run_resumes(
        processes, tmp_path, wait_until, reference, ros_context):
    """A run for each signal, both at once (in two namespaces), each stopped in an episode of
    generation 1: one that started after generation 0's checkpoint."""
    starts, executor = episode_starts(ros_context, STOP_SIGNALS.values())
    runs = {signum: start_optimizer(processes, tmp_path, signum.name, *SMALL, *OVER_ROS,
                                    'record:=all', namespace=namespace)
            for signum, namespace in STOP_SIGNALS.items()}
    stopped = {}  # signal: the run's processes when it was sent

    def stop_those_in_generation_1():
        executor.spin_once(timeout_sec=0.02)
        for signum, (optimizer, output, _) in runs.items():
            written = checkpoint_written(output)
            namespace = STOP_SIGNALS[signum]
            if signum in stopped or written is None or not any(
                    start > written for start in starts[namespace]):
                continue
            run = processes_of(namespace)
            assert optimizer.pid in run and len(run) == 1 + WORKER_PROCESSES, command_lines()
            os.kill(optimizer.pid, signum)
            stopped[signum] = run
        return len(stopped) == len(runs)
    try:
        assert wait_until(stop_those_in_generation_1, RUN_TIMEOUT), (
            f'no episode of generation 1 started in the runs of '
            f'{sorted(s.name for s in set(runs) - set(stopped))}')
    finally:
        stop_watching(executor)
    resumed = {}
    for signum, (optimizer, output, log) in runs.items():
        assert optimizer.wait(timeout=60) == 130, log.read_text()
        text = log.read_text()
        assert f'stopped by {signum.name}; checkpoint kept in {output}' in text
        assert 'Traceback' not in text
        # Workers ended and reaped before the optimizer exited: nothing left, not even a
        # zombie.
        assert all(gone(pid) for pid in stopped[signum] if pid != optimizer.pid), \
            command_lines()
        assert processes_of(STOP_SIGNALS[signum]) == []
        # The bag was closed (metadata.yaml written) and reads.
        assert (output / 'bag' / 'metadata.yaml').is_file()
        with Reader(output / 'bag') as bag:
            assert bag.message_count > 0
        assert 0 <= checkpoint_generation(output) < 3
        resumed[signum] = processes.start(
            optimizer_command(output, *SMALL, 'record:=none', 'resume:=true',
                              namespace=STOP_SIGNALS[signum]), stdin=subprocess.DEVNULL)
    for signum, process in resumed.items():
        output, _ = process.communicate(timeout=RUN_TIMEOUT)
        assert process.returncode == 0, output
        assert_same_result(result_of(runs[signum][1]), reference)


@pytest.fixture
def small_disk(tmp_path):
    """A tmpfs of 1.5 MB: room for the first generation's bag, not for the whole run."""
    mount_point = tmp_path / 'disk'
    mount_point.mkdir()
    mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=1500k', 'tmpfs',
                              str(mount_point)], capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here (needs root): {mounted.stderr.strip()}')
    try:
        yield mount_point
    finally:
        subprocess.run(['umount', '-l', str(mount_point)], capture_output=True)


def test_a_full_disk_stops_the_run_cleanly_keeping_the_checkpoint(small_disk):
    namespace = '/rel_disk'
    output = small_disk / 'run'
    completed = run_optimizer(output, *SMALL, *OVER_ROS, 'record:=all', namespace=namespace)
    assert completed.returncode == 1, completed.stdout + completed.stderr
    assert 'No space left on device' in completed.stderr
    assert 'Traceback' not in completed.stderr
    assert f'the last checkpoint in {output} is intact' in completed.stderr
    checkpoint = json.loads((output / 'checkpoint.json').read_text())
    assert 0 <= checkpoint['ga']['generation'] < 3
    assert not (output / 'result.json').exists()
    assert processes_of(namespace) == []


# -- bad input ------------------------------------------------------------------------------
# Every optimizer parameter with a value it must refuse: wrong type, NaN, ±inf, out of range.
# (evaluation, scenario, population_size:=1 and record are in test_optimizer.)
BAD_PARAMETERS = [
    'scenario:=5', 'law:=pid', 'boundary_layer:=-1.0', 'boundary_layer:=.inf',
    'population_size:=abc', 'population_size:=2.5', 'max_generations:=-1',
    'max_evaluations:=-5', 'crossover_fraction:=2.0', 'crossover_fraction:=.nan',
    'elite_count:=4', 'fitness_limit:=.nan', 'fitness_limit:=abc', 'stall_generations:=0',
    'function_tolerance:=.inf', 'seed:=-1', 'seed:=1.5', 'workers:=0', 'workers:=two',
    'spawn_workers:=3', 'worker_namespaces:=[w1]', 'worker_namespaces:=[1, 2]',
    'verify:=always', 'resume:=maybe', 'stall_timeout:=0.0', 'stall_timeout:=.nan',
    'seed:=[]',
]
# What the refused runs would otherwise do: little (a parameter given twice is ambiguous).
CHEAP = {'scenario': '1khz_quick', 'population_size': '4', 'max_generations': '0',
         'verify': 'none', 'record': 'none'}


def refusal_of(bad, output_dir):
    """The SettingsError the optimizer node gives for `-p bad` (and CHEAP), parsed from the
    command line as the executable's are; None if it takes the settings."""
    from cyl_arm_ga.commands.optimizer_node import OptimizerNode
    from cyl_arm_ga.commands.optimizer_node import SettingsError
    name = bad.split(':=')[0]
    arguments = ['--ros-args', '-p', f'output_dir:={output_dir}', '-p', bad]
    for key, value in CHEAP.items():
        if key != name:
            arguments += ['-p', f'{key}:={value}']
    context = rclpy.Context()
    rclpy.init(args=arguments, context=context)
    node = None
    try:
        node = OptimizerNode(context=context)
        node.settings()
    except SettingsError as error:
        return str(error)
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return None


def test_every_bad_optimizer_parameter_is_refused_naming_it(tmp_path):
    wrong = []
    for i, bad in enumerate(BAD_PARAMETERS):
        name = bad.split(':=')[0]
        reason = refusal_of(bad, tmp_path / f'run{i}')
        if reason is None or not re.search(rf'\b{name}\b', reason):
            wrong.append(f'{bad}: {reason}')
    assert not wrong, '\n'.join(wrong)
    assert not list(tmp_path.iterdir()), 'a refused run made its output directory'


# Each path of a refusal as the executable gives it: a type refused when the parameter is
# declared, a value refused by the settings' validation, a parameter given no value.
REFUSED_BY_THE_EXECUTABLE = ['spawn_workers:=3', 'crossover_fraction:=.nan', 'seed:=[]']


def test_a_bad_optimizer_parameter_exits_2_naming_it(processes, tmp_path):
    started = {}
    for i, bad in enumerate(REFUSED_BY_THE_EXECUTABLE):
        name = bad.split(':=')[0]
        cheap = [f'{k}:={v}' for k, v in CHEAP.items() if k != name]
        started[bad] = (name, tmp_path / f'run{i}', processes.start(
            optimizer_command(tmp_path / f'run{i}', bad, *cheap), stdin=subprocess.DEVNULL))
    wrong = []
    for bad, (name, output, process) in started.items():
        text, _ = process.communicate(timeout=120)
        named = re.search(rf'^optimizer: .*\b{name}\b', text, re.MULTILINE)
        if process.returncode != 2 or not named or 'Traceback' in text or output.exists():
            wrong.append(f'{bad}: exit {process.returncode}\n{text}')
    assert not wrong, '\n'.join(wrong)


def test_malformed_smc_parameter_files_exit_non_zero_naming_file_and_key(processes, tmp_path):
    """Beyond test_smc_node (a missing file, b = 0): files that are not what they claim."""
    files = {
        'not_yaml': ('/**:\n  ros__parameters:\n    c1: [20.0, 1.0\n', None),
        'wrong_type': ('/**:\n  ros__parameters:\n    c1: twenty\n', 'c1'),
        'list_for_a_gain': ('/**:\n  ros__parameters:\n    c3: [20.0, 1.0]\n', 'c3'),
        'nan_gain': ('/**:\n  ros__parameters:\n    lambda2: .nan\n', 'lambda2'),
        'no_ros_parameters': ('/**:\n  c1: 20.0\n', 'ros__parameters'),
    }
    started = {}
    for name, (text, key) in files.items():
        path = tmp_path / f'{name}.yaml'
        path.write_text(text)
        started[name] = (path, key, processes.start(
            [executable('cyl_arm_smc', 'smc'), '--ros-args', '-r', '__ns:=/rel_params',
             '--params-file', str(path)], stdin=subprocess.DEVNULL))
    for name, (path, key, process) in started.items():
        output, _ = process.communicate(timeout=120)
        assert process.returncode != 0, f'{name}: {output}'
        assert 'Traceback' not in output, output
        reason = output[output.index('smc: invalid'):]
        assert str(path) in reason, output
        assert key is None or key in reason, output


def test_evaluate_refuses_bad_arguments_with_exit_2_and_a_reason(processes, tmp_path, capsys):
    not_yaml = tmp_path / 'not_yaml.yaml'
    not_yaml.write_text('/**:\n  ros__parameters:\n    c1: [20.0\n')
    wrong_type = tmp_path / 'wrong_type.yaml'
    wrong_type.write_text('/**:\n  ros__parameters:\n' + ''.join(
        f'    {n}: {"abc" if n == "c5" else 1.0}\n'
        for n in ('c1', 'c2', 'c3', 'c4', 'c5', 'c6', 'lambda1', 'lambda2', 'lambda3')))
    cases = {
        'lambda3 must be finite': ['--gains', '20,1,20,1,20,1,50,50,nan'],
        'c2 (b1, the ė weight) must be > 0': ['--gains', '20,0,20,1,20,1,50,50,50'],
        'lambda1 must be >= 0': ['--gains', '20,1,20,1,20,1,-50,50,50'],
        '--gains: not a list of numbers': ['--gains', 'a,b,c,d,e,f,g,h,i'],
        "unknown scenario 'nowhere'": ['--scenario', 'nowhere'],
        '--repeat must be >= 1': ['--repeat', '0'],
        "invalid choice: 'tcp'": ['--backend', 'tcp'],
        'boundary_layer must be finite and >= 0': ['--boundary-layer', '-1'],
        f'{not_yaml}: not YAML': ['--params-file', str(not_yaml)],
        f'{wrong_type}: c5 must be a number': ['--params-file', str(wrong_type)],
        'No such file or directory': ['--params-file', str(tmp_path / 'missing.yaml')],
        '--namespace must be absolute': ['--backend', 'ros', '--namespace', 'w1'],
        'not allowed with argument': ['--preset', 'table2', '--gains', '1,1,1,1,1,1,1,1,1'],
        '--plants: N must be >= 1': ['--plants', '2:0'],
        "--plants: not SEED:N (two integers, like 2:30): '30'": ['--plants', '30'],
        '--plants: SEED must be >= 0': ['--plants=-1:3'],
    }
    # Each refusal from evaluate's main, in this process; the first two (one refused by the
    # parser, one by main's own checks) also from the executable, at once.
    from cyl_arm_ga.commands.evaluate import main
    wrong = []
    for reason, arguments in cases.items():
        with pytest.raises(SystemExit) as exited:
            main(arguments)
        output = capsys.readouterr().err
        if exited.value.code != 2 or reason not in output[output.index('evaluate: error:'):]:
            wrong.append(f'{arguments}: exit {exited.value.code}: {output}')
    assert not wrong, '\n'.join(wrong)
    started = {reason: processes.start([executable('cyl_arm_ga', 'evaluate'), *cases[reason]],
                                       stdin=subprocess.DEVNULL)
               for reason in ("invalid choice: 'tcp'", '--namespace must be absolute')}
    for reason, process in started.items():
        output, _ = process.communicate(timeout=120)
        assert process.returncode == 2, output
        assert 'Traceback' not in output, output
        assert reason in output[output.index('evaluate: error:'):], output


def test_diverging_individuals_cost_the_penalty_and_a_row_of_diverged_csv_and_the_ga_goes_on(
        processes, tmp_path):
    """In 1khz, seed 2's first generation has two individuals that diverge (the twin says)."""
    settings = ('scenario:=1khz', 'population_size:=4', 'max_generations:=1', 'seed:=2',
                'verify:=none', 'record:=none')
    namespace = '/rel_diverge'
    twin, over_ros = [  # at once
        processes.start(optimizer_command(tmp_path / name, *settings, *more,
                                          namespace=run_namespace), stdin=subprocess.DEVNULL)
        for name, more, run_namespace in (('twin', (), None), ('ros', OVER_ROS, namespace))]
    for run in (twin, over_ros):
        output, _ = run.communicate(timeout=RUN_TIMEOUT)
        assert run.returncode == 0, output
    assert_same_result(result_of(tmp_path / 'ros'), result_of(tmp_path / 'twin'))
    history = (tmp_path / 'ros' / 'history.csv').read_text().splitlines()
    assert len(history) == 3  # header, generations 0 and 1: the GA went on
    assert float(history[1].split(',')[4]) == 1e6  # worst of generation 0
    diverged = diverged_rows(tmp_path / 'ros')
    assert len(diverged) >= 2
    assert all(re.fullmatch(rf'{namespace}/w[12]', row['where']) for row in diverged)
    on_twin = diverged_rows(tmp_path / 'twin')
    keys = ('generation', 'individual', 'reason', 'diverged_at', 'fitness')
    assert [[row[k] for k in keys] for row in diverged] == [[row[k] for k in keys]
                                                            for row in on_twin]
    assert all(row['reason'] and 0 < float(row['diverged_at']) < 2.0 for row in diverged)
    # counted in generation 0's row of the table and of history.csv
    assert int(history[1].split(',')[7]) == sum(row['generation'] == '0' for row in diverged)


# -- two runs at once -------------------------------------------------------------------------
def test_runs_on_two_domains_and_in_two_namespaces_do_not_disturb_each_other(
        processes, tmp_path, reference, spare_domains):
    """Three runs at once: two on two spare domains reserved for these tests, both on /w1 and
    /w2, and a third on the first domain in a namespace of its own."""
    first, second = spare_domains(2)
    runs = []
    for name, domain, namespace in (('domain_a', first, None), ('domain_b', second, None),
                                    ('namespaced', first, '/run_c')):
        runs.append(start_optimizer(processes, tmp_path, name, *SMALL, *OVER_ROS,
                                    'record:=none', namespace=namespace,
                                    env=dict(os.environ, ROS_DOMAIN_ID=str(domain))))
    for optimizer, output, log in runs:
        assert optimizer.wait(timeout=RUN_TIMEOUT) == 0, log.read_text()
        result = result_of(output)
        assert_same_result(result, reference)
        assert result['worker_replacements'] == 0, log.read_text()
    assert processes_of('/run_c') == []
