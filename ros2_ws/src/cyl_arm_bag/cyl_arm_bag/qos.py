"""QoS profiles as rosbag2 (metadata version 9) records them: lists of plain maps.

A profile is a dict with the keys, in order, `history, depth, reliability, durability,
deadline, lifespan, liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions`;
policies are strings (`keep_last`, `reliable`, `transient_local`, `automatic`, ...), durations
`{sec, nsec}` with `{sec: 9223372036, nsec: 854775807}` for infinity. Conversions to and from
rclpy's QoSProfile import rclpy only when called.
"""

from cyl_arm_bag import yaml_format


INFINITE = {'sec': 9223372036, 'nsec': 854775807}
_INFINITE_NS = 2**63 - 1

# rmw enum value -> rosbag2 string, in rmw's numbering.
HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all', 3: 'unknown'}
RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown',
               4: 'best_available'}
DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown',
              4: 'best_available'}
LIVELINESS = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 4: 'unknown',
              5: 'best_available'}


def _duration(nanoseconds):
    if nanoseconds >= _INFINITE_NS:
        return dict(INFINITE)
    return {'sec': nanoseconds // 10**9, 'nsec': nanoseconds % 10**9}


def _nanoseconds(duration):
    if duration['sec'] >= INFINITE['sec'] and duration['nsec'] >= INFINITE['nsec']:
        return _INFINITE_NS
    return duration['sec'] * 10**9 + duration['nsec']


def profile(history='keep_last', depth=10, reliability='reliable', durability='volatile',
            deadline=None, lifespan=None, liveliness='system_default',
            liveliness_lease_duration=None, avoid_ros_namespace_conventions=False):
    """A profile dict (defaults: rclcpp's default QoS, infinite durations)."""
    return {
        'history': history,
        'depth': int(depth),
        'reliability': reliability,
        'durability': durability,
        'deadline': dict(deadline or INFINITE),
        'lifespan': dict(lifespan or INFINITE),
        'liveliness': liveliness,
        'liveliness_lease_duration': dict(liveliness_lease_duration or INFINITE),
        'avoid_ros_namespace_conventions': bool(avoid_ros_namespace_conventions),
    }


def from_rclpy(qos):
    """Profile dict of an rclpy QoSProfile (e.g. a TopicEndpointInfo's `qos_profile`)."""
    return profile(
        history=HISTORY.get(int(qos.history), 'unknown'),
        depth=qos.depth,
        reliability=RELIABILITY.get(int(qos.reliability), 'unknown'),
        durability=DURABILITY.get(int(qos.durability), 'unknown'),
        deadline=_duration(qos.deadline.nanoseconds),
        lifespan=_duration(qos.lifespan.nanoseconds),
        liveliness=LIVELINESS.get(int(qos.liveliness), 'unknown'),
        liveliness_lease_duration=_duration(qos.liveliness_lease_duration.nanoseconds),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def _enum(table, name):
    for value, text in table.items():
        if text == name:
            return value
    raise ValueError(f"unknown QoS policy value '{name}'")


def to_rclpy(entry):
    """rclpy QoSProfile of a profile dict; unknown history becomes keep_last of the depth."""
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile

    history = entry.get('history', 'keep_last')
    if history in ('unknown', 'system_default'):
        history = 'keep_last'
    depth = int(entry.get('depth', 10)) or 10
    kwargs = {
        'history': _enum(HISTORY, history),
        'depth': depth,
        'reliability': _enum(RELIABILITY, entry.get('reliability', 'reliable')),
        'durability': _enum(DURABILITY, entry.get('durability', 'volatile')),
        'liveliness': _enum(LIVELINESS, entry.get('liveliness', 'system_default')),
        'avoid_ros_namespace_conventions': bool(
            entry.get('avoid_ros_namespace_conventions', False)),
    }
    for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
        nanoseconds = _nanoseconds(entry.get(key, INFINITE))
        if nanoseconds < _INFINITE_NS:
            kwargs[key] = Duration(nanoseconds=nanoseconds)
    return QoSProfile(**kwargs)


def request_for_offers(offers):
    """The profile a recorder requests to match all `offers` (rosbag2's adapt_request_to_offers).

    Reliable only if every publisher is reliable, transient_local only if every one is.
    """
    if not offers:
        return profile()
    reliable = all(o['reliability'] == 'reliable' for o in offers)
    transient_local = all(o['durability'] == 'transient_local' for o in offers)
    return profile(reliability='reliable' if reliable else 'best_effort',
                   durability='transient_local' if transient_local else 'volatile')


def offer_for_recorded(offers):
    """The profile a player offers (rosbag2's adapt_offer_to_recorded_offers).

    The recorded profile (history made keep_last 10) when all recorded publishers agree on the
    policies that affect compatibility; rclcpp's default QoS otherwise or if none was recorded.
    """
    if not offers:
        return profile()
    keys = ('reliability', 'durability', 'deadline', 'liveliness', 'liveliness_lease_duration')
    first = offers[0]
    if any(any(o[k] != first[k] for k in keys) for o in offers[1:]):
        return profile()
    chosen = dict(first)
    chosen['history'] = 'keep_last'
    chosen['depth'] = 10
    return chosen


def dumps(profiles):
    """The YAML string of a profile list, as rosbag2 stores it in MCAP channel metadata."""
    return yaml_format.dump(list(profiles))


def loads(text):
    """Profile list from the YAML of a channel's `offered_qos_profiles` ('' -> [])."""
    import yaml

    if not text or not text.strip():
        return []
    loaded = yaml.safe_load(text)
    return [normalize(entry) for entry in loaded or []]


def normalize(entry):
    """A profile dict from a parsed YAML map (tolerates the integer enums of version < 9)."""
    def policy(table, value):
        return table.get(value, 'unknown') if isinstance(value, int) else str(value)

    return profile(
        history=policy(HISTORY, entry.get('history', 'keep_last')),
        depth=entry.get('depth', 0),
        reliability=policy(RELIABILITY, entry.get('reliability', 'reliable')),
        durability=policy(DURABILITY, entry.get('durability', 'volatile')),
        deadline=entry.get('deadline'),
        lifespan=entry.get('lifespan'),
        liveliness=policy(LIVELINESS, entry.get('liveliness', 'system_default')),
        liveliness_lease_duration=entry.get('liveliness_lease_duration'),
        avoid_ros_namespace_conventions=entry.get('avoid_ros_namespace_conventions', False))
