"""The `ros2` command on this project's own live nodes and bags, as a user inspects them.

The module's fixture starts the `ros2` daemon and a realtime sim + smc, and waits (bounded)
until the daemon's graph holds all of them; from then on every command must be right the
first time: no test asks again.
"""

import math
import os
import re
import signal
import subprocess
import time

import pytest
import yaml

from cyl_arm_ga.workers.processes import executable
from cyl_arm_ros2.api import daemon


NS = '/live'
START_TIMEOUT = 120.0  # the first start after a build compiles the numba kernels
COMMAND_TIMEOUT = 60.0
# ros2cli's report of a message-lost event, as it prints it before a message
LOST_NOTICES = re.compile(r'(A message was lost!!!\n\ttotal count change:\d+\n'
                          r'\ttotal count: \d+---\n)*')
PRINTED_HALF = 0.0005  # s: half the last digit of hz's min and max
NODES = [f'{NS}/sim', f'{NS}/smc']
TOPICS = ['/live/arm_markers', '/live/effort_controller/commands', '/live/joint_states',
          '/live/robot_description', '/live/sim/status', '/live/smc/reference',
          '/live/smc/sliding_surface', '/live/smc/status', '/live/smc/tracking_error',
          '/parameter_events', '/rosout']


def ros2(*args, timeout=COMMAND_TIMEOUT):
    return subprocess.run(['ros2', *args], capture_output=True, text=True, timeout=timeout)


def only_message(echo_output):
    """The one YAML document `ros2 topic echo --once` printed, and how many lost-message
    notices came before it (a 1 kHz writer can outrun a reader whose process is starting:
    ros2cli reports those losses as they are, and so does this project's `ros2`)."""
    notices = LOST_NOTICES.match(echo_output).group(0)
    message = echo_output[len(notices):]
    assert message.count('---\n') == 1 and message.endswith('---\n'), echo_output
    return yaml.safe_load(message[:-len('---\n')]), notices.count('A message was lost')


def wait_for_daemon_graph(missing, timeout, what):
    """Poll the daemon until `missing(node)` is empty; fail naming what never appeared."""
    deadline = time.monotonic() + timeout
    while True:
        with daemon.DaemonNode() as node:
            absent = missing(node)
        if not absent:
            return
        assert time.monotonic() < deadline, f'{what}: never in the daemon\'s graph: {absent}'
        time.sleep(0.1)


def live_graph_missing(node):
    names = {ns.rstrip('/') + '/' + name for name, ns in node.get_node_names_and_namespaces()}
    topics = {name for name, _ in node.get_topic_names_and_types()}
    services = {name for name, _ in node.get_service_names_and_types()}
    return ([n for n in NODES if n not in names] + [t for t in TOPICS if t not in topics]
            + [s for s in (f'{NS}/smc/get_parameters', f'{NS}/smc/set_parameters',
                           f'{NS}/sim/reset') if s not in services]
            + ([] if node.count_subscribers(f'{NS}/joint_states') else ['a state reader']))


@pytest.fixture(scope='module')
def own_domain(spare_domains):
    """A ROS domain of the module's own: the graph it checks holds its nodes and no others
    (a node killed by an earlier test stays in a domain's graph until its lease runs out)."""
    session_domain = os.environ['ROS_DOMAIN_ID']
    (os.environ['ROS_DOMAIN_ID'],) = (str(d) for d in spare_domains(1))
    yield
    os.environ['ROS_DOMAIN_ID'] = session_domain


@pytest.fixture(scope='module')
def ros2_daemon(own_domain):
    """The daemon of the module's domain, started for the module and stopped after it."""
    started = ros2('daemon', 'start')
    assert started.stdout in ('The daemon has been started\n',
                              'The daemon is already running\n'), started
    assert ros2('daemon', 'status').stdout == 'The daemon is running\n'
    yield
    stopped = ros2('daemon', 'stop')
    assert stopped.stdout == 'The daemon has been stopped\n', stopped
    assert ros2('daemon', 'status').stdout == 'The daemon is not running\n'


