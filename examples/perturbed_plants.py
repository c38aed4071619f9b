"""Evaluate a preset on a set of perturbed plants, as the deployment study does.

Plant j of a plant set scales m2, m3 and I1 of the scenario's plant by factors in
U(0.8, 1.2) and adds viscous friction; the controller keeps its nominal model, so every
perturbation is a model error it must reject. Seed 2 is the acceptance set, which tuning
never sees (plant 0 is the nominal plant itself).

    python examples/perturbed_plants.py                         # fuzzy_smc, 10 plants
    python examples/perturbed_plants.py conventional_smc 1khz_deploy_disturbed 30

It prints one line per plant (its masses, friction, ISE, chattering, e_max) and the means
over the plants that stayed bounded.
"""

import sys

import numpy as np

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.tuning.deployment import ACCEPTANCE_SEED
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import load_preset


def main(preset='fuzzy_smc', scenario_name='1khz_deploy', count='10'):
    scenario = get_scenario(scenario_name)   # 1khz_deploy: one-period delay, actuator limits
    controller = load_preset(preset)
    plants = plant_set(ACCEPTANCE_SEED, int(count), base=scenario.plant_params())
    twin = Twin.of(EpisodeSpec(scenario, controller), plants=plants)
    print(f'{preset} in {scenario.name} on {len(plants)} plants of seed {ACCEPTANCE_SEED}')
    print(' plant      m2      m3      I1   friction (Fv1, Fv2, Fv3)        ISE  chattering'
          '     e_max')
    bounded = []
    for j, plant in enumerate(plants):
        episode = twin.episode(controller.genes, plant=j)
        friction = ', '.join(f'{v:5.2f}' for v in plant.friction)
        if episode.diverged:
            print(f'{j:6d}  diverged: {episode.reason} at t = {episode.diverged_at:g} s')
            continue
        m = episode.metrics
        bounded.append((m['ise'], m['chattering'], m['e_max']))
        print(f'{j:6d}  {plant.m2:6.2f}  {plant.m3:6.2f}  {plant.I1:6.3f}   ({friction})'
              f'  {m["ise"]:9.4g}  {m["chattering"]:10.4g}  {m["e_max"]:8.3g}')
    ise, chattering, e_max = np.mean(bounded, axis=0)
    print(f'mean over the {len(bounded)} bounded plants: ISE {ise:.4g}, chattering '
          f'{chattering:.4g}, e_max {e_max:.3g} ({len(plants) - len(bounded)} diverged)')


if __name__ == '__main__':
    main(*sys.argv[1:])
