"""What a tuning run depends on, as one frozen, validated, ROS-free value.

    settings = TuningSettings(objective='pareto', plants=4, seed=3, verify='none')
    settings.pareto        # the ParetoSettings of objective pareto
    settings.ga            # the GAOptions of objective ise

The fields are the optimizer node's parameters under the same names and defaults (the node
maps its parameters onto them; `reference` holds the four reference.* parameters). The
constructor fills in the defaults that depend on the objective (scenario, population_size,
max_generations), the worker namespaces and the run directory, and refuses a value it
cannot run with by a SettingsError whose text names the parameter.
"""

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
from datetime import datetime
import math
import os

from cyl_arm_ga.ga import GAOptions
from cyl_arm_ga.tuning.deployment import check_plant_set
from cyl_arm_ga.tuning.deployment import DEFAULT_GENERATIONS
from cyl_arm_ga.tuning.deployment import DEFAULT_POPULATION
from cyl_arm_ga.tuning.deployment import DEFAULT_SCENARIO
from cyl_arm_ga.tuning.deployment import ParetoSettings
from cyl_arm_ga.tuning.ise_start import DEFAULT_REFERENCE
from cyl_arm_model.dynamics import MODELS
from cyl_arm_sim.scenarios import load_scenarios
from cyl_arm_smc.reference import sine_parameters
from cyl_arm_smc.reference import sines_of_parameters


OBJECTIVES = ('ise', 'pareto')
EVALUATIONS = ('twin', 'ros')
VERIFY = ('none', 'final', 'improvements')
RECORD = ('none', 'best', 'all')
_GA = GAOptions()


class SettingsError(ValueError):
    """A setting the optimizer cannot run with; the text names the parameter."""


