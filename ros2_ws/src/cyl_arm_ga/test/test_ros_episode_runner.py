"""The optimizer's RosEpisodeRunner on real `sim` and `smc` processes over DDS on localhost:
the episodes it records are the twin's (metrics to 1e-9, trajectories bit for bit), with a
controller started after the sim, and on the printed model up to its singularity (SPEC 1.2,
6.4). (The nodes' own loop against the core, held step by step, is tested in
cyl_arm_smc/test/test_smc_node.py.)"""

import dataclasses
import json
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
import numpy as np
import pytest
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.workers.episode_runner import RosEpisodeRunner
from cyl_arm_ga.workers.processes import executable
from cyl_arm_interface.parameters import config_path
from cyl_arm_interface.topics import EPISODE_KEY
from cyl_arm_interface.topics import STATUS_KEY
from cyl_arm_interface.topics import STEP_KEY
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.simulator import READY
from cyl_arm_sim.simulator import SimConfig
from cyl_arm_sim.simulator import Simulator
from cyl_arm_smc.presets import load_preset


START_TIMEOUT = 60.0  # the first start after a build compiles the numba kernels
REPLY_TIMEOUT = 20.0
STATE_QOS = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
STATUS_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
CONVENTIONAL = load_preset('conventional_smc')


def sim_command(namespace, *parameters):
    args = [executable('cyl_arm_sim', 'sim'), '--ros-args', '-r', f'__ns:={namespace}']
    for parameter in parameters:
        args += ['-p', parameter]
    return args


def smc_command(namespace, preset, *extra):
    return [executable('cyl_arm_smc', 'smc'), '--ros-args', '-r', f'__ns:={namespace}',
            '--params-file', config_path(f'{preset}.yaml', package='cyl_arm_smc'), *extra]


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def short(name, duration):
    return dataclasses.replace(get_scenario(name), duration=duration)


def status_of(statuses):
    """The `status` value of the last sim/status message ('' before the first)."""
    values = {kv.key: kv.value for kv in statuses[-1].values} if statuses else {}
    return values.get(STATUS_KEY, '')


def assert_bitwise_equal(actual, expected):
    np.testing.assert_array_equal(actual, expected)
    assert np.array_equal(np.asarray(actual, float).view(np.int64),
                          np.asarray(expected, float).view(np.int64))


def final_state_of(twin_episode, scenario):
    """x_K: the core Simulator driven by the twin's commands τ_0 … τ_{K−1}."""
    sim = Simulator(SimConfig(plant=scenario.plant_params(), period_ns=scenario.period_ns,
                              substeps=scenario.substeps, steps=scenario.steps,
                              initial_state=scenario.initial_state,
                              disturbances=scenario.disturbance_array()))
    for tau in twin_episode.tau:
        sim.step(tau)
    return sim


def test_the_sim_then_a_late_smc_then_the_ros_episode_runner(
        processes, ros_context, wait_until):
    """On a worker of the `paper` scenario (Δ = 1e-4 s), 0.02 s long (K = 200): a controller
    started after the sim gets its initial state and runs the episode by itself (its last,
    latched state is the core's); then the optimizer's path (gains set atomically, reset, raw
    joint_states recorded: RosEpisodeRunner) gives the twin's metrics for conventional_smc
    and fuzzy_smc."""
    namespace = '/smc_test_worker'
    scenario = short('paper', 0.02)
    sim = processes.start(sim_command(namespace, 'scenario:=paper', 'mode:=lockstep',
                                      'duration:=0.02'), stdin=subprocess.DEVNULL)
    node = rclpy.create_node('evaluator', namespace=namespace, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    statuses, latest = [], []
    node.create_subscription(DiagnosticStatus, 'sim/status', statuses.append, STATUS_QOS)

    def spin_until(condition, timeout):
        def spun():
            executor.spin_once(timeout_sec=0.05)
            return condition()
        return wait_until(spun, timeout, interval=0.0)
    runner = None
    try:
        assert spin_until(lambda: status_of(statuses) == 'running', START_TIMEOUT), 'no sim'
        smc = processes.start(smc_command(namespace, 'conventional_smc'),
                              stdin=subprocess.DEVNULL)
        assert spin_until(lambda: status_of(statuses) == 'done', START_TIMEOUT), \
            f'the late controller did not run the episode (sim: {statuses[-1].values})'
        assert sim.poll() is None and smc.poll() is None
        # the last state (transient local: a late subscriber gets it) is the core's x_K for
        # the twin's commands
        node.create_subscription(JointState, 'joint_states', latest.append, STATE_QOS)
        K = scenario.steps
        assert spin_until(lambda: any(stamp_ns(m) == K * scenario.period_ns for m in latest),
                          REPLY_TIMEOUT), 'no final state'
        final = [m for m in latest if stamp_ns(m) == K * scenario.period_ns][-1]
        twin = Twin(scenario).episode(CONVENTIONAL.genes)
        core = final_state_of(twin, scenario)
        assert core.stamp_ns == stamp_ns(final)
        assert_bitwise_equal([*final.position, *final.velocity], core.x)
        assert_bitwise_equal(final.effort, twin.tau[K - 1])

        runner = RosEpisodeRunner(node, namespace, scenario)
        assert spin_until(runner.services_ready, START_TIMEOUT)
        for preset in ('conventional_smc', 'fuzzy_smc'):
            config = load_preset(preset)
            episode = runner.run(config, executor)
            twin = Twin(scenario, law=config.law, phi_s=config.phi_s,
                        phi_r=config.phi_r).episode(config.genes)
            assert not episode.diverged and not twin.diverged
            assert episode.steps == twin.steps == 200
            for name, value in twin.metrics.items():
                assert episode.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-300), \
                    (preset, name)
    finally:
        if runner is not None:
            runner.close()
        executor.shutdown()
        node.destroy_node()