class LoggedNodes:
    """Node processes in one namespace, their output in log files, for a failure to say
    whether each still runs and what it logged last (e.g. a realtime loop that diverged).
    They are started through `processes`, which ends them."""

    def __init__(self, log_dir, namespace, processes):
        self.log_dir = log_dir
        self.namespace = namespace
        self._registry = processes
        self.nodes = {}  # name -> its process

    def start(self, package, name, *parameters):
        with open(self.log_dir / f'{name}.log', 'w') as log:
            self.nodes[name] = self._registry.start(
                [executable(package, name), '--ros-args', '-r', f'__ns:={self.namespace}',
                 *parameters], stdout=log)

    def describe(self):
        return '\n'.join(
            f'{name}: {"running" if p.poll() is None else f"ended with {p.returncode}"}; its '
            f'log ends: {(self.log_dir / f"{name}.log").read_text()[-800:]!r}'
            for name, p in self.nodes.items())


@pytest.fixture(scope='module')
def live_system(ros2_daemon, module_processes, tmp_path_factory):
    """A realtime sim (1 kHz) and an smc in namespace /live, for the whole module.

    Its loop can diverge: a realtime plant runs on with the last command while its
    controller waits for a CPU (a storm of fresh `ros2` processes can starve it). The tests
    here use its graph, parameters and reset service; those that need states flowing use the
    still sim below (or reset it first)."""
    live = LoggedNodes(tmp_path_factory.mktemp('live'), NS, module_processes)
    live.start('cyl_arm_sim', 'sim', '-p', 'scenario:=1khz')
    live.start('cyl_arm_smc', 'smc')
    wait_for_daemon_graph(live_graph_missing, START_TIMEOUT, 'the live sim and smc')
    return live


# -- the graph, every time ----------------------------------------------------------------------
GRAPH_COMMANDS = [(('node', 'list'), NODES), (('topic', 'list'), TOPICS),
                  (('param', 'get', f'{NS}/smc', 'c1'), ['Double value is: 20.0'])]
RUNS = 3  # fresh processes of each command, started at once (how often --no-daemon misses
# is figure 7 of `make bench`)
FAST_DDS_LOG = re.compile(r'\[[A-Z_]+ (Error|Warning|Info)\]')  # `[RTPS_TRANSPORT_SHM Error] ...`


def fresh_commands(*commands, runs=RUNS):
    """The exit codes and outputs (lines) of `runs` fresh `ros2 <command>` processes of each
    command, all at once, in order."""
    batch = [subprocess.Popen(['ros2', *command], text=True, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE) for command in commands
             for _ in range(runs)]
    outputs = [p.communicate(timeout=COMMAND_TIMEOUT) for p in batch]
    return [(p.returncode, out.splitlines(), err) for p, (out, err) in zip(batch, outputs)]


def test_every_fresh_graph_command_sees_the_live_system_through_the_daemon(live_system):
    outputs = iter(fresh_commands(*[command for command, _ in GRAPH_COMMANDS]))
    for command, expected in GRAPH_COMMANDS:
        for run in range(RUNS):
            code, lines, errors = next(outputs)
            assert (code, lines) == (0, expected), (
                f'ros2 {" ".join(command)}, run {run + 1} of {RUNS}: {lines} {errors}')


def test_without_the_daemon_a_fresh_command_may_miss_but_never_invents(live_system):
    """One fresh process of each command, at once (RUNS of each: `make bench`, figure 7)."""
    outputs = fresh_commands(*[(*command, '--no-daemon') for command, _ in GRAPH_COMMANDS],
                             runs=1)
    for (command, expected), (code, lines, errors) in zip(GRAPH_COMMANDS, outputs):
        # Fast DDS logs to stdout by default (its StdoutConsumer): participants starting
        # at once can print a transport error line there, with the real ros2cli too.
        printed = [line for line in lines if not FAST_DDS_LOG.search(line)]
        # a miss leaves out what discovery did not show in time; it never invents anything
        invented = sorted(set(printed) - set(expected))
        assert not invented, (f'ros2 {" ".join(command)} --no-daemon printed what is not '
                              f'in the graph: {invented} (exit {code}) {errors}')


@pytest.fixture(scope='module')
def still_sim(ros2_daemon, module_processes, tmp_path_factory):
    """A realtime sim that cannot diverge (no gravity, no controller: the arm stays put),
    for the module's tests that read its states."""
    still = LoggedNodes(tmp_path_factory.mktemp('still'), '/still', module_processes)
    still.start('cyl_arm_sim', 'sim', '-p', 'scenario:=1khz', '-p', 'g:=0.0')
    wait_for_daemon_graph(
        lambda node: [] if node.count_publishers('/still/joint_states') else ['its states'],
        START_TIMEOUT, 'the still sim')
    return still