@dataclass(frozen=True)
class TuningSettings:
    objective: str = 'ise'
    scenario: str = ''                   # '': paper for ise, 1khz_deploy for pareto
    plants: int = 8
    plant_seed: int = 1
    chattering_limit: float | None = None   # None: the fuzzy_smc preset's (pareto)
    model: str = ''
    law: str = 'smc'
    boundary_layer: float = 0.0
    population_size: int | None = None   # None: the objective's default
    max_generations: int | None = None   # None: the objective's default
    max_evaluations: int = 0
    crossover_fraction: float = _GA.crossover_fraction
    elite_count: int = -1
    fitness_limit: float = _GA.fitness_limit
    stall_generations: int = _GA.stall_generations
    function_tolerance: float = _GA.function_tolerance
    seed: int = 0
    evaluation: str = 'twin'
    workers: int = 1
    spawn_workers: bool = True
    compose_workers: bool = True
    worker_namespaces: tuple = ('',)     # '' or none: <namespace>/w1 … /wN
    verify: str = 'final'
    record: str = 'best'
    output_dir: str = ''                 # '': runs/<timestamp>
    resume: bool = False
    stall_timeout: float = 10.0
    reference: dict = field(default_factory=lambda: dict(DEFAULT_REFERENCE))
    namespace: str = '/'                 # the optimizer's: the default workers' live under it
    command: str = ''                    # the command line that started the run, if any
    ga: GAOptions | None = field(init=False, default=None)
    pareto: ParetoSettings | None = field(init=False, default=None)

    def __post_init__(self):
        def need(ok, name, message):
            if not ok:
                raise SettingsError(f'parameter {name}: {message}, got {getattr(self, name)!r}')

        def fill(name, value):
            object.__setattr__(self, name, value)
        need(self.objective in OBJECTIVES, 'objective',
             "one of 'ise' (the paper's) or 'pareto' (tuning for deployment)")
        pareto = self.objective == 'pareto'
        if not self.scenario:
            fill('scenario', DEFAULT_SCENARIO if pareto else 'paper')
        for name, default, low in (
                ('population_size', DEFAULT_POPULATION if pareto else _GA.population_size, 2),
                ('max_generations', DEFAULT_GENERATIONS if pareto else _GA.max_generations, 0)):
            if getattr(self, name) is None:
                fill(name, default)
            value = getattr(self, name)
            need(isinstance(value, int) and not isinstance(value, bool) and value >= low,
                 name, f'an integer >= {low}')
        try:
            check_plant_set(self.plants, self.plant_seed, self.chattering_limit)
        except ValueError as error:
            raise SettingsError(str(error)) from None
        self._check_choices(need)
        self._check_numbers(need)
        try:  # validated, and as plain lists (a node gives arrays)
            fill('reference', sine_parameters(sines_of_parameters(self.reference)))
        except ValueError as error:
            raise SettingsError(f'parameter {error}') from None
        self._resolve_workers(need)
        if not self.output_dir:
            fill('output_dir', os.path.join('runs', datetime.now().strftime('%Y-%m-%d_%H-%M-%S')))
        if pareto:
            fill('pareto', self._pareto_settings(need))
        else:
            fill('ga', self._ga_options())

    def _check_choices(self, need):
        scenarios = load_scenarios()
        need(self.scenario in scenarios, 'scenario', f'one of {", ".join(sorted(scenarios))}')
        need(self.model in ('', *MODELS), 'model', f"'' (the scenario's) or one of {MODELS}")
        need(self.law in ('smc', 'fuzzy_smc'), 'law', "'smc' or 'fuzzy_smc'")
        need(math.isfinite(self.boundary_layer) and self.boundary_layer >= 0, 'boundary_layer',
             'finite and >= 0')
        need(self.evaluation in EVALUATIONS, 'evaluation', f'one of {EVALUATIONS}')
        need(self.verify in VERIFY, 'verify', f'one of {VERIFY}')
        need(self.record in RECORD, 'record', f'one of {RECORD}')

    def _check_numbers(self, need):
        need(self.workers >= 1, 'workers', '>= 1')
        need(self.seed >= 0, 'seed', '>= 0')
        need(self.max_evaluations >= 0, 'max_evaluations', '>= 0 (0: no cap)')
        need(self.stall_timeout > 0 and math.isfinite(self.stall_timeout), 'stall_timeout',
             '> 0')
        for name in ('crossover_fraction', 'fitness_limit', 'function_tolerance'):
            need(math.isfinite(getattr(self, name)), name, 'finite')

    def _resolve_workers(self, need):
        """worker_namespaces made absolute ('' or none given: <namespace>/w1 … /wN); attached
        workers count as many as their namespaces."""
        namespaces = [ns for ns in self.worker_namespaces if ns]
        if not namespaces:
            # Under the optimizer's own namespace: `-r __ns:=/run_a` keeps two runs apart.
            base = self.namespace.rstrip('/')
            namespaces = [f'{base}/w{i + 1}' for i in range(self.workers)]
        need(all(ns.startswith('/') for ns in namespaces), 'worker_namespaces',
             'absolute namespaces like /w1')
        object.__setattr__(self, 'worker_namespaces', tuple(namespaces))
        if not self.spawn_workers:
            object.__setattr__(self, 'workers', len(namespaces))

    def _pareto_settings(self, need):
        """objective pareto: φ is a gene of `smc`, the reference is SPEC 2's."""
        need(self.law == 'smc', 'law',
             "'smc' for objective pareto (its boundary layer is a gene)")
        need(self.boundary_layer == 0.0, 'boundary_layer',
             'unset for objective pareto (the boundary layer is the tenth gene)')
        for name, default in DEFAULT_REFERENCE.items():
            if self.reference[name] != default:
                raise SettingsError(
                    f'parameter {name}: unset for objective pareto (its plant sets follow '
                    f"SPEC 2's reference; objective ise takes another), "
                    f'got {self.reference[name]!r}')
        try:
            return ParetoSettings(
                scenario=self.scenario, plants=self.plants, plant_seed=self.plant_seed,
                chattering_limit=None if self.chattering_limit is None
                else float(self.chattering_limit),
                population_size=self.population_size, max_generations=self.max_generations,
                max_evaluations=self.max_evaluations, seed=self.seed)
        except ValueError as error:
            raise SettingsError(str(error)) from None

    def _ga_options(self):
        try:
            return GAOptions(
                population_size=self.population_size, max_generations=self.max_generations,
                crossover_fraction=self.crossover_fraction,
                elite_count=None if self.elite_count < 0 else self.elite_count,
                fitness_limit=self.fitness_limit, stall_generations=self.stall_generations,
                function_tolerance=self.function_tolerance,
                max_evaluations=self.max_evaluations, seed=self.seed)
        except ValueError as error:
            raise SettingsError(f'GA settings: {error}') from None

    def value(self, name):
        """A setting by its parameter name (reference.* included)."""
        return self.reference[name] if name.startswith('reference.') else getattr(self, name)

    def with_values(self, values):
        """These settings with `values` (parameter names, reference.* included), validated."""
        reference = {k: v for k, v in values.items() if k.startswith('reference.')}
        others = {k: v for k, v in values.items() if not k.startswith('reference.')}
        return replace(self, reference={**self.reference, **reference}, **others)
