"""Objective pareto's search: the deployment tuning (cyl_arm_ga.tuning.deployment, NSGA-II
on a plant set) as a run.Run drives it, with its per-generation row and display, its checkpoint,
history.csv, front.csv, the front figure, result.json and best_gains.yaml.

The search runs on the twin or, with evaluation 'ros', on the run's workers
(spawned or attached; every pair of a gain set and a tuning plant one episode,
problems.RosPlantSetProblem). With `verify` (default 'final') the chosen gains are run once
more over ROS, on a sim + smc worker in lockstep on the nominal plant, and every metric is
checked against the twin's to 1e-9 relative. The worker starts with the run, so it is ready
when the search ends.
"""

import dataclasses
import math
import os
import time

import numpy as np

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.ga.ranking import hypervolume_2d
from cyl_arm_ga.plotting.front import front_figure
from cyl_arm_ga.tuning.deployment import OBJECTIVES
from cyl_arm_ga.tuning.deployment import PARETO_GENE_NAMES
from cyl_arm_ga.tuning.deployment import ParetoSettings
from cyl_arm_ga.tuning.deployment import ParetoTuning
from cyl_arm_ga.tuning.divergences import diverged_cell
from cyl_arm_ga.tuning.divergences import DivergenceLog
from cyl_arm_ga.tuning.divergences import worst_reason
from cyl_arm_ga.tuning.problems import genes_dict
from cyl_arm_ga.tuning.problems import RosPlantSetProblem
from cyl_arm_ga.tuning.run import HEADER_EVERY
from cyl_arm_ga.tuning.run import PrintLogger
from cyl_arm_ga.tuning.run import Run
from cyl_arm_ga.tuning.run import Search
from cyl_arm_ga.tuning.run_directory import RunDirectory
from cyl_arm_sim.integrator import STATUS_REASONS
from cyl_arm_sim.scenarios import get_scenario


# diverged: gain sets of the generation that diverged on at least one plant (each one a row
# of diverged.csv), and the worst reason among them
HISTORY_FIELDS = ('generation', 'evaluations', 'feasible', 'front_size', 'chosen_mean_ise',
                  'chosen_mean_chattering', 'hypervolume', 'diverged', 'diverged_reason',
                  'elapsed_s', *PARETO_GENE_NAMES)
DIVERGED_FIELDS = ('plants', 'reason', *PARETO_GENE_NAMES)
RUN_SETTINGS = ('scenario', 'plants', 'plant_seed', 'chattering_limit', 'population_size',
                'max_generations', 'max_evaluations', 'seed')


