"""What an optimizer run (objective ise) says at its end: its best gains next to the paper's,
where its seconds went, what the verification over ROS found, and, for gains tuned without
the deployment conditions of SPEC 4.1, where they may run."""

import math
import os

from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import GENE_NAMES


def tuned_for_deployment(scenario):
    """Whether gains tuned in `scenario` met the delay and limits of a real loop (SPEC 4.1)."""
    return (getattr(scenario, 'actuation_delay', 0) >= 1
            and all(math.isfinite(v) for v in getattr(scenario, 'actuator_limit', [math.inf])))


def deployment_warning(scenario):
    """Lines that say where gains tuned without delay and limits may run, and how to tune
    gains that a real loop can run; empty for a deployment scenario."""
    if tuned_for_deployment(scenario):
        return []
    return [f'Tuned without actuation delay or actuator limits (scenario {scenario.name}): '
            f'run these gains only in the',
            f'lockstep loop (ros2 run cyl_arm_sim sim --ros-args -p scenario:={scenario.name} '
            f'-p mode:=lockstep);',
            'in a realtime loop they may diverge. Gains for a real loop (SPEC 5.1):',
            'ros2 run cyl_arm_ga optimizer --ros-args -p objective:=pareto   (or: make run)']


def summary(result, directory):
    """What `make run` ends with: the best gains next to the paper's, and where to look."""
    table2 = result['table2']
    lines = ['', f'Best gains ({result["scenario"]}, seed {result["seed"]}) next to the '
             "paper's Table 2:", f'  {"gene":8} {"GA (this run)":>14} {"Table 2":>10}']
    for name in GENE_NAMES:
        lines.append(f'  {name:8} {result["best_genes"][name]:14.6g} '
                     f'{table2["genes"][name]:10.6g}')
    table2_ise = 'diverged' if table2['diverged'] else f'{table2["fitness"]:.6g}'
    ratio = ('' if table2['diverged'] else
             f' ({result["best_fitness"] / table2["fitness"]:.3f} × Table 2)')
    lines += [f'  ISE in {result["scenario"]}: GA {result["best_fitness"]:.6g}{ratio}, '
              f'Table 2 {table2_ise}',
              f'  {result["message"]} {result["generations"]} generations, '
              f'{result["evaluations"]} evaluations, {result["wall_time_s"]:.1f} s',
              *timing_lines(result),
              f'Run directory: {directory}',
              '  result.json, history.csv, diverged.csv, best_gains.yaml, checkpoint.json'
              + (', bag/' if os.path.isdir(os.path.join(directory, 'bag')) else '')]
    lines += [f'  {line}' for line in deployment_warning(get_scenario(result['scenario']))]
    lines.append(f'  ros2 run cyl_arm_smc smc --ros-args --params-file '
                 f'{os.path.join(directory, "best_gains.yaml")}')
    if os.path.isdir(os.path.join(directory, 'bag')):
        lines.append(f'  ros2 bag info {os.path.join(directory, "bag")}')
    return '\n'.join(lines)


def timing_lines(result):
    """Where the run's seconds went and what the verification over ROS found."""
    timing = result.get('timing') or {}
    if 'search_s' not in timing:
        return []
    parts = [f'search {timing["search_s"]:.1f} s']
    if timing.get('workers_ready_s', 0.0) >= 0.05:
        parts.insert(0, f'workers ready {timing["workers_ready_s"]:.1f} s')
    if 'verification_s' in timing:
        what = 'verified and recorded episode' if timing.get('recorded') else 'verification'
        parts.append(f'{what} over ROS {timing["verification_s"]:.1f} s')
        if timing.get('recorded'):
            parts[-1] += f' (bag drained {timing["recording_drain_s"]:.2f} s after it)'
    lines = ['  Time: ' + ', '.join(parts)]
    for check in result.get('verification', [])[-1:]:
        lines.append(f'  Verified over ROS (lockstep): fitness {check["ros_fitness"]:.10g}, '
                     f'twin {check["twin_fitness"]:.10g}, largest relative difference of the '
                     f'metrics {check["max_relative_difference"]:.2g}')
    return lines
