"""The compiled kernels against the reference metrics of test/data/twin_reference.json
(written by bench/twin_reference_metrics.py at the commit it names): every preset on every
scenario and model, and the pareto objective's plant-set path, to 1e-12 relative."""

import json
import os

import numpy as np
import pytest

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import load_scenarios
from cyl_arm_smc.presets import load_preset


REFERENCE = os.path.join(os.path.dirname(__file__), 'data', 'twin_reference.json')
RELATIVE = 1e-12
with open(REFERENCE) as _stream:
    DOCUMENT = json.load(_stream)
SCENARIOS = load_scenarios()


def close(actual, expected):
    return np.allclose(actual, expected, rtol=RELATIVE, atol=0.0)


@pytest.mark.parametrize('row', DOCUMENT['rows'],
                         ids=lambda r: f"{r['scenario']}-{r['model']}-{r['preset']}")
def test_episode_metrics_agree_with_the_reference(row):
    config = load_preset(row['preset'])
    twin = Twin(SCENARIOS[row['scenario']].with_model(row['model']), law=config.law,
                boundary_layer=config.boundary_layer, phi_s=config.phi_s, phi_r=config.phi_r)
    episode = twin.episode(config.genes)
    assert (episode.steps, episode.reason) == (row['steps'], row['reason'])
    fitness = float(twin.fitness(np.array(config.genes)[None])[0])
    assert close(fitness, row['fitness']), (fitness, row['fitness'])
    for name, expected in row['metrics'].items():
        assert close(episode.metrics[name], expected), (name, episode.metrics[name], expected)


@pytest.mark.parametrize('row', DOCUMENT['plant_set_rows'], ids=lambda r: r['scenario'])
def test_plant_set_objectives_agree_with_the_reference(row):
    scenario = SCENARIOS[row['scenario']]
    twin = Twin(scenario, plants=plant_set(seed=0, count=4, base=scenario.plant_params()))
    genes = np.array([load_preset(preset).genes for preset in row['presets']])
    result = twin.plant_set_objectives(genes, boundary_layers=row['boundary_layers'])
    assert result.status.tolist() == row['status']
    assert close(result.ise, row['ise']), (result.ise, row['ise'])
    assert close(result.chattering, row['chattering'])