class ParetoSearch(Search):
    objective = 'pareto'

    def __init__(self, pareto, directory, checkpoint=None, problem=None, workers=None):
        """NSGA-II on the plant set of `pareto` (ParetoSettings), from `checkpoint` (None: a
        new run) in `directory`; `problem` its ROS problem (None: on the twin); workers
        (scenario, namespaces, log_dir) starts the verification's WorkerPool."""
        self.pareto = pareto
        self.workers = workers
        self.verification = None
        self.front = None   # the FrontResult, once the search has ended
        state = None if checkpoint is None else checkpoint['nsga2']
        self.elapsed_before = 0.0 if checkpoint is None else checkpoint['elapsed_s']
        self.tuning = ParetoTuning(pareto, state=state, problem=problem)
        self.algorithm = self.tuning.moga
        self.scenario = self.tuning.problem.scenario
        conventional = self.tuning.presets['conventional_smc']
        self.reference = (conventional['mean_ise'], conventional['mean_chattering'])
        self.history = [] if state is None else checkpoint['history']
        self.divergences = DivergenceLog(directory, DIVERGED_FIELDS, resume=state is not None)

    def open(self):
        """Start the verification worker, unless the plant set's workers are running."""
        s = self.settings
        if s.verify != 'none' and self.pool is None:
            if self.workers is None:
                raise ValueError('verify over ROS needs the workers of a node')
            self.run.pool = self.workers(self.scenario, s.worker_namespaces[:1],
                                         self.directory.path)

    def verify(self, config):
        """The chosen gains over ROS against the twin, nominal plant: metrics to 1e-9."""
        self.pool.wait_ready()
        ros, twin, difference = self.run.verify(EpisodeSpec(self.scenario, config),
                                                'for the chosen gains')
        check = {'ros_ise': ros.metrics.get('ise'), 'twin_ise': twin.metrics['ise'],
                 'max_relative_difference': difference, 'plant': 'nominal'}
        self.logger.info(
            f'verified over ROS: ISE {check["ros_ise"]:.10g}, twin {check["twin_ise"]:.10g}, '
            f'largest relative difference {check["max_relative_difference"]:.2g}')
        return check

    # -- one generation, as run.Run asks ---------------------------------------------------
    def before_search(self):
        """The plant set's workers ready (evaluation ros); the verification's start with the
        search and are waited for at its end."""
        self.search_started = time.monotonic()
        if self.settings.evaluation == 'ros':
            self.pool.wait_ready()

    def opening_line(self):
        p, limit = self.pareto, self.tuning.chattering_limit
        return (f'cyl_arm optimizer: objective pareto, scenario {p.scenario}, {p.plants} '
                f'tuning plants (seed {p.plant_seed}), chattering_limit {limit:.4g}, '
                f'population {p.population_size}, seed {p.seed}, run directory '
                f'{self.directory.given}')

    def evaluate(self, X):
        return self.tuning.problem(X)

    def tell(self, X, evaluation):
        self.tuning.tell(X, evaluation)

    def row(self, X, evaluation, elapsed):
        row = self._row(self.algorithm.history[-1], elapsed)
        self.history.append(row)
        return row

    def after_generation(self, row, best_before):
        pass

    def checkpoint(self, elapsed):
        return {'objective': self.objective,
                'settings': {k: getattr(self.pareto, k) for k in RUN_SETTINGS},
                'nsga2': self.tuning.state_dict(), 'elapsed_s': elapsed,
                'history': self.history}

    def write_history(self):
        self.directory.write_rows('history.csv', HISTORY_FIELDS,
                                  [history_line(r) for r in self.history])

    def stopped_line(self):
        return f'nsga-ii stopped because {self.algorithm.message}.'

    def finish(self, started):
        return self.write_results(self.elapsed_before + time.monotonic() - started)

    def _divergence_columns(self, generation):
        """How many gain sets of the generation diverged on some plant and the worst reason;
        each one a row of diverged.csv (the plants and reasons) and a debug line."""
        X, evaluation = self.tuning.last
        reasons = []
        per_plant = evaluation.plant_set
        for index in np.flatnonzero(per_plant.diverged.any(axis=1)):
            plants = np.flatnonzero(per_plant.diverged[index])
            reason = worst_reason(STATUS_REASONS[int(c)] for c in per_plant.status[index])
            reasons.append(reason)
            self.divergences.add(generation, int(index), (
                ' '.join(str(j) for j in plants), reason, *(float(v) for v in X[index])))
            gains = ', '.join(f'{n}={v:.4g}' for n, v in zip(PARETO_GENE_NAMES, X[index]))
            self.logger.debug(f'gain set diverged on plants {plants.tolist()} ({reason}): '
                              f'{gains}')
        return {'diverged': len(reasons), 'diverged_reason': worst_reason(reasons)}

    def _row(self, generation, elapsed):
        genes, objectives, _ = self.tuning.chosen()
        _, front_f, front_cv = self.tuning.moga.front()
        feasible_front = front_f[front_cv <= 0.0]
        return {
            'generation': generation['generation'], 'evaluations': generation['evaluations'],
            'feasible': generation['feasible'], 'front_size': generation['front_size'],
            'chosen_mean_ise': None if genes is None else float(objectives[0]),
            'chosen_mean_chattering': None if genes is None else float(objectives[1]),
            'hypervolume': hypervolume_2d(feasible_front, self.reference)
            if feasible_front.size else 0.0,
            **self._divergence_columns(generation['generation']),
            'elapsed_s': elapsed,
            'genes': None if genes is None else [float(v) for v in genes]}

    def report(self, row):
        """A line per generation in the manner of MATLAB's gamultiobj, and the topics."""
        if row['generation'] % HEADER_EVERY == 0:
            self.out('\n                                Front      Chosen      Chosen mean'
                     '    Hyper-\n'
                     'Generation   Func-count  Feasible  size    mean ISE    chattering   '
                     '   volume    Diverged')
        ise = row['chosen_mean_ise'] if row['chosen_mean_ise'] is not None else math.inf
        chattering = (row['chosen_mean_chattering'] if row['chosen_mean_chattering']
                      is not None else math.inf)
        self.out(f'{row["generation"]:5d}       {row["evaluations"]:8d}   {row["feasible"]:5d}'
                 f'   {row["front_size"]:4d}   {ise:10.5g}   {chattering:11.5g}'
                 f'   {row["hypervolume"]:10.5g}'
                 f'{diverged_cell(row.get("diverged", 0), row.get("diverged_reason", ""), 8)}')
        _, front_f, front_cv = self.tuning.moga.front()
        front_ise = front_f[front_cv <= 0.0, 0]
        self.sink.progress({
            'generation': row['generation'], 'evaluations': row['evaluations'],
            'best': ise, 'mean': float(np.mean(front_ise)) if front_ise.size else math.inf,
            'worst': float(np.max(front_ise)) if front_ise.size else math.inf,
            'elapsed_s': row['elapsed_s'], 'best_x': row['genes'] or [math.nan] * 10,
            'gene_names': PARETO_GENE_NAMES, 'best_chattering': chattering,
            'hypervolume': row['hypervolume'], 'feasible': row['feasible'],
            'front_size': row['front_size']})

    def write_results(self, wall):
        timing = {'search_s': time.monotonic() - self.search_started}
        figure_started = time.monotonic()
        result = self.front = self.tuning.result()
        self.directory.write_rows('front.csv', front_fields(result), front_rows(result))
        p = self.pareto
        title = (f'{p.scenario}: front over {p.plants} plants (seed {p.plant_seed}), '
                 f'NSGA-II seed {p.seed}')
        front_figure(result.front_f, result.chosen, result.presets, result.chattering_limit,
                     title, self.directory.file('front.png'))
        timing['front_s'] = time.monotonic() - figure_started
        if self.pool is not None and result.chosen_config is not None:
            self.pool.wait_ready()  # started with the search: its start is not the episode's
            verify_started = time.monotonic()
            self.verification = self.verify(result.chosen_config)
            timing['verification_s'] = time.monotonic() - verify_started
        summary = result_summary(result, p, wall, self.settings.evaluation)
        if self.settings.command:   # the optimizer node's command line
            summary['command'] = self.settings.command
        summary['timing'] = timing
        summary['verification'] = [] if self.verification is None else [self.verification]
        self.directory.write_json('result.json', summary)
        if result.chosen_config is not None:
            self.directory.write_best_gains(
                deployed_config(result.chosen_config, self.tuning.problem.scenario),
                gains_header(summary))
        return summary


