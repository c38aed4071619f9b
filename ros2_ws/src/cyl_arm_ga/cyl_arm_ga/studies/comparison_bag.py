"""The comparison's bag: what `compare` records, and the episodes read back from it.

`compare` records every episode's worker topics (joint_states, effort commands, smc/reference,
smc/tracking_error, smc/sliding_surface, sim/status) with the bag Recorder, plus its own
std_msgs/String JSON messages:

    /compare/run          one per run: command, date, machine, scenarios, controllers
    /compare/episode      one per episode (log time = its first state's receive time):
                          controller, scenario, namespace, gains, law, fitness, divergence,
                          the live metrics and the ROS-vs-twin check
    /compare/ga_history   one per GA run: its per-generation rows and result
    /compare/robustness, /compare/tradeoff   the twin studies' results
    /compare/paper_model  the printed model's singularity (twin, comparison.paper_model_study)

An episode is found again from its marker: the worker's joint_states stream is cut where a
state stamped t = 0 starts an episode (a reset), and the segment that starts closest to the
marker's start time is the episode. Its metrics are computed from those states by the
analysis the live episode used (episode.episode_from_states, on the EpisodeSpec of the
marker: its scenario, controller and reference, SPEC 2's when the marker names none), so a
report redrawn from the bag has the same numbers to the last bit.
"""

from dataclasses import asdict
from dataclasses import dataclass
import json
import math
import os

import numpy as np

from cyl_arm_bag import BagReader
from cyl_arm_ga.episodes.episode import Episode
from cyl_arm_ga.episodes.episode import episode_from_states
from cyl_arm_ga.episodes.episode import EpisodeSpec
from cyl_arm_ga.episodes.episode import PAPER_REFERENCE
from cyl_arm_ga.episodes.episode import stamp_ns
from cyl_arm_ga.episodes.episode import states_problem
from cyl_arm_ga.episodes.metrics import METRICS
from cyl_arm_ga.episodes.metrics import relative_difference
from cyl_arm_ga.strict_json import json_safe
from cyl_arm_interface.topics import JOINT_STATES
from cyl_arm_interface.topics import SMC_REFERENCE
from cyl_arm_interface.topics import SMC_SLIDING_SURFACE
from cyl_arm_interface.topics import SMC_TRACKING_ERROR
from cyl_arm_sim.scenarios import Scenario
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.reference import Sine


RUN_TOPIC = '/compare/run'
EPISODE_TOPIC = '/compare/episode'
GA_TOPIC = '/compare/ga_history'
STUDY_TOPICS = {'robustness': '/compare/robustness', 'tradeoff': '/compare/tradeoff',
                'deployment': '/compare/deployment',
                'paper_model': '/compare/paper_model'}
DIAGNOSTIC_TOPICS = {'reference': SMC_REFERENCE, 'error': SMC_TRACKING_ERROR,
                     'surface': SMC_SLIDING_SURFACE}
# Episodes are found by when their messages were published (the writers' source times, one
# host's clock): a starved recorder may receive several episodes' states in one burst, and
# matched by receive time an episode was once given the 3 states of the one before it.
# An episode's first state is published this soon after its marker's start (the reset).
MATCH_TOLERANCE_NS = 200_000_000
# The smc publishes an episode's diagnostics after its first state; a little slack for
# two processes' reads of the clock.
JITTER_NS = 1_000_000


def scenario_record(scenario):
    """The scenario as a JSON object (so that a bag is read back without scenarios.yaml)."""
    return json_safe(asdict(scenario))


def scenario_from_record(record):
    values = dict(record)
    for key in ('friction', 'torque_limit', 'initial_state', 'actuator_limit'):
        if values.get(key) is not None:
            values[key] = tuple(math.inf if v is None else float(v) for v in values[key])
    values['disturbances'] = tuple(values.get('disturbances') or ())
    values['plant_scale'] = dict(values.get('plant_scale') or {})
    return Scenario(**values)


@dataclass
class Comparison:
    """Everything a report is drawn from; `episodes` are episode.Episode, each with its
    marker, scenario and controller."""

    runs: list
    episodes: list
    ga_histories: list
    studies: dict
    bags: list


def bag_path(path):
    """A bag directory given itself, or a report directory holding `bag/`."""
    path = os.fspath(path)
    if os.path.isdir(os.path.join(path, 'bag')) and not os.path.isfile(
            os.path.join(path, 'metadata.yaml')):
        return os.path.join(path, 'bag')
    return path


def _segments(messages):
    """Cut a [(publish_time, raw)] stream where a state stamped 0 starts an episode, as
    RosEpisodeRunner does: a stamp 0 starts anew (a reset), and a resent state (the stamp
    just seen: the lockstep sim repeats a state whose command is overdue) is dropped."""
    segments = []
    for publish_time, raw in messages:
        stamp = stamp_ns(raw)
        if segments and segments[-1] and stamp == stamp_ns(segments[-1][-1][1]):
            continue  # a state published again (its command was overdue), its stamp 0 too
        if stamp == 0 or not segments:
            segments.append([])
        segments[-1].append((publish_time, raw))
    return segments


def _closest(segments, start_ns, tolerance_ns):
    """The segment that starts closest to `start_ns`, if within `tolerance_ns`."""
    if not segments:
        return None
    best = min(segments, key=lambda s: abs(s[0][0] - start_ns))
    return best if abs(best[0][0] - start_ns) <= tolerance_ns else None


