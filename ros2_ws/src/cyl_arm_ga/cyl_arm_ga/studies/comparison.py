"""One comparison run over ROS: GA-SMC, Table 2, conventional SMC and Fuzzy-SMC, recorded.

For each scenario a worker (`sim` + `smc` child processes) is spawned, a WorkerTap records
its topics into the bag, and the controllers' episodes run one after the other with the
smc's diagnostics on; each episode gets a `/compare/episode` marker (comparison_bag) and is
checked against the same episode on the twin. The GA-SMC gains are a run's best_gains.yaml
or come from fresh GA runs on the twin (cyl_arm_ga.tune, as the optimizer's), one per
undisturbed base scenario (`paper` for `paper` and `paper_disturbed`).
"""

from dataclasses import dataclass
import json
import os
import time

from std_msgs.msg import String

from cyl_arm_ga.episodes.metrics import METRICS
from cyl_arm_ga.episodes.metrics import relative_difference
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_ga.strict_json import json_safe
from cyl_arm_ga.studies.comparison_bag import EPISODE_TOPIC
from cyl_arm_ga.studies.comparison_bag import GA_TOPIC
from cyl_arm_ga.studies.comparison_bag import RUN_TOPIC
from cyl_arm_ga.studies.comparison_bag import scenario_record
from cyl_arm_ga.tuning.problems import genes_dict
from cyl_arm_ga.tuning.settings import TuningSettings
from cyl_arm_ga.tuning.tune import tune
from cyl_arm_ga.workers.pool import WorkerPool
from cyl_arm_ga.workers.recording import WorkerTap
from cyl_arm_sim.scenarios import load_scenarios
from cyl_arm_smc.presets import load_preset


PRESET_CONTROLLERS = (('Table 2', 'table2'), ('Conventional SMC', 'conventional_smc'),
                      ('Fuzzy-SMC', 'fuzzy_smc'))
GA_CONTROLLER = 'GA-SMC'
QUICK_GA = {'population_size': 10, 'max_generations': 15}


@dataclass(frozen=True)
class Controller:
    name: str
    config: object   # ControllerConfig
    source: str      # where the gains come from


def base_scenario(name, scenarios=None):
    """The undisturbed scenario a GA tunes for `name` (`paper_disturbed` → `paper`)."""
    scenarios = scenarios or load_scenarios()
    if name.endswith('_disturbed') and name[:-len('_disturbed')] in scenarios:
        return name[:-len('_disturbed')]
    return name


def run_ga(node, executor, scenario, directory, seed, quick, out=print):
    """A fresh GA run on the twin with the optimizer's settings (its defaults and checks;
    no node and no ROS: `node` lends its logger); returns (result, history)."""
    settings = TuningSettings(scenario=scenario, output_dir=directory, seed=seed,
                              evaluation='twin', verify='none', record='none',
                              namespace=node.get_namespace(), **(QUICK_GA if quick else {}))
    result = tune(settings, out=out, logger=node.get_logger())
    return result.record, [dict(row) for row in result.history]