def deployed_config(config, scenario):
    """The chosen gains as the smc should run them on an arm: its command saturated at the
    scenario's torque limit and actuator limit, the limits the sim applied while the gains
    were tuned (on an arm nothing else saturates the command)."""
    limit = tuple(min(own, actuator)
                  for own, actuator in zip(config.torque_limit, scenario.actuator_limit))
    return dataclasses.replace(config, torque_limit=limit)


def history_line(row):
    genes = row['genes'] or [None] * len(PARETO_GENE_NAMES)
    return ([row.get(k, '') for k in HISTORY_FIELDS[:9]]
            + [f"{row['elapsed_s']:.3f}", *genes])


def front_fields(result):
    plants = result.front_diverged.shape[1]
    return (*PARETO_GENE_NAMES, *OBJECTIVES, 'diverged_plants',
            *(f'diverged_plant_{j}' for j in range(plants)), 'chosen')


def front_rows(result):
    rows = []
    for k, (x, f, d) in enumerate(zip(result.front_x, result.front_f, result.front_diverged)):
        rows.append([*(float(v) for v in x), float(f[0]), float(f[1]), int(d.sum()),
                     *(int(v) for v in d), int(k == result.chosen)])
    return rows


def result_summary(result, pareto, wall, evaluation='twin'):
    """result.json of a pareto run: the front, the choice, the presets, the run."""
    chosen = None
    if result.chosen is not None:
        chosen = {'genes': genes_dict(result.front_x[result.chosen]),
                  'mean_ise': float(result.front_f[result.chosen, 0]),
                  'mean_chattering': float(result.front_f[result.chosen, 1]),
                  'limit_met': result.limit_met}
    front = [{'genes': genes_dict(x), 'mean_ise': float(f[0]), 'mean_chattering': float(f[1]),
              'diverged_plants': int(d.sum())}
             for x, f, d in zip(result.front_x, result.front_f, result.front_diverged)]
    return {
        'objective': 'pareto',
        'best_fitness': None if chosen is None else chosen['mean_ise'],
        'best_genes': None if chosen is None else chosen['genes'],
        'chosen': chosen, 'chattering_limit': result.chattering_limit,
        'chattering_limit_source': 'parameter' if pareto.chattering_limit is not None
        else 'fuzzy_smc preset, same tuning plants',
        'front': front, 'presets': result.presets,
        'generations': result.generations, 'evaluations': result.evaluations,
        'episodes': result.evaluations * pareto.plants,
        'stop_reason': result.stop_reason, 'message': result.message,
        'success': result.success, 'wall_time_s': wall, 'scenario': pareto.scenario,
        'plants': pareto.plants, 'plant_seed': pareto.plant_seed, 'seed': pareto.seed,
        'population_size': pareto.population_size, 'max_generations': pareto.max_generations,
        'max_evaluations': pareto.max_evaluations,
        'evaluation': evaluation, 'backend': evaluation, 'law': 'smc',
        'boundary_layer': None if chosen is None else chosen['genes']['boundary_layer'],
    }