def test_echo_once_prints_exactly_one_joint_state_every_time(still_sim):
    """Each of RUNS fresh echoes at once prints one message (how often lost-message notices
    come first is figure 7 of `make bench`)."""
    for run, (code, lines, errors) in enumerate(
            fresh_commands(('topic', 'echo', '/still/joint_states', '--once'))):
        assert code == 0, f'run {run + 1}: exit {code}: {errors}'
        message, _ = only_message(''.join(line + '\n' for line in lines))
        assert message['name'] == ['theta1', 'q2', 'q3']
        assert len(message['position']) == len(message['velocity']) == 3
        assert len(message['effort']) == 3
        assert set(message['header']['stamp']) == {'sec', 'nanosec'}


def test_topic_info_shows_the_realtime_joint_states_qos(live_system):
    result = ros2('topic', 'info', f'{NS}/joint_states', '--verbose')
    blocks = result.stdout.split('\n\n')
    assert blocks[1] == 'Publisher count: 1', result
    assert '  Reliability: RELIABLE\n' in blocks[2] and '  Durability: VOLATILE\n' in blocks[2]
    assert blocks[3] == 'Subscription count: 1', result  # the smc, made volatile too
    assert 'Node name: smc\n' in blocks[4] and '  Durability: VOLATILE\n' in blocks[4]


# -- what a user does with them -------------------------------------------------------------------
HZ_REPORT = re.compile(r'average rate: ([0-9.]+)\n\tmin: ([0-9.]+)s max: ([0-9.]+)s '
                       r'std dev: [0-9.]+s window: (\d+)\n')


def test_hz_reports_the_realtime_rate(still_sim, processes, output_lines):
    hz = processes.start(['ros2', 'topic', 'hz', '/still/joint_states', '--window', '500'])
    output = output_lines(hz)

    def reports(lines):
        return [tuple(map(float, match.groups()))
                for match in HZ_REPORT.finditer(''.join(line + '\n' for line in lines))]
    # hz prints nothing while no message comes: the wait is on its lines, with a deadline
    arrived = output.wait_for(lambda lines: len(reports(lines)) >= 2, COMMAND_TIMEOUT)
    assert arrived, (f'no two rate reports from ros2 topic hz in {COMMAND_TIMEOUT:g} s; it '
                     f'printed {output.lines!r}, and of the still sim: {still_sim.describe()}')
    processes.stop(hz)
    # The rate is what hz's own subscription received over wall time (the sim's rate is
    # checked over simulated-time stamps in test_sim_node): the mean of the window's
    # intervals lies between its shortest and its longest, which hz prints to the
    # millisecond as ros2cli does (each stands for ± 0.5 ms: a rate of 1000.902 can come
    # with both printed as 0.001 s), and its rate to the thousandth.
    printed = reports(output.lines)[:2]
    for rate, shortest, longest, window in printed:
        assert 0 < window <= 500
        fastest = 1.0 / (shortest - PRINTED_HALF) if shortest > PRINTED_HALF else math.inf
        slowest = 1.0 / (longest + PRINTED_HALF)
        assert slowest <= rate + 0.0005 and rate - 0.0005 <= fastest, printed


def test_param_set_refused_keeps_the_old_value(live_system):
    result = ros2('param', 'set', f'{NS}/smc', 'c2', '0.0')
    assert result.returncode == 0  # as ros2cli: the failure is reported, not the exit code
    assert 'Setting parameter failed' in result.stderr, result
    assert 'c2' in result.stderr and '> 0' in result.stderr
    assert ros2('param', 'get', f'{NS}/smc', 'c2').stdout.strip() == 'Double value is: 1.0'


def test_param_describe_shows_the_gain_range_rclpy_enforces(live_system):
    # the description and a refused set at once (the set is refused whichever comes first)
    (_, described, _), (_, refused, refusal) = fresh_commands(
        ('param', 'describe', f'{NS}/smc', 'c1'),
        ('param', 'set', f'{NS}/smc', 'c1', '2000000.0'), runs=1)  # above the maximum
    described = ''.join(line + '\n' for line in described)
    assert described == (
        'Parameter name: c1\n'
        '  Type: double\n'
        '  Description: Joint 1 a, weight of e (>= 0)\n'
        '  Constraints:\n'
        '    Min value: 0.0\n'
        '    Max value: 1000000.0\n'), described
    assert 'Setting parameter failed' in refusal and 'c1' in refusal, (refused, refusal)
    assert ros2('param', 'get', f'{NS}/smc', 'c1').stdout == 'Double value is: 20.0\n'


