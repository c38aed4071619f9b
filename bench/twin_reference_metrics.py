"""Write the twin's metrics of every preset on every scenario and model to a JSON file: the
reference that cyl_arm_ga/test/test_twin_reference.py holds the compiled kernels to (1e-12
relative). Run it only from a commit whose kernels are the reference; it records the commit.

    python bench/twin_reference_metrics.py ros2_ws/src/cyl_arm_ga/test/data/twin_reference.json
"""

import json
import subprocess
import sys

import numpy as np

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_model.dynamics import MODELS
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import load_scenarios
from cyl_arm_smc.presets import load_preset
from cyl_arm_smc.presets import PRESETS


def twin_for(scenario, config):
    return Twin(scenario, law=config.law, boundary_layer=config.boundary_layer,
                phi_s=config.phi_s, phi_r=config.phi_r)


def reference_rows():
    rows = []
    for name, base in sorted(load_scenarios().items()):
        for model in MODELS:
            scenario = base.with_model(model)
            for preset in PRESETS:
                config = load_preset(preset)
                twin = twin_for(scenario, config)
                episode = twin.episode(config.genes)
                fitness = float(twin.fitness(np.array(config.genes)[None])[0])
                rows.append({'scenario': name, 'model': model, 'preset': preset,
                             'fitness': fitness, 'steps': episode.steps,
                             'reason': episode.reason,
                             'metrics': episode.metrics})
    return rows


def plant_set_rows():
    """The pareto objective's path: (individual, plant) pairs with per-individual φ."""
    rows = []
    for name in ('1khz_deploy', '1khz_deploy_disturbed'):
        scenario = load_scenarios()[name]
        twin = Twin(scenario, plants=plant_set(seed=0, count=4, base=scenario.plant_params()))
        genes = np.array([load_preset(preset).genes for preset in PRESETS[:2]])
        result = twin.plant_set_objectives(genes, boundary_layers=[0.0, 0.05])
        rows.append({'scenario': name, 'plant_set': 'plant_set(seed=0, count=4)',
                     'presets': list(PRESETS[:2]), 'boundary_layers': [0.0, 0.05],
                     'ise': result.ise.tolist(), 'chattering': result.chattering.tolist(),
                     'status': result.status.tolist()})
    return rows


def main(path):
    commit = subprocess.run(['git', 'rev-parse', 'HEAD'], capture_output=True, text=True,
                            check=True).stdout.strip()
    document = {'provenance': f'bench/twin_reference_metrics.py at commit {commit}',
                'rows': reference_rows(), 'plant_set_rows': plant_set_rows()}
    with open(path, 'w') as stream:
        json.dump(document, stream, indent=1)
        stream.write('\n')


if __name__ == '__main__':
    main(sys.argv[1])