def gains_header(summary):
    c = summary['chosen']
    return (f'Tuned for deployment (objective pareto): scenario {summary["scenario"]} '
            f'(one-period actuation delay, actuator limits), {summary["plants"]} plants of '
            f'seed {summary["plant_seed"]}, NSGA-II seed {summary["seed"]}\n'
            f'mean ISE {c["mean_ise"]:.6g}, mean chattering {c["mean_chattering"]:.6g} '
            f'(chattering_limit {summary["chattering_limit"]:.6g}'
            f'{"" if c["limit_met"] else ", NOT met: the front point of least chattering"})\n'
            f'ros2 run cyl_arm_sim sim --ros-args -p scenario:={summary["scenario"]}\n'
            f'ros2 run cyl_arm_smc smc --ros-args --params-file best_gains.yaml')


def pareto_timing_lines(result):
    """The search's and the verification's seconds (this objective records no bag)."""
    timing = result.get('timing') or {}
    if 'search_s' not in timing:
        return []
    where = 'twin' if result.get('evaluation', 'twin') == 'twin' else 'ROS workers'
    line = (f'  Time: search {timing["search_s"]:.1f} s ({where}, plant set), front and '
            f'presets {timing["front_s"]:.1f} s')
    if 'verification_s' in timing:
        line += f', verification over ROS {timing["verification_s"]:.1f} s'
    return [line + '; no bag recorded (objective pareto)']