def test_on_the_paper_model_the_ros_episode_meets_the_singularity_where_the_twin_does(
        processes, ros_context, wait_until):
    """sim `model:=paper`, smc `nominal.model:=paper` (the printed model on both sides, SPEC
    1.2), conventional_smc at 1 kHz: the episode ends as diverged, singular_inertia, at the
    twin's time, its states and efforts up to there the twin's bit for bit."""
    namespace = '/smc_test_paper_model'
    scenario = short('1khz', 0.4).with_model('paper')
    twin = Twin(scenario).episode(CONVENTIONAL.genes)
    assert twin.diverged and twin.reason == 'singular_inertia' and 0 < twin.steps < 400
    started = [processes.start(command, stdin=subprocess.DEVNULL) for command in (
        sim_command(namespace, 'scenario:=1khz', 'mode:=lockstep', 'duration:=0.4',
                    'autostart:=false', 'model:=paper'),
        smc_command(namespace, 'conventional_smc', '-p', 'nominal.model:=paper'))]
    node = rclpy.create_node('evaluator', namespace=namespace, context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    runner = RosEpisodeRunner(node, namespace, scenario)
    try:
        def spun():
            assert all(p.poll() is None for p in started), 'the sim or smc exited'
            executor.spin_once(timeout_sec=0.05)
            return runner.services_ready()
        assert wait_until(spun, START_TIMEOUT, interval=0.0), 'no sim/reset or smc parameters'
        episode = runner.run(CONVENTIONAL, executor)
    finally:
        runner.close()
        executor.shutdown()
        node.destroy_node()
    assert episode.diverged and episode.reason == 'singular_inertia'
    # steps: the states before the one the failing period started from, which came last
    assert episode.diverged_at == twin.diverged_at and episode.steps == twin.steps
    assert_bitwise_equal(episode.q, twin.q)
    assert_bitwise_equal(episode.tau, twin.tau)




def test_calls_left_unanswered_are_sent_again_and_their_answers_move_the_episode_on(
        ros_context, wait_until):
    """A worker whose smc takes the episode's parameter call and never answers it (as one
    CI run saw), and whose sim drops the first reset: the runner sends each call again, and
    the answers to the repeats move it on to the running episode. Servers of this test's
    own, taken from by hand, stand in for the sim and the smc."""
    namespace = '/forgetful_worker'
    node = rclpy.create_node('evaluator', namespace=namespace, context=ros_context)
    servers = rclpy.create_node('servers', namespace=namespace, context=ros_context,
                                start_parameter_services=False)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)  # `servers` is never spun: its requests are taken below
    status = servers.create_publisher(DiagnosticStatus, 'sim/status', STATUS_QOS)
    services = {
        'sim': servers.create_service(SetParametersAtomically, 'sim/set_parameters_atomically',
                                      lambda *_: None),
        'smc': servers.create_service(SetParametersAtomically, 'smc/set_parameters_atomically',
                                      lambda *_: None),
        'reset': servers.create_service(Trigger, 'sim/reset', lambda *_: None)}
    calls = {name: [] for name in services}

    def serve():
        for name, service in services.items():
            with service.handle:
                request, header = service.handle.service_take_request(service.srv_type.Request)
            if request is None:
                continue
            calls[name].append(request)
            if name != 'sim' and len(calls[name]) == 1:
                continue  # the first call to the smc and the first reset are never answered
            response = service.srv_type.Response()
            if name == 'reset':
                response.success = True
                status.publish(DiagnosticStatus(values=[
                    KeyValue(key=EPISODE_KEY, value='1'), KeyValue(key=STEP_KEY, value='0'),
                    KeyValue(key=STATUS_KEY, value=READY)]))
            else:
                response.result.successful = True
            service.send_response(response, header)

    def spin_until(condition, timeout):
        def spun():
            executor.spin_once(timeout_sec=0.05)
            serve()
            runner.poll()
            return condition()
        return wait_until(spun, timeout, interval=0.0)
    runner = RosEpisodeRunner(node, namespace, short('1khz', 0.01), stall_timeout=20.0)
    try:
        assert wait_until(runner.services_ready, START_TIMEOUT), \
            'the runner did not discover the sim\'s and the smc\'s services'
        runner.start(CONVENTIONAL)
        assert spin_until(lambda: runner.phase == 'running', REPLY_TIMEOUT), \
            f'the runner did not get to the running episode: {runner.phase!r}, calls taken: ' \
            f'{ {name: len(taken) for name, taken in calls.items()} }'
        assert [len(calls[name]) for name in ('sim', 'smc', 'reset')] == [1, 2, 2]
        assert runner.resent_calls == 2
        assert calls['smc'][1].parameters == calls['smc'][0].parameters
    finally:
        runner.close()
        executor.shutdown()
        servers.destroy_node()
        node.destroy_node()