def _within(segments, start_ns, end_ns):
    """The first segment that starts in [start_ns, end_ns): the smc's diagnostics of the
    episode whose states started at start_ns, before the next episode's."""
    return next((s for s in segments if start_ns <= s[0][0] < end_ns), None)


def _decode(segment, fields=('position',)):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    messages = [deserialize_message(raw, JointState) for _, raw in segment]
    stamps = np.array([stamp_ns(raw) for _, raw in segment], dtype=np.int64)
    return stamps, [np.array([getattr(m, f) for m in messages], dtype=float).reshape(-1, 3)
                    for f in fields]


def marker_spec(marker, scenario):
    """The EpisodeSpec of an episode marker: its scenario, gains, law and scales, and its
    reference (a list of sine parameter dicts; none: SPEC 2's)."""
    controller = ControllerConfig(
        genes=tuple(marker['gains'].values()), law=marker.get('law', 'smc'),
        boundary_layer=marker.get('boundary_layer', 0.0), phi_s=marker.get('phi_s', 0.05),
        phi_r=marker.get('phi_r', 500.0))
    reference = marker.get('reference')
    return EpisodeSpec(scenario, controller, reference=PAPER_REFERENCE if reference is None
                       else tuple(Sine(**joint) for joint in reference))


def episode_from_segment(marker, scenario, segment, signals=None):
    """The Episode of `marker` from its recorded joint_states segment: its divergence as the
    marker reports it, its metrics from the states (none for a diverged episode, whose row
    shows its divergence, or for an incomplete recording)."""
    stamps, (positions, efforts) = _decode(segment, ('position', 'effort'))
    spec = marker_spec(marker, scenario)
    diverged = bool(marker['diverged'])
    problem = states_problem(spec, stamps, diverged)
    recorded = {'marker': marker, 'controller': marker['controller'],
                'genes': tuple(marker['gains'].values()), 'signals': signals or {}}
    if problem:
        return Episode(metrics={}, diverged=diverged, reason=marker.get('reason', ''),
                       diverged_at=marker.get('diverged_at'), steps=max(len(stamps) - 1, 0),
                       t=stamps[:-1] / 1e9, q=positions[:-1], tau=efforts[1:],
                       scenario=scenario, problems=[f'recorded {problem}'], **recorded)
    # As the live episode (RosEpisodeRunner.result): the one analysis of a stream.
    episode = episode_from_states(spec, stamps, positions, efforts, diverged,
                                  marker.get('reason', ''), marker.get('diverged_at'),
                                  **recorded)
    live = marker.get('metrics') or {}
    if diverged:
        episode.metrics = {}
    elif live:
        episode.live_difference = max(relative_difference(episode.metrics[m], live[m])
                                       for m in METRICS if live.get(m) is not None)
    return episode


def read_comparison(paths):
    """All episodes, GA histories and studies of the `compare` bags at `paths`."""
    runs, episodes, histories, studies, bags = [], [], [], {}, []
    for path in paths:
        path = bag_path(path)
        bags.append(os.path.normpath(path))
        streams = {}
        for message in BagReader(path).messages():
            streams.setdefault(message.topic, []).append((message.publish_time, message.data))
        text = {topic: [_string(raw) for _, raw in streams.get(topic, [])]
                for topic in (RUN_TOPIC, EPISODE_TOPIC, GA_TOPIC, *STUDY_TOPICS.values())}
        if not text[EPISODE_TOPIC]:
            raise ValueError(f'{path}: no {EPISODE_TOPIC} messages (not a compare bag)')
        runs += text[RUN_TOPIC]
        histories += text[GA_TOPIC]
        for name, topic in STUDY_TOPICS.items():
            if text[topic]:
                studies[name] = text[topic][-1]
        segments = {}
        for marker in sorted(text[EPISODE_TOPIC], key=lambda m: m['episode']):
            ns = marker['namespace']
            if ns not in segments:
                segments[ns] = {key: _segments(streams.get(f'{ns}/{topic}', []))
                                for key, topic in (('states', JOINT_STATES),
                                                   *DIAGNOSTIC_TOPICS.items())}
            scenario = scenario_from_record(marker['scenario_config'])
            starts = [s[0][0] for s in segments[ns]['states']]
            states = _closest(segments[ns]['states'], marker['start_time_ns'],
                              MATCH_TOLERANCE_NS)
            if states is None:
                raise ValueError(f'{path}: no {ns}/joint_states for episode '
                                 f'{marker["episode"]} ({marker["controller"]})')
            later = [t for t in starts if t > states[0][0]]
            window = (states[0][0] - JITTER_NS, (min(later) if later else 2 ** 63) - JITTER_NS)
            signals = {}
            for key in DIAGNOSTIC_TOPICS:
                segment = _within(segments[ns][key], *window)
                if segment is not None:
                    stamps, (values,) = _decode(segment)
                    signals[key] = (stamps / 1e9, values)
            episodes.append(episode_from_segment(marker, scenario, states, signals))
    return Comparison(runs=runs, episodes=episodes, ga_histories=histories, studies=studies,
                      bags=bags)


def _string(raw):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import String
    return json.loads(deserialize_message(raw, String).data)
