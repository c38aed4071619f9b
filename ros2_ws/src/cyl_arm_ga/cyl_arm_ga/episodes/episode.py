"""An episode: what it depends on (EpisodeSpec), what it gave (Episode), and how a stream of
states becomes an Episode (the one analysis of the twin, the ROS episode and the bag).

An EpisodeSpec carries everything an episode depends on: the scenario (sampling, length,
initial state, disturbances, actuation delay and actuator limits, model), the controller
(gains, law, boundary layer, fuzzy scales, torque limit), the reference q_d(t) of each joint,
the plant and the controller's nominal model. The twin runs it in process (twin.Twin.of); the
ROS episode runner sends all of it to the worker's `sim` and `smc` (workers.episode_runner), so
the two cannot disagree by one side forgetting a value.

The metrics of SPEC 3 (metrics.episode_metrics) are computed from the control samples
k = 0 … K−1, with e_k = q_d(t_k) − q_k and τ_k the τ applied over period k. From a recorded
`joint_states` stream, τ_k is the effort of state k+1; a diverged episode is analysed up to
the state its failing period started from, as the twin analyses it. ROS-free.
"""

from dataclasses import dataclass
from dataclasses import field
from dataclasses import replace
import math
import struct

import numpy as np

from cyl_arm_ga.episodes.metrics import DIVERGED_FITNESS
from cyl_arm_ga.episodes.metrics import episode_metrics
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.scenarios import Scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.reference import reference_samples
from cyl_arm_smc.reference import reference_table
from cyl_arm_smc.reference import Sine