def pareto_summary(result, directory):
    """What a pareto run ends with: the chosen point next to the presets, and where to look."""
    lines = ['', f'Tuned for deployment ({result["scenario"]}: one-period actuation delay, '
             f'actuator limits), {result["plants"]} plants of seed {result["plant_seed"]}:',
             f'  {"":22} {"mean ISE":>12} {"mean chattering":>16}']
    chosen = result['chosen']
    if chosen is not None:
        lines.append(f'  {"chosen (this run)":22} {chosen["mean_ise"]:12.5g} '
                     f'{chosen["mean_chattering"]:16.5g}')
    for name, values in result['presets'].items():
        lines.append(f'  {name:22} {values["mean_ise"]:12.5g} '
                     f'{values["mean_chattering"]:16.5g}')
    lines += [f'  {result["message"]} {result["generations"]} generations, '
              f'{result["evaluations"]} gain sets ({result["episodes"]} episodes), '
              f'{result["wall_time_s"]:.1f} s',
              *pareto_timing_lines(result),
              f'Run directory: {directory}',
              '  result.json, front.csv, front.png, history.csv, diverged.csv, '
              'best_gains.yaml, checkpoint.json']
    for check in result.get('verification', []):
        lines.append(f'  verified over ROS (lockstep, nominal plant): ISE {check["ros_ise"]:.10g}'
                     f', twin {check["twin_ise"]:.10g}, largest relative difference '
                     f'{check["max_relative_difference"]:.2g}')
    if chosen is None:
        lines.append('  No gain set stayed bounded on every tuning plant: no best_gains.yaml.')
        return '\n'.join(lines)
    lines += [f'  ros2 run cyl_arm_sim sim --ros-args -p scenario:={result["scenario"]}',
              f'  ros2 run cyl_arm_smc smc --ros-args --params-file '
              f'{os.path.join(directory, "best_gains.yaml")}']
    return '\n'.join(lines)


def resumed_pareto(settings, directory, logger):
    """(ParetoSettings, checkpoint) a pareto run starts from: the settings' and None, or to
    resume, the checkpoint's own (with a warning naming those given otherwise) and it."""
    # resuming a pareto run started as another objective: the checkpoint's settings
    pareto = settings.pareto or ParetoSettings()
    if not settings.resume:
        return pareto, None
    checkpoint = directory.read_checkpoint()
    stored = checkpoint['settings']
    changed = [k for k in RUN_SETTINGS if stored.get(k) != getattr(pareto, k)]
    if changed:
        logger.warning(f'resume: keeping the run\'s own {", ".join(changed)} from its checkpoint')
    return type(pareto)(**stored), checkpoint


def pareto_run(settings, out=print, sink=None, logger=None, workers=None):
    """The Run of a deployment tuning. settings: TuningSettings (its `pareto`, or the
    checkpoint's to resume); workers(scenario, namespaces, log_dir) starts a WorkerPool
    (the node's; needed for evaluation ros or a verify that is not 'none')."""
    logger = logger if logger is not None else PrintLogger()
    directory = RunDirectory(settings.output_dir)
    directory.prepare(settings.resume)
    pareto, checkpoint = resumed_pareto(settings, directory, logger)
    pool = problem = None
    try:
        if settings.evaluation == 'ros':
            if workers is None:
                raise ValueError('evaluation over ROS needs the workers of a node')
            scenario = get_scenario(pareto.scenario)
            pool = workers(scenario, settings.worker_namespaces, directory.path)
            problem = RosPlantSetProblem(scenario, pareto.plants, pareto.plant_seed, pool)
        search = ParetoSearch(pareto, directory, checkpoint, problem, workers)
    except BaseException:
        if pool is not None:
            pool.close()
        raise
    return Run(search, directory, settings, out=out, sink=sink, logger=logger, pool=pool)
