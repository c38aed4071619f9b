"""Tune SMC gains for deployment from Python, with a small budget, and write them out.

`objective:=pareto` of the optimizer node without the node: NSGA-II over the ten genes
(c1 … c6, λ1 … λ3 and the boundary layer φ), minimising the mean ISE and the mean chattering
over a tuning plant set under deployment conditions (one-period actuation delay, actuator
limits; scenario 1khz_deploy). The chosen point is the lowest mean ISE whose mean chattering
is at most the Fuzzy-SMC preset's on the same plants. The node's defaults are 40 × 100
generations on 8 plants; this budget takes seconds and gives a rougher front.

    python examples/tune_for_deployment.py                 # prints, writes nothing
    python examples/tune_for_deployment.py gains.yaml      # ... and writes the gains file
    ros2 run cyl_arm_smc smc --ros-args --params-file gains.yaml

It prints the front, the chosen point and the presets on the same plants.
"""

import sys
import tempfile

from cyl_arm_ga import tune
from cyl_arm_ga import TuningSettings
from cyl_arm_smc.presets import write_parameter_file


def progress(row):
    print(f'generation {row["generation"]:2d}: {row["evaluations"]:4d} gain sets, front of '
          f'{row["front_size"]}, {row["feasible"]} bounded on every plant')


def main(gains_file=None):
    with tempfile.TemporaryDirectory() as run_directory:   # the run's files, then gone
        settings = TuningSettings(objective='pareto', plants=3, population_size=12,
                                  max_generations=6, seed=0, verify='none',
                                  output_dir=run_directory)
        result = tune(settings, progress=progress)
    print(result.message)
    print(f'front ({len(result.front)} points), mean ISE and mean chattering over '
          f'{settings.plants} plants of seed {settings.plant_seed}:')
    for k, point in enumerate(result.front):
        print(f'  {point["mean_ise"]:10.4g} {point["mean_chattering"]:12.4g}'
              f'{"   <- chosen" if k == result.chosen else ""}')
    for name, values in result.record['presets'].items():
        print(f'  {name:18} mean ISE {values["mean_ise"]:.4g}, mean chattering '
              f'{values["mean_chattering"]:.4g}')
    config = result.chosen_config
    if config is None:
        return 1
    print('chosen gains: ' + ', '.join(f'{g:.4g}' for g in config.genes)
          + f'; boundary layer {config.boundary_layer:.4g}')
    if gains_file:
        write_parameter_file(gains_file, config, comment=result.message)
        print(f'wrote {gains_file}')
    return 0


if __name__ == '__main__':
    sys.exit(main(*sys.argv[1:]))