def test_param_dump_loads_back_with_params_file(live_system, tmp_path, processes):
    result = ros2('param', 'set', f'{NS}/smc', 'lambda1', '42.5')
    assert result.stdout == 'Set parameter successful\n', result
    dump = ros2('param', 'dump', f'{NS}/smc')
    assert dump.returncode == 0, dump.stderr
    # The dump names the node /live/smc: load it into a fresh smc of that name elsewhere
    # on the graph by remapping only its namespace in the file.
    path = tmp_path / 'smc.yaml'
    path.write_text(dump.stdout.replace(f'{NS}/smc:', '/copy/smc:'))
    processes.start([executable('cyl_arm_smc', 'smc'), '--ros-args', '-r', '__ns:=/copy',
                     '--params-file', str(path)])
    wait_for_daemon_graph(
        lambda node: [] if '/copy/smc/get_parameters' in dict(
            node.get_service_names_and_types()) else ['/copy/smc/get_parameters'],
        START_TIMEOUT, 'the copied smc')
    (_, value, errors), (restored, _, _) = fresh_commands(
        ('param', 'get', '/copy/smc', 'lambda1'),
        ('param', 'set', f'{NS}/smc', 'lambda1', '50.0'), runs=1)
    assert value == ['Double value is: 42.5'], (value, errors)
    assert restored == 0


def test_service_call_resets_the_sim(live_system):
    result = ros2('service', 'call', f'{NS}/sim/reset', 'std_srvs/srv/Trigger')
    assert result.returncode == 0, result.stderr
    assert 'success=True' in result.stdout
    # volatile: only states published from now on
    echo = ros2('topic', 'echo', f'{NS}/joint_states', '--once')
    stamp = only_message(echo.stdout)[0]['header']['stamp']
    assert stamp['sec'] < 5  # it restarted from t = 0 (it had been running for longer)


def test_bag_of_an_optimizer_run_shows_in_info_and_plays_to_echo(
        ros2_daemon, tmp_path, processes):
    run = subprocess.run(
        [executable('cyl_arm_ga', 'optimizer'), '--ros-args', '-r', '__ns:=/bagrun',
         '-p', f'output_dir:={tmp_path / "run"}', '-p', 'scenario:=1khz_quick',
         '-p', 'population_size:=4', '-p', 'max_generations:=1'],
        capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    bag = tmp_path / 'run' / 'bag'
    echo = processes.start(['ros2', 'topic', 'echo', '/bagrun/w1/joint_states',
                            'sensor_msgs/msg/JointState', '--once'])
    info = ros2('bag', 'info', str(bag))  # while the echo starts
    assert info.returncode == 0, info.stderr
    assert re.search(r'Topic: /bagrun/w1/joint_states \| Type: sensor_msgs/msg/JointState '
                     r'\| Count: \d+ \| Serialization Format: cdr', info.stdout), info.stdout
    assert re.search(r'Topic: /bagrun/optimizer/best_fitness .*Count: 2 ', info.stdout)
    # the echo's subscription is in the graph before the first message plays
    wait_for_daemon_graph(
        lambda node: [] if node.count_subscribers('/bagrun/w1/joint_states') else ['echo'],
        COMMAND_TIMEOUT, 'the echo of the played topic')
    # looped: the player's publisher may match the echo only after a first pass (neither
    # side can see the other's half of the match); the echo takes the first it is sent
    play = processes.start(['ros2', 'bag', 'play', str(bag), '--topics',
                            '/bagrun/w1/joint_states', '--loop'], stdin=subprocess.DEVNULL)
    output, _ = echo.communicate(timeout=60)
    assert echo.returncode == 0, output
    message = yaml.safe_load(output.split('---\n')[0])
    assert message['name'] == ['theta1', 'q2', 'q3']
    assert play.poll() is None, 'the looping player ended by itself'
    os.killpg(play.pid, signal.SIGINT)
    assert play.wait(timeout=30) == 0
