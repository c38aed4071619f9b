"""`ros2 run cyl_arm_ga compare`: GA-SMC vs Table 2 vs conventional SMC vs Fuzzy-SMC, over ROS.

    compare                                  fresh GA on the twin, then paper, paper_disturbed
    compare --gains-file runs/<run>/best_gains.yaml --all-scenarios
    compare --quick --scenarios 1khz_quick 1khz_quick_disturbed
    compare --robustness 50 --tradeoff       plus the studies beyond the paper (twin)
    compare --from-bags reports/<date>       redraw a report from its bag, running nothing
    compare --deployment runs/<pareto run>   plus the deployment section (SPEC 4.1, 5.1)

Every episode runs over ROS on spawned sim + smc workers and is recorded in `<out>/bag`; the
report (report.md, metrics.csv/json, figures/) is then drawn from that bag. The studies
package holds the work: comparison (the run), comparison_bag (what the bag holds), report and
figures.
"""

import argparse
from datetime import datetime
import os
import platform
import shlex
import sys

from cyl_arm_ga.studies.comparison_bag import read_comparison
from cyl_arm_ga.studies.comparison_bag import STUDY_TOPICS
from cyl_arm_ga.studies.report import write_report
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.scenarios import load_scenarios


DEFAULT_SCENARIOS = ('paper', 'paper_disturbed')
QUICK_PARETO = {'population_size': 8, 'max_generations': 4, 'plants': 2}
ALL_SCENARIOS = ('paper', 'paper_disturbed', '1khz', '1khz_disturbed')


def build_parser():
    parser = argparse.ArgumentParser(
        prog='compare', description='Run GA-SMC, the paper\'s Table 2 gains, the conventional '
        'SMC and the Fuzzy-SMC over ROS, record every episode in a bag, and write a report '
        '(figures, metrics table, report.md) from the bag.')
    parser.add_argument('--gains-file', metavar='FILE',
                        help='GA-SMC gains from a best_gains.yaml (default: a fresh GA run on '
                        'the twin per undisturbed base scenario)')
    parser.add_argument('--output-dir', metavar='DIR',
                        help='report directory (default ./reports/<timestamp>)')
    parser.add_argument('--scenarios', nargs='+', metavar='NAME',
                        help=f'scenarios to run (default {" ".join(DEFAULT_SCENARIOS)})')
    parser.add_argument('--all-scenarios', action='store_true',
                        help=f'run {" ".join(ALL_SCENARIOS)}')
    parser.add_argument('--quick', action='store_true',
                        help='a small GA budget (and small studies), for tests and a first look')
    parser.add_argument('--seed', type=int, default=0, help='seed of the GA and the studies')
    parser.add_argument('--from-bags', nargs='+', metavar='DIR',
                        help='redraw the report from these compare bags (or report '
                        'directories holding bag/) without running anything')
    parser.add_argument('--robustness', type=int, default=0, metavar='N',
                        help='Monte Carlo robustness study with N perturbed plants per scenario '
                        '(twin)')
    parser.add_argument('--tradeoff', action='store_true',
                        help='chattering trade-off: GA on ISE + w·chattering for a few w (twin)')
    parser.add_argument('--tradeoff-scenario', default='1khz',
                        help='scenario of the trade-off GA runs (default 1khz)')
    parser.add_argument('--tradeoff-weights', nargs='+', type=float, metavar='W',
                        help='chattering weights w (default 0 1e-9 1e-8 1e-7 1e-6 1e-5)')
    parser.add_argument('--tradeoff-generations', type=int, default=60,
                        help='generations of each trade-off GA run (default 60)')
    parser.add_argument('--torque-weight', type=float, default=0.0,
                        help='weight of Σ τ_peak in the trade-off fitness (default 0)')
    parser.add_argument('--torque-limit', nargs=3, type=float, metavar=('T1', 'T2', 'T3'),
                        help='|τ| limits [N·m, N, N] of the trade-off controller')
    parser.add_argument('--deployment', nargs='?', const='', metavar='RUN_DIR',
                        help='add the deployment section: the chosen point of a pareto '
                        'optimizer run directory (best_gains.yaml, front.csv), or of a pareto '
                        'tuning run here on the twin when no directory is given, against the '
                        'presets on the 30 acceptance plants, and its realtime check')
    parser.add_argument('--realtime-duration', type=float, default=None, metavar='S',
                        help='simulated seconds of the deployment\'s realtime check (default '
                        '10, --quick 2; 0: skip it)')
    return parser


def _check_deployment(args, parser):
    if args.deployment:
        for name in ('best_gains.yaml', 'front.csv', 'result.json'):
            if not os.path.isfile(os.path.join(args.deployment, name)):
                parser.error(f'--deployment {args.deployment}: no {name} (not a pareto '
                             'optimizer run directory)')
    if args.realtime_duration is None:
        args.realtime_duration = 2.0 if args.quick else 10.0
    if args.realtime_duration != 0 and not args.realtime_duration >= 2.0:
        parser.error(f'--realtime-duration must be 0 (skip) or >= 2 s, got '
                     f'{args.realtime_duration}')