class ComparisonRun:
    """Runs every controller in every scenario over ROS into one bag."""

    def __init__(self, node, executor, bag, log_dir, out=print, stall_timeout=30.0):
        self.node = node
        self.executor = executor
        self.bag = bag
        self.log_dir = log_dir
        self.out = out
        self.stall_timeout = stall_timeout
        self.episodes = 0
        self.recorder = None
        self.episode_publisher = node.create_publisher(String, '~/episode', 10)

    def write_json(self, topic, data):
        self.bag.write_message(topic, String(data=json.dumps(json_safe(data))),
                               log_time_ns=time.time_ns())

    def write_run_info(self, info):
        self.write_json(RUN_TOPIC, info)

    def write_ga_history(self, scenario, result, history, directory):
        rows = [{k: v for k, v in row.items() if k != 'sigma'} for row in history]
        self.write_json(GA_TOPIC, {'scenario': scenario, 'directory': directory,
                                   'result': result, 'rows': rows})

    def run_scenario(self, scenario, controllers):
        """Every controller's episode in `scenario` on one spawned worker; returns them."""
        # Under compare's own namespace: `--ros-args -r __ns:=/run_a` keeps two runs apart.
        namespace = f'{self.node.get_namespace().rstrip("/")}/compare_{scenario.name}'
        pool = WorkerPool(self.node, self.executor, scenario, [namespace], spawn=True,
                          log_dir=self.log_dir, stall_timeout=self.stall_timeout)
        twins = {}
        try:
            pool.wait_ready()
            self._start_recorder([namespace])

            def mark(index, config, episode, worker):
                controller = controllers[index]
                key = (config.law, config.boundary_layer, config.phi_s, config.phi_r)
                if key not in twins:
                    twins[key] = Twin(scenario, law=config.law,
                                      boundary_layer=config.boundary_layer,
                                      phi_s=config.phi_s, phi_r=config.phi_r)
                self._mark(controller, scenario, episode, worker,
                           twins[key].episode(config.genes))
            configs = [c.config for c in controllers]
            episodes = pool.evaluate(configs, publish_diagnostics=True, on_episode=mark)
            self._drain()
        finally:
            self._stop_recorder()
            pool.close()
        return episodes

    def _mark(self, controller, scenario, episode, namespace, twin):
        """The /compare/episode marker of a finished episode, and the ROS-vs-twin check."""
        self.episodes += 1
        config = controller.config
        difference = 0.0
        if episode.diverged != twin.diverged:
            difference = 1.0
        elif not episode.diverged:
            difference = max(relative_difference(episode.metrics[m], twin.metrics[m])
                             for m in METRICS)
        start_ns = episode.start_time_ns or time.time_ns()
        marker = {
            'episode': self.episodes, 'controller': controller.name,
            'gains_source': controller.source, 'scenario': scenario.name,
            'scenario_config': scenario_record(scenario), 'namespace': namespace,
            'gains': genes_dict(config.genes), 'law': config.law,
            'boundary_layer': config.boundary_layer, 'phi_s': config.phi_s,
            'phi_r': config.phi_r, 'fitness': episode.fitness, 'diverged': episode.diverged,
            'reason': episode.reason, 'diverged_at': episode.diverged_at,
            'steps': episode.steps, 'start_time_ns': start_ns,
            'wall_time_s': episode.wall_time_s, 'metrics': episode.metrics,
            'twin_diverged': twin.diverged,
            'twin_max_relative_difference': difference}
        message = String(data=json.dumps(json_safe(marker)))
        self.episode_publisher.publish(message)
        self.bag.write_message(EPISODE_TOPIC, message, log_time_ns=start_ns)
        state = (f'diverged ({episode.reason} at t = {episode.diverged_at:g} s)'
                 if episode.diverged else f'ISE {episode.metrics["ise"]:.6g}, '
                 f'e_max {episode.metrics["e_max"]:.4g}')
        self.out(f'  {scenario.name:16} {controller.name:17} {state}; ROS vs twin '
                 f'{difference:.1g}; {episode.wall_time_s:.1f} s')

    # -- recording ------------------------------------------------------------------------
    def _start_recorder(self, namespaces):
        self.recorder = WorkerTap(self.node.context, self.bag, namespaces)
        self.recorder.open(self.executor.spin_once, self.node.get_logger(), threaded=True)

    def _drain(self):
        if self.recorder is not None:
            self.recorder.drain_until_quiet()

    def _stop_recorder(self):
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None


def preset_controllers():
    return [Controller(name, load_preset(preset), f'preset {preset}')
            for name, preset in PRESET_CONTROLLERS]


def controllers_for(scenario_name, ga_controllers):
    """GA-SMC (for this scenario's base) first, then the presets."""
    ga = ga_controllers.get(base_scenario(scenario_name)) or ga_controllers.get(None)
    return ([ga] if ga is not None else []) + preset_controllers()


def ga_controller(config, source):
    return Controller(GA_CONTROLLER, config, source)


def paper_model_study(scenarios, controllers):
    """Model `paper` (SPEC 1.2) on the twin: where each controller's episode meets the
    printed M's singularity (`controllers`: scenario name -> Controllers), det M along the
    paper's reference θ1d = q2d = q3d at the samples t_k, and its zeros on θ1 = q3 ∈ [−1, 1]."""
    import numpy as np

    from cyl_arm_model.dynamics import inertia_det
    from cyl_arm_model.dynamics import PlantParams
    from cyl_arm_sim.integrator import step_time
    from cyl_arm_smc.reference import paper_reference
    from cyl_arm_smc.reference import reference_samples
    p = PlantParams(model='paper').as_array()
    diagonal = np.linspace(-1.0, 1.0, 200_001)
    det = np.array([inertia_det(np.array([r, 0.0, r]), p) for r in diagonal])
    study = {'diagonal_zeros': diagonal[1:][np.sign(det[1:]) != np.sign(det[:-1])],
             'scenarios': {}}
    for scenario in scenarios:
        paper = scenario.with_model('paper')
        t = np.array([step_time(k, paper.period_ns) for k in range(paper.steps)])
        det = np.array([inertia_det(q, p) for q in reference_samples(t, paper_reference())])
        entry = {'det_at_start': inertia_det(np.array(paper.initial_state), p),
                 'det_min': det.min(), 'det_max': det.max(),
                 'reference_sign_changes': t[1:][np.sign(det[1:]) != np.sign(det[:-1])],
                 'controllers': {}}
        for c in controllers[scenario.name]:
            episode = Twin(paper, law=c.config.law, boundary_layer=c.config.boundary_layer,
                           phi_s=c.config.phi_s, phi_r=c.config.phi_r).episode(c.config.genes)
            entry['controllers'][c.name] = {
                'diverged': episode.diverged, 'reason': episode.reason,
                'diverged_at': episode.diverged_at, 'steps': episode.steps,
                'position': episode.q[-1] if episode.steps else paper.initial_state[:3]}
        study['scenarios'][scenario.name] = entry
    return study


def relative(path, start):
    try:
        return os.path.relpath(path, start)
    except ValueError:
        return path
