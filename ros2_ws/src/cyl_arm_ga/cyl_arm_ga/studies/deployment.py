"""The deployment study of `compare` (SPEC 4.1, 5.1), ROS-free: a chosen gain set against the
presets on the acceptance plants, nominal and disturbed, on the twin.

Every controller meets the same plants (plants 0 … N−1 of the set with seed 2, which tuning
never sees); per plant the study keeps ISE, chattering, e_max (from the scenario's error
window: the disturbance onset when disturbed) and τ_peak of the applied τ, and whether the
episode diverged. The front of the tuning run and the realtime check are attached as given.
Results are plain dicts (JSON-able) that report_deployment and figures draw.
"""

import csv
import json
import os

from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.presets import load_preset


DEPLOY_SCENARIOS = ('1khz_deploy', '1khz_deploy_disturbed')
DEPLOY_METRICS = ('ise', 'chattering', 'e_max', 'tau_peak')
ACCEPTANCE_SEED = 2
ACCEPTANCE_PLANTS = 30
CHOSEN = 'GA-SMC (deployment)'
# The presets under the names the comparison gives them (cyl_arm_ga.studies.comparison).
PRESET_LABELS = (('Conventional SMC', 'conventional_smc'), ('Fuzzy-SMC', 'fuzzy_smc'),
                 ('Table 2', 'table2'))
BASELINES = ('Conventional SMC', 'Fuzzy-SMC')  # what the chosen point must dominate


def plant_metrics(scenario, config, plants):
    """{metric: [per plant]} and 'diverged' of one controller on each plant (None where it
    diverged)."""
    twin = Twin(scenario, law=config.law, boundary_layer=config.boundary_layer,
                phi_s=config.phi_s, phi_r=config.phi_r, plants=plants)
    values = {m: [] for m in DEPLOY_METRICS}
    diverged = []
    for j in range(len(plants)):
        episode = twin.episode(config.genes, plant=j)
        diverged.append(bool(episode.diverged))
        for m in DEPLOY_METRICS:
            values[m].append(None if episode.diverged else episode.metrics[m])
    return {**values, 'diverged': diverged}


def deployment_study(chosen, source, front=None, realtime=None, seed=ACCEPTANCE_SEED,
                     count=ACCEPTANCE_PLANTS, scenarios=DEPLOY_SCENARIOS):
    """`chosen` (ControllerConfig, from `source`) and the presets on `count` plants of `seed`
    in each scenario. Returns {'scenarios': {name: {'controllers': {controller: {metric:
    [...], 'diverged': [...]}}}}, 'chosen': ..., 'front': front, 'realtime': realtime, ...}."""
    controllers = [(CHOSEN, chosen)] + [(label, load_preset(preset))
                                         for label, preset in PRESET_LABELS]
    study = {'seed': seed, 'n': count, 'metrics': list(DEPLOY_METRICS), 'scenarios': {},
             'chosen': {'source': source, 'law': chosen.law,
                        'boundary_layer': chosen.boundary_layer,
                        'gains': dict(zip(GENE_NAMES, chosen.genes))},
             'front': front, 'realtime': realtime}
    for name in scenarios:
        scenario = get_scenario(name)
        plants = plant_set(seed, count, base=scenario.plant_params())
        study['scenarios'][name] = {'controllers': {
            label: plant_metrics(scenario, config, plants) for label, config in controllers}}
    return study


def mean_of(values):
    """Mean over the plants that did not diverge (None if all did)."""
    bounded = [v for v in values if v is not None]
    return sum(bounded) / len(bounded) if bounded else None


def dominance(study, disturbed='1khz_deploy_disturbed', nominal='1khz_deploy'):
    """Per preset: does the chosen point have a lower mean ISE and mean chattering (nominal),
    a lower mean e_max after the onset (disturbed) and no divergence on any plant?"""
    rows = {}
    chosen = {s: study['scenarios'][s]['controllers'][CHOSEN] for s in (nominal, disturbed)}
    for preset in BASELINES:
        other = {s: study['scenarios'][s]['controllers'][preset] for s in (nominal, disturbed)}
        checks = {
            'ise': (mean_of(chosen[nominal]['ise']), mean_of(other[nominal]['ise'])),
            'chattering': (mean_of(chosen[nominal]['chattering']),
                           mean_of(other[nominal]['chattering'])),
            'e_max': (mean_of(chosen[disturbed]['e_max']), mean_of(other[disturbed]['e_max'])),
        }
        lower = all(a is not None and b is not None and a < b for a, b in checks.values())
        bounded = not any(any(chosen[s]['diverged']) for s in chosen)
        rows[preset] = {'checks': checks, 'dominates': bool(lower and bounded)}
    return rows


def front_from_run(directory):
    """The front of a pareto optimizer run directory (front.csv, result.json), as the study
    carries it: objectives, the chosen index, the presets on the tuning plants, the limit."""
    with open(os.path.join(directory, 'front.csv')) as stream:
        rows = list(csv.DictReader(stream))
    with open(os.path.join(directory, 'result.json')) as stream:
        result = json.load(stream)
    chosen = next((i for i, r in enumerate(rows) if r.get('chosen') == '1'), None)
    return {'f': [[float(r['mean_ise']), float(r['mean_chattering'])] for r in rows],
            'chosen': chosen, 'presets': result.get('presets', {}),
            'chattering_limit': result.get('chattering_limit'),
            'plants': result.get('plants'), 'plant_seed': result.get('plant_seed'),
            'directory': os.path.normpath(directory), 'command': result.get('command')}
