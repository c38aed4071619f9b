"""Deployment conditions over ROS (SPEC 4.1, 6.4): the optimizer's path (WorkerPool: a spawned
sim + smc worker in lockstep, gains and plant set atomically, the stream recorded) runs the
one-period actuation delay and the actuator limits exactly as the twin does, on the nominal
plant and on a perturbed plant of a set, with and without a boundary layer; and an
EpisodeSpec with a torque limit and a reference other than SPEC 2's runs over ROS as on the
twin (the runner sends the smc its torque_limit and reference.* parameters)."""

import dataclasses
import math

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.episode import PAPER_REFERENCE
from cyl_arm_ga.episodes.twin import twin_episode
from cyl_arm_ga.workers.pool import WorkerPool
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.reference import Sine


pytestmark = pytest.mark.ros  # a worker pool of sim and smc processes


# A gain set with a boundary layer (a/b·Δ = 0.05, λ/b = 400, φ = 0.5): a smooth command.
SMOOTH = ControllerConfig(genes=(50.0, 1.0, 40.0, 1.0, 30.0, 1.0, 400.0, 300.0, 300.0),
                          boundary_layer=0.5)


@pytest.fixture(scope='module')
def pool():
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('deploy_test', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    workers = WorkerPool(node, executor, get_scenario('1khz_deploy'), ['/deploy_test_w1'],
                         spawn=True)
    try:
        workers.wait_ready()
        yield workers
    finally:
        workers.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


# A reference other than SPEC 2's sin(2π·t + π/2) on every joint: other amplitudes,
# frequencies, phases and offsets per joint (the smc's reference.* parameters).
OTHER_REFERENCE = (Sine(amplitude=0.5, frequency=0.5, phase=0.0, offset=0.2),
                   Sine(amplitude=0.3, frequency=1.5, phase=1.0, offset=0.05),
                   Sine(amplitude=0.2, frequency=0.25, phase=math.pi / 2, offset=-0.1))
TORQUE_LIMIT = (120.0, 2500.0, 1500.0)  # N·m, N, N: below what conventional_smc asks


def deploy_spec(config, plant=None, reference=PAPER_REFERENCE):
    return EpisodeSpec(get_scenario('1khz_deploy'), config, reference=reference, plant=plant)


def assert_same_metrics(episode, twin):
    assert (episode.diverged, episode.reason, episode.steps) == (twin.diverged, twin.reason,
                                                                 twin.steps)
    assert set(episode.metrics) == set(twin.metrics)
    for name, value in twin.metrics.items():
        assert episode.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-300), name


def test_the_lockstep_deploy_episodes_are_the_twins(pool):
    perturbed = plant_set(2, 4)[3]
    specs = [deploy_spec(load_preset('conventional_smc')), deploy_spec(SMOOTH),
             deploy_spec(SMOOTH, perturbed), deploy_spec(load_preset('conventional_smc'),
                                                         perturbed)]
    episodes = pool.evaluate(specs)
    for spec, episode in zip(specs, episodes):
        twin = twin_episode(spec)
        assert not episode.diverged and not twin.diverged
        assert episode.steps == twin.steps == 2000
        for name, value in twin.metrics.items():
            assert episode.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-300), name
    # the delay and the plant matter: without them the episodes differ
    nominal = twin_episode(EpisodeSpec(get_scenario('1khz'), load_preset('conventional_smc')))
    assert abs(episodes[0].metrics['chattering'] / nominal.metrics['chattering'] - 1) > 0.1
    assert episodes[3].metrics['ise'] != episodes[0].metrics['ise']
    assert episodes[1].metrics['chattering'] < 0.1 * episodes[0].metrics['chattering']


def test_saturated_table2_runs_into_the_actuator_limits_over_ros(pool):
    config = load_preset('table2')
    episode = pool.evaluate([deploy_spec(config)])[0]
    twin = twin_episode(deploy_spec(config))
    assert not episode.diverged
    assert episode.metrics['tau_peak_per_joint'] == [3000.0, 6000.0, 6000.0]
    assert episode.metrics['ise'] == pytest.approx(twin.metrics['ise'], rel=1e-9)


def test_a_torque_limit_and_another_reference_run_over_ros_as_on_the_twin(pool):
    """One gain set with a torque limit and a non-default reference: the same metrics over
    ROS (the spawned sim + smc in lockstep) as on the twin, to 1e-9; and both the limit and
    the reference change the episode, so that neither can be left out unnoticed."""
    config = dataclasses.replace(load_preset('conventional_smc'), torque_limit=TORQUE_LIMIT)
    spec = deploy_spec(config, reference=OTHER_REFERENCE)
    (episode,) = pool.evaluate([spec])
    twin = twin_episode(spec)
    assert not twin.diverged
    assert_same_metrics(episode, twin)
    # the controller's τ is clipped at the limit, which the actuator (limits above it)
    # passes on: the applied τ peaks at the torque limit
    assert twin.metrics['tau_peak_per_joint'] == list(TORQUE_LIMIT)
    # q_d is the other reference: e_0 = q_d(0) − q_0
    q_d0 = [joint.amplitude * math.sin(joint.phase) + joint.offset for joint in OTHER_REFERENCE]
    e_0 = twin.signals['error'][1][0]
    assert e_0.tolist() == pytest.approx([q - 0.01 for q in q_d0], rel=1e-12)
    unlimited = twin_episode(deploy_spec(load_preset('conventional_smc'),
                                         reference=OTHER_REFERENCE))
    assert all(peak > limit for peak, limit in zip(unlimited.metrics['tau_peak_per_joint'],
                                                   TORQUE_LIMIT))
    assert abs(unlimited.metrics['ise'] / twin.metrics['ise'] - 1.0) > 1e-6
    paper = twin_episode(deploy_spec(config))
    assert abs(paper.metrics['ise'] / twin.metrics['ise'] - 1.0) > 0.1
