"""Deployment conditions over ROS (SPEC 4.1, 6.4): the optimizer's path (WorkerPool: a spawned
sim + smc worker in lockstep, gains and plant set atomically, the stream recorded) runs the
one-period actuation delay and the actuator limits exactly as the twin does, on the nominal
plant and on a perturbed plant of a set, with and without a boundary layer."""

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor

from cyl_arm_ga.ros_evaluation import WorkerPool
from cyl_arm_ga.twin import Twin
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.presets import load_preset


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


def twin_episode(scenario, config, plant=None):
    twin = Twin(scenario, law=config.law, boundary_layer=config.boundary_layer,
                phi_s=config.phi_s, phi_r=config.phi_r)
    return twin.episode(config.genes, plant=plant)


def test_the_lockstep_deploy_episodes_are_the_twins(pool):
    scenario = get_scenario('1khz_deploy')
    perturbed = plant_set(2, 4)[3]
    cases = [(load_preset('conventional_smc'), None), (SMOOTH, None), (SMOOTH, perturbed),
             (load_preset('conventional_smc'), perturbed)]
    episodes = pool.evaluate([c for c, _ in cases], plants=[p for _, p in cases])
    for (config, plant), episode in zip(cases, episodes):
        twin = twin_episode(scenario, config, plant)
        assert not episode.diverged and not twin.diverged
        assert episode.steps == twin.steps == 2000
        for name, value in twin.metrics.items():
            assert episode.metrics[name] == pytest.approx(value, rel=1e-9, abs=1e-300), name
    # the delay and the plant matter: without them the episodes differ
    nominal = twin_episode(get_scenario('1khz'), load_preset('conventional_smc'))
    assert abs(episodes[0].metrics['chattering'] / nominal.metrics['chattering'] - 1) > 0.1
    assert episodes[3].metrics['ise'] != episodes[0].metrics['ise']
    assert episodes[1].metrics['chattering'] < 0.1 * episodes[0].metrics['chattering']


def test_saturated_table2_runs_into_the_actuator_limits_over_ros(pool):
    config = load_preset('table2')
    episode = pool.evaluate([config])[0]
    twin = twin_episode(get_scenario('1khz_deploy'), config)
    assert not episode.diverged
    assert episode.metrics['tau_peak_per_joint'] == [3000.0, 6000.0, 6000.0]
    assert episode.metrics['ise'] == pytest.approx(twin.metrics['ise'], rel=1e-9)