def _scenarios(args, parser):
    names = list(args.scenarios or (ALL_SCENARIOS if args.all_scenarios else DEFAULT_SCENARIOS))
    known = load_scenarios()
    for name in names + [args.tradeoff_scenario]:
        if name not in known:
            parser.error(f'unknown scenario {name!r}; known: {", ".join(sorted(known))}')
    return list(dict.fromkeys(names))


def _gains_controller(path, parser):
    from cyl_arm_ga.studies.comparison import ga_controller
    from cyl_arm_smc.presets import config_from_parameters
    from cyl_arm_smc.presets import parameters_from_file
    try:
        config = config_from_parameters(parameters_from_file(path), source=path)
    except OSError as error:
        parser.error(f'--gains-file {path}: {error.strerror}')
    except ValueError as error:
        parser.error(f'--gains-file: {error}')
    return ga_controller(config, f'gains file {path}')


def _command(argv):
    return 'ros2 run cyl_arm_ga compare' + ''.join(f' {shlex.quote(a)}' for a in argv)


def machine():
    """What the report says of the machine: system, CPUs, Python (no host name)."""
    return (f'{platform.system()} {platform.machine()}, {os.cpu_count()} CPUs, Python '
            f'{platform.python_version()}')


def run(args, parser, output_dir, command, argv=()):
    """The comparison over ROS into <output_dir>/bag, then the studies on the twin."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from cyl_arm_bag import BagWriter
    from cyl_arm_ga.studies.comparison import base_scenario
    from cyl_arm_ga.studies.comparison import ComparisonRun
    from cyl_arm_ga.studies.comparison import controllers_for
    from cyl_arm_ga.studies.comparison import ga_controller
    from cyl_arm_ga.studies.comparison import run_ga
    from cyl_arm_smc.presets import config_from_parameters
    from cyl_arm_smc.presets import parameters_from_file

    names = _scenarios(args, parser)
    fixed = _gains_controller(args.gains_file, parser) if args.gains_file else None
    rclpy.init(args=['compare', *argv])  # rcl reads the --ros-args part (-r __ns:=...)
    node = Node('compare')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    bag = BagWriter(os.path.join(output_dir, 'bag'), flush_interval=1.0,
                    custom_data={'cyl_arm.command': command,
                                 'cyl_arm.scenarios': ' '.join(names)})
    log_dir = os.path.join(output_dir, 'logs')
    os.makedirs(log_dir, exist_ok=True)
    comparison = ComparisonRun(node, executor, bag, log_dir, out=_print)
    try:
        comparison.write_run_info({
            'command': command, 'machine': machine(), 'scenarios': names,
            'date': datetime.now().astimezone().isoformat(timespec='seconds'),
            'quick': args.quick, 'seed': args.seed, 'gains_file': args.gains_file})
        ga = {}
        if fixed is not None:
            ga[None] = fixed
        else:
            for base in dict.fromkeys(base_scenario(n) for n in names):
                directory = os.path.join(output_dir, f'ga_{base}')
                _print(f'GA-SMC: GA on the twin, scenario {base} -> {directory}')
                result, history = run_ga(node, executor, base, directory, args.seed,
                                         args.quick, out=_print)
                gains = os.path.join(directory, 'best_gains.yaml')
                config = config_from_parameters(parameters_from_file(gains), source=gains)
                ga[base] = ga_controller(config, f'GA run ga_{base}/ (seed {args.seed})')
                comparison.write_ga_history(base, result, history,
                                            os.path.relpath(directory, output_dir))
        for name in names:
            scenario = get_scenario(name)
            controllers = controllers_for(name, ga)
            _print(f'scenario {name}: {len(controllers)} episodes over ROS '
                   f'({scenario.steps} steps each)')
            comparison.run_scenario(scenario, controllers)
        _studies(args, names, ga, comparison, output_dir)
    finally:
        bag.close()
        node.destroy_node()
        rclpy.try_shutdown()


def _studies(args, names, ga, comparison, output_dir):
    from dataclasses import replace

    from cyl_arm_ga.studies.comparison import controllers_for
    from cyl_arm_ga.studies.comparison import preset_controllers
    from cyl_arm_ga.studies.twin_studies import DEFAULT_WEIGHTS
    from cyl_arm_ga.studies.twin_studies import robustness_study
    from cyl_arm_ga.studies.twin_studies import tradeoff_study
    if args.robustness > 0:
        _print(f'robustness: {args.robustness} perturbed plants per scenario on the twin')
        pairs = {}
        for name in names:
            for c in controllers_for(name, ga):
                pairs.setdefault(name, []).append((c.name, c.config))
        study = {'scenarios': {}}
        for name in names:
            part = robustness_study([get_scenario(name)], pairs[name], args.robustness,
                                    seed=args.seed)
            study = {**part, 'scenarios': {**study['scenarios'], **part['scenarios']}}
        comparison.write_json(STUDY_TOPICS['robustness'], study)
    if args.tradeoff:
        scenario = get_scenario(args.tradeoff_scenario)
        if args.torque_limit:
            scenario = replace(scenario, torque_limit=tuple(args.torque_limit))
        weights = args.tradeoff_weights or (DEFAULT_WEIGHTS[:3] if args.quick
                                            else DEFAULT_WEIGHTS)
        _print(f'trade-off: GA on ISE + w·chattering for w in {list(weights)}, scenario '
               f'{scenario.name}')
        references = [(c.name, c.config) for c in preset_controllers()]
        study = tradeoff_study(scenario, weights, torque_weight=args.torque_weight,
                               population_size=8 if args.quick else 20,
                               max_generations=5 if args.quick else args.tradeoff_generations,
                               seed=args.seed, references=references)
        comparison.write_json(STUDY_TOPICS['tradeoff'], study)
    _paper_model(names, ga, comparison)
    if args.deployment is not None:
        comparison.write_json(STUDY_TOPICS['deployment'], _deployment(args, output_dir))


def _paper_model(names, ga, comparison):
    """The report's section on the printed model (SPEC 1.2), from twin episodes."""
    from cyl_arm_ga.studies.comparison import controllers_for
    from cyl_arm_ga.studies.comparison import paper_model_study
    _print('printed model (SPEC 1.2): where each controller meets its singularity (twin)')
    study = paper_model_study([get_scenario(n) for n in names],
                              {n: controllers_for(n, ga) for n in names})
    comparison.write_json(STUDY_TOPICS['paper_model'], study)