def test_a_composed_worker_runs_the_twin_s_episodes_and_ends_on_sigint(
        processes, ros_context, wait_until):
    """`pair` (both nodes in one process, as `compose_workers:=true` spawns them): the graph
    has its `sim` and `smc` with their parameter services, the ROS episodes of
    conventional_smc and fuzzy_smc give the twin's metrics and trajectory bit for bit
    (`1khz_quick`, 250 steps), and SIGINT ends the process with status 0."""
    namespace = '/test_pair'
    scenario = get_scenario('1khz_quick')
    pair = processes.start(
        [executable('cyl_arm_ga', 'pair'), '--ros-args', '-r', f'__ns:={namespace}',
         '--params-file', config_path('conventional_smc.yaml', package='cyl_arm_smc'),
         '-p', 'scenario:=1khz_quick', '-p', 'mode:=lockstep', '-p', 'autostart:=false',
         '-p', 'publish_diagnostics:=false'], stdin=subprocess.DEVNULL)
    node = rclpy.create_node('pair_evaluator', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    runner = RosEpisodeRunner(node, namespace, scenario)

    both_nodes = {('sim', namespace), ('smc', namespace)}

    def spun():
        executor.spin_once(timeout_sec=0.05)
        assert pair.poll() is None, f'pair exited: {pair.stdout.read()}'
        # the graph's node names arrive apart from the services' endpoints: wait for both
        return (runner.services_ready()
                and both_nodes <= set(node.get_node_names_and_namespaces()))
    try:
        assert wait_until(spun, START_TIMEOUT, interval=0.0), (
            f'the pair did not come up: services ready {runner.services_ready()}, nodes in '
            f'the graph {sorted(node.get_node_names_and_namespaces())}')
        for preset in ('conventional_smc', 'fuzzy_smc'):
            config = load_preset(preset)
            episode = runner.run(config, executor)
            twin = Twin(scenario, law=config.law, phi_s=config.phi_s,
                        phi_r=config.phi_r).episode(config.genes)
            assert episode.steps == twin.steps == scenario.steps
            # the positions of every state (from sim/episode_states) are the twin's
            assert_bitwise_equal(episode.q, twin.q)
            for name, value in twin.metrics.items():
                assert episode.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-300), \
                    (preset, name)
    finally:
        runner.close()
        executor.shutdown()
        node.destroy_node()
    assert processes.stop(pair) == 0, pair.stdout.read()


# In a process of its own, so that no earlier test has loaded the kernels already.
FIRST_RESULT_COMPILES = '''
import json
import numpy as np
from std_msgs.msg import Float64MultiArray
from cyl_arm_ga.episodes import metrics
from cyl_arm_ga.episodes.episode import episode_from_states, EpisodeSpec
from cyl_arm_ga.workers.episode_runner import decode_states, load_analysis
from cyl_arm_interface.topics import EPISODE_STATE_COLUMNS
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc import reference
from cyl_arm_smc.presets import load_preset
kernels = (metrics.sum_of_squares, metrics.per_joint_sums, reference.reference_samples)
def loaded():
    return [len(kernel.signatures) for kernel in kernels]
spec = EpisodeSpec(get_scenario('1khz_quick'), load_preset('conventional_smc'))
before = loaded()
load_analysis(spec)
warm = loaded()
rows = np.random.default_rng(0).normal(size=(spec.scenario.steps + 1, len(EPISODE_STATE_COLUMNS)))
rows[:, 0] = np.arange(spec.scenario.steps + 1) * spec.scenario.period_ns
stamps, positions, efforts, _ = decode_states(Float64MultiArray(data=rows.ravel().tolist()))
episode_from_states(spec, stamps, positions, efforts)
print(json.dumps([before, warm, loaded()]))
'''


@pytest.mark.slow  # a fresh interpreter loads every kernel
def test_the_analysis_of_a_first_episode_compiles_nothing_the_pool_did_not_load_before():
    """The pool loads the analysis kernels while its workers start (load_analysis); were a
    first result to compile more, every worker would wait for it (about a second)."""
    run = subprocess.run([sys.executable, '-c', FIRST_RESULT_COMPILES], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    before, warm, after = json.loads(run.stdout)
    assert before == [0, 0, 0], f'kernels loaded before load_analysis: {before}'
    assert min(warm) >= 1, f'load_analysis left a kernel unloaded: {warm}'
    assert after == warm, f'the first real episode compiled more: {warm} -> {after}'