PAPER_REFERENCE = (Sine(), Sine(), Sine())  # SPEC 2: sin(2π·t + π/2) on every joint


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything one episode depends on; validated on construction (ValueError).

    `controller`'s torque limit is made the tighter of its own and the scenario's (a scenario
    may limit the controller's τ, SPEC 4), so that every path applies the same one. `plant`
    None: the scenario's plant; `nominal` None: the scenario's nominal model."""

    scenario: Scenario
    controller: ControllerConfig
    reference: tuple = PAPER_REFERENCE   # one trajectory per joint (reference.Sine, ...)
    plant: PlantParams = None
    nominal: PlantParams = None

    def __post_init__(self):
        if not isinstance(self.scenario, Scenario):
            raise ValueError(f'scenario must be a Scenario, got {type(self.scenario).__name__}')
        if not isinstance(self.controller, ControllerConfig):
            raise ValueError('controller must be a ControllerConfig, got '
                             f'{type(self.controller).__name__}')
        reference = tuple(self.reference)
        reference_table(reference)  # one valid trajectory per joint
        object.__setattr__(self, 'reference', reference)
        limit = tuple(min(a, b) for a, b in zip(self.controller.torque_limit,
                                                self.scenario.torque_limit))
        if limit != self.controller.torque_limit:
            object.__setattr__(self, 'controller', replace(self.controller, torque_limit=limit))
        if self.plant is None:
            object.__setattr__(self, 'plant', self.scenario.plant_params())
        if self.nominal is None:
            object.__setattr__(self, 'nominal', self.scenario.nominal_params())

    def with_genes(self, genes):
        """The same episode with another gain set (validated)."""
        return replace(self, controller=replace(self.controller,
                                                genes=tuple(float(v) for v in genes)))

    def with_plant(self, plant):
        """The same episode on another plant (PlantParams)."""
        return replace(self, plant=plant)

    def reference_table(self):
        """The (3, 5) reference table the compiled laws take (cyl_arm_smc.reference)."""
        return reference_table(self.reference)


@dataclass
class Episode:
    """One episode's result: the one type of the twin, of an episode over ROS and of one read
    back from a bag.

    `metrics` are SPEC 3's over the samples before a divergence; `steps` is the number of
    control samples analysed (K when the episode ran to its end). The trajectory, in one
    layout: `t` (K,) the sample times t_k, `q` (K, 3) the positions at t_k, `tau` (K, 3) the
    τ applied over period k; `signals` the controller's signals where known, each name
    ('reference' q_d, 'error' e, 'surface' s) to (times (m,), values (m, 3)): the twin gives
    all three at the t_k, a bag the smc's diagnostics it recorded, an episode over ROS none.
    `genes` is the gain set that ran, `scenario` the scenario it ran in. An episode over ROS
    has `start_time_ns` (wall clock, when its reset was sent) and `wall_time_s`; one read
    back from a bag has its `marker` (the /compare/episode message), `controller` (the
    comparison's name for the gains), `problems` (what its recording lacks) and
    `live_difference` (the largest relative difference of its metrics to those the live
    episode reported)."""

    metrics: dict
    diverged: bool
    reason: str
    diverged_at: float | None
    steps: int
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    q: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    tau: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    signals: dict = field(default_factory=dict)
    genes: tuple = ()
    start_time_ns: int | None = None
    wall_time_s: float | None = None
    marker: dict = field(default_factory=dict)
    scenario: Scenario | None = None
    controller: str = ''
    problems: list = field(default_factory=list)
    live_difference: float = 0.0

    @property
    def fitness(self):
        """The GA's default fitness: the ISE, or the penalty for a diverged episode."""
        return DIVERGED_FITNESS if self.diverged else self.metrics['ise']


def stamp_ns(raw):
    """header.stamp of a CDR (little-endian) message with a std_msgs/Header first (a
    recorded JointState), without deserializing it."""
    sec, nanosec = struct.unpack_from('<iI', raw, 4)
    return sec * 1_000_000_000 + nanosec


def analysed(scenario, t, e, tau, diverged=False, reason='', diverged_at=None, **recorded):
    """The Episode of samples t (K,), e (K, 3) and applied τ (K, 3) in `scenario`; `recorded`
    the rest of its fields (q, signals, genes, ...)."""
    metrics = episode_metrics(t, e, tau, scenario.dt, scenario.duration,
                              scenario.error_window_start)
    return Episode(metrics=metrics, diverged=bool(diverged), reason=reason,
                   diverged_at=diverged_at if diverged else None, steps=len(t), t=t, tau=tau,
                   scenario=scenario, **recorded)


def states_problem(spec, stamps_ns, diverged):
    """Why a recorded stream of states is not a whole episode of `spec` ('' when it is):
    states stamped t_k = k·Δ in order, K + 1 of them unless the episode diverged."""
    scenario = spec.scenario
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    if not np.array_equal(stamps_ns, np.arange(len(stamps_ns)) * scenario.period_ns):
        return 'states missing or out of order'
    if not diverged and len(stamps_ns) < scenario.steps + 1:
        return f'{len(stamps_ns)} of the episode\'s {scenario.steps + 1} states'
    if len(stamps_ns) == 0:
        return 'no states'
    return ''


def episode_from_states(spec, stamps_ns, positions, efforts, diverged=False, reason='',
                        diverged_at=math.nan, **recorded):
    """The Episode of a recorded `joint_states` stream of `spec` (states 0 … n−1: stamps ns,
    positions (n, 3), efforts (n, 3)): e_k = q_d(t_k) − q_k, τ_k = the effort of state k+1,
    for k < K, or up to the last state when the episode diverged (its failing period started
    there). The stream must pass `states_problem`."""
    steps = len(stamps_ns) - 1 if diverged else spec.scenario.steps
    t = np.asarray(stamps_ns[:steps], dtype=np.int64) / 1e9
    q = np.asarray(positions)[:steps]
    e = reference_samples(t, spec.reference_table()) - q
    tau = np.asarray(efforts)[1:steps + 1]
    recorded.setdefault('genes', spec.controller.genes)
    return analysed(spec.scenario, t, e, tau, diverged, reason, diverged_at, q=q, **recorded)