def _deployment(args, output_dir):
    """The deployment study (studies/deployment.py) of a pareto run directory's chosen point,
    or of a tuning run on the twin, with its realtime check."""
    from dataclasses import asdict

    from cyl_arm_ga.commands.realtime_check import realtime_check
    from cyl_arm_ga.studies.deployment import deployment_study
    from cyl_arm_ga.studies.deployment import front_from_run
    from cyl_arm_ga.tuning.settings import TuningSettings
    from cyl_arm_ga.tuning.tune import tune
    from cyl_arm_smc.presets import config_from_parameters
    from cyl_arm_smc.presets import parameters_from_file
    from cyl_arm_smc.presets import write_parameter_file
    if args.deployment:
        path = os.path.join(args.deployment, 'best_gains.yaml')
        chosen = config_from_parameters(parameters_from_file(path), source=path)
        front, source = front_from_run(args.deployment), f'`{path}`'
    else:
        settings = TuningSettings(objective='pareto', seed=args.seed, verify='none',
                                  output_dir=os.path.join(output_dir, 'deployment_tuning'),
                                  **(QUICK_PARETO if args.quick else {}))
        _print(f'deployment: pareto tuning on the twin ({settings.population_size} × '
               f'{settings.max_generations} generations, {settings.plants} plants)')
        result = tune(settings)
        chosen, front = result.chosen_config, front_from_run(result.directory)
        path = os.path.join(output_dir, 'deployment_gains.yaml')
        write_parameter_file(path, chosen, comment=f'compare --deployment: {result.message}')
        source = f'a pareto tuning run here, seed {args.seed}, `{path}`'
    realtime = None
    if args.realtime_duration > 0:
        _print(f'deployment: realtime check of {path} ({args.realtime_duration:g} s)')
        directory = os.path.join(output_dir, 'realtime_check')
        os.makedirs(directory, exist_ok=True)
        realtime = asdict(realtime_check(path, duration=args.realtime_duration,
                                         output_dir=directory))
    _print('deployment: the chosen point and the presets on the acceptance plants (twin)')
    return deployment_study(chosen, source, front, realtime)


def _print(text):
    print(text, flush=True)


def main(argv=None):
    full = sys.argv[1:] if argv is None else list(argv)
    from rclpy.executors import ExternalShutdownException
    from rclpy.utilities import remove_ros_args
    argv = remove_ros_args(['compare', *full])[1:]
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.robustness < 0:
        parser.error(f'--robustness must be >= 0, got {args.robustness}')
    _check_deployment(args, parser)
    command = _command(argv)
    # as given: the report and its files name paths relative to where compare ran
    output_dir = os.path.normpath(args.output_dir or os.path.join(
        'reports', datetime.now().strftime('%Y-%m-%d_%H-%M-%S')))
    if not args.from_bags and os.path.exists(os.path.join(output_dir, 'bag')):
        parser.error(f'{output_dir} already holds a compare bag; choose another --output-dir')
    os.makedirs(output_dir, exist_ok=True)
    if args.from_bags:
        try:
            comparison = read_comparison(args.from_bags)
        except (OSError, ValueError) as error:
            print(f'compare: {error}', file=sys.stderr)
            return 2
    else:
        try:
            run(args, parser, output_dir, command, full)
        except (KeyboardInterrupt, ExternalShutdownException):
            print(f'compare: interrupted; the bag so far is in {output_dir}/bag',
                  file=sys.stderr)
            return 130
        comparison = read_comparison([output_dir])
    path = write_report(comparison, output_dir, command, redrawn=bool(args.from_bags))
    _print(f'report: {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
