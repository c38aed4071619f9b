"""Where an optimizer run (objective ise) starts: its run directory, its settings (a resumed
run's own, from its checkpoint) and the EpisodeSpec of its episodes. tuning.Tuning builds
the run's problem and workers from a RunStart.
"""

from dataclasses import dataclass

from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.episode import PAPER_REFERENCE
from cyl_arm_ga.tuning.run_directory import RunDirectory
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.reference import sine_parameters
from cyl_arm_smc.reference import sines_of_parameters


# The reference every episode of a run follows, as the smc's parameters spell it
# (reference.amplitude, .frequency, .phase, .offset: one value per joint); SPEC 2's by default.
DEFAULT_REFERENCE = sine_parameters(PAPER_REFERENCE)

# What a resumed run keeps from its checkpoint, whatever it is started with.
SETTINGS_OF_THE_RUN = ('scenario', 'model', 'law', 'boundary_layer', 'seed', 'evaluation',
                       *DEFAULT_REFERENCE)


def run_spec(scenario, settings):
    """The EpisodeSpec of a run's episodes (its gains are each individual's): the scenario,
    the law and boundary layer of the settings, the scenario's torque limit, the settings'
    reference (reference.*), the scenario's plant and nominal model."""
    template = ControllerConfig(genes=(1.0,) * 9, law=settings.law,
                                boundary_layer=settings.boundary_layer,
                                torque_limit=scenario.torque_limit)
    return EpisodeSpec(scenario, template, reference=sines_of_parameters(settings.reference))


@dataclass
class RunStart:
    """Where a run starts: its directory (prepared), its own settings (a checkpoint's run
    keeps its own SETTINGS_OF_THE_RUN) and the checkpoint it resumes (None: a new run)."""

    directory: RunDirectory
    settings: object   # TuningSettings
    checkpoint: dict | None

    @property
    def scenario(self):
        return get_scenario(self.settings.scenario).with_model(self.settings.model)

    @property
    def spec(self):
        return run_spec(self.scenario, self.settings)

    @property
    def needs_ros(self):
        """Whether the run needs workers: evaluation, verification or recording over ROS."""
        s = self.settings
        return s.evaluation == 'ros' or s.verify != 'none' or s.record != 'none'


def start_run(settings, logger):
    """The RunStart of validated settings: the directory prepared, and to resume, the
    checkpoint read and the run's own settings kept (with a warning naming those given
    otherwise)."""
    directory = RunDirectory(settings.output_dir)
    directory.prepare(settings.resume)
    if not settings.resume:
        return RunStart(directory, settings, None)
    checkpoint = directory.read_checkpoint()
    stored = checkpoint['settings']
    stored.setdefault('model', '')  # a checkpoint from before the model setting
    for name, default in DEFAULT_REFERENCE.items():  # ... or before the reference settings
        stored.setdefault(name, default)
    changed = [k for k in SETTINGS_OF_THE_RUN if stored.get(k) != settings.value(k)]
    if changed:
        logger.warning(f'resume: keeping the run\'s own {", ".join(changed)} from its '
                       'checkpoint')
    # objective ise: the checkpoint's, whichever objective the run is resumed with
    own = {'objective': 'ise', **{k: stored[k] for k in SETTINGS_OF_THE_RUN}}
    return RunStart(directory, settings.with_values(own), checkpoint)


