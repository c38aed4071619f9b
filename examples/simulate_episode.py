"""Simulate one episode on the twin and print its metrics.

The twin is the project's compiled simulation of the closed loop: the plant
M(q) q̈ + C(q, q̇) q̇ + F(q̇) + G(q) = τ − f_ext integrated with RK4 and the controller run
every control period, exactly as the `sim` and `smc` nodes run it over ROS (the optimizer
checks the two agree to 1e-9). No ROS is involved here.

    python examples/simulate_episode.py                      # conventional SMC in 1khz
    python examples/simulate_episode.py table2 paper_disturbed

It prints the metrics of SPEC 3 (summed over the joints, then per joint), or where and why
the episode diverged.
"""

import sys

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.twin import twin_episode
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.presets import load_preset


def main(preset='conventional_smc', scenario_name='1khz'):
    scenario = get_scenario(scenario_name)     # Δ, T, disturbance, plant (config/scenarios.yaml)
    controller = load_preset(preset)           # law and gains (cyl_arm_smc/config/<preset>.yaml)
    episode = twin_episode(EpisodeSpec(scenario, controller))
    print(f'{preset} in {scenario.name} (Δ = {scenario.dt:g} s, T = {scenario.duration:g} s, '
          f'{scenario.steps} control periods)')
    if episode.diverged:
        print(f'diverged: {episode.reason} at t = {episode.diverged_at:g} s (the metrics are '
              'those of the samples before it)')
    m = episode.metrics
    for name in ('ise', 'iae', 'itae', 'e_max', 'chattering', 'tau_peak'):
        per_joint = ' / '.join(f'{v:.4g}' for v in m[f'{name}_per_joint'])
        print(f'  {name:10} {m[name]:12.6g}   per joint {per_joint}')


if __name__ == '__main__':
    main(*sys.argv[1:])
