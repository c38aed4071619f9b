"""The `sim` node's parameters: their declaration (defaults from the named scenario) and the
SimConfig (cyl_arm_sim.simulator) they give."""

import math

from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor

from cyl_arm_interface.parameters import limits_of_parameter
from cyl_arm_interface.parameters import limits_parameter
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_sim.integrator import disturbance_row
from cyl_arm_sim.integrator import NO_DISTURBANCE
from cyl_arm_sim.plant_sets import set_plant
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_sim.simulator import SimConfig


MODES = ('lockstep', 'realtime')


def _range(low, high, step=0.0):
    return [FloatingPointRange(from_value=low, to_value=high, step=step)]


def declare_sim_parameters(node):
    """Declare the sim's parameters on `node`, their defaults the `scenario` parameter's."""
    node.declare_parameter('scenario', 'paper', ParameterDescriptor(
        description='Named scenario (config/scenarios.yaml) giving the defaults below',
        read_only=True))
    scenario = get_scenario(node.get_parameter('scenario').value)
    plant = scenario.plant_params()
    disturbance = scenario.disturbances[0] if scenario.disturbances else {}
    declare = node.declare_parameter
    declare('model', plant.model, ParameterDescriptor(
        description="Dynamic model: 'lagrange' (SPEC 1.1) or 'paper' (the printed "
        "matrices, SPEC 1.2: an episode that meets their singularity ends as diverged, "
        "singular_inertia)"))
    for name, unit in (('m1', 'kg'), ('m2', 'kg'), ('m3', 'kg'), ('I1', 'kg·m²')):
        declare(name, getattr(plant, name), ParameterDescriptor(
            description=f'Plant {name} ({unit})', floating_point_range=_range(1e-9, 1e6)))
    declare('g', plant.g, ParameterDescriptor(
        description='Gravity (m/s²)', floating_point_range=_range(0.0, 100.0)))
    declare('friction', list(plant.friction), ParameterDescriptor(
        description='Viscous friction Fv per joint [N·m·s/rad, N·s/m, N·s/m]'))
    declare('control_period', scenario.control_period, ParameterDescriptor(
        description='Control period Δ (s)', floating_point_range=_range(1e-6, 1.0)))
    declare('substeps', scenario.substeps, ParameterDescriptor(
        description='RK4 steps per control period',
        integer_range=[IntegerRange(from_value=1, to_value=1000, step=1)]))
    declare('duration', scenario.duration, ParameterDescriptor(
        description='Episode length T (s); lockstep stops there (0: never)',
        floating_point_range=_range(0.0, 1e6)))
    declare('actuation_delay', scenario.actuation_delay, ParameterDescriptor(
        description='lockstep: control periods between a state and the application of '
        'its command (SPEC 4.1; realtime: none added, the loop latency is the delay)',
        integer_range=[IntegerRange(from_value=0, to_value=1, step=1)]))
    declare('actuator_limit', limits_parameter(scenario.actuator_limit), ParameterDescriptor(
        description='|applied τ_i| limit per joint [N·m, N, N]; 0 = none'))
    declare('plant_seed', -1, ParameterDescriptor(
        description='Plant set seed S (SPEC 4.1); -1 = the plant of the parameters above. '
        'Plant plant_index of the set scales m2, m3, I1 above and replaces friction',
        integer_range=[IntegerRange(from_value=-1, to_value=2**31 - 1, step=1)]))
    declare('plant_index', 0, ParameterDescriptor(
        description='Plant j of the set plant_seed (0: the plant above, unchanged)',
        integer_range=[IntegerRange(from_value=0, to_value=2**31 - 1, step=1)]))
    declare('mode', 'realtime', ParameterDescriptor(
        description="'lockstep' (one command, one period) or 'realtime' (wall clock)"))
    declare('autostart', True, ParameterDescriptor(
        description='lockstep: publish the initial state at start (else wait for a reset)'))
    declare('publish_clock', False, ParameterDescriptor(
        description='Publish /clock with the simulated time', read_only=True))
    declare('markers_rate', 30.0, ParameterDescriptor(
        description='realtime: arm_markers (visualization_msgs/MarkerArray) per second of '
        'wall time (0: none); lockstep publishes none', floating_point_range=_range(0.0, 1000.0)))
    declare('initial_state', list(scenario.initial_state), ParameterDescriptor(
        description='Initial [q, q̇] (rad, m, m, rad/s, m/s, m/s)'))
    _declare_disturbance(node, disturbance)

def _declare_disturbance(node, disturbance):
    """The disturbance.* parameters, their defaults the scenario's first disturbance."""
    declare = node.declare_parameter
    declare('disturbance.shape', disturbance.get('shape', 'none'), ParameterDescriptor(
        description="External force f_ext: 'none', 'pulse', 'step' or 'sine'"))
    declare('disturbance.joint', int(disturbance.get('joint', 3)), ParameterDescriptor(
        description='Joint the disturbance acts on (1..3)',
        integer_range=[IntegerRange(from_value=1, to_value=3, step=1)]))
    for name, default, description in (
            ('magnitude', 0.0, 'Force (N) or torque (N·m)'),
            ('start', 0.0, 'Onset (s)'),
            ('duration', 0.0, 'Length (s); 0 = until the end for step/sine'),
            ('frequency', 0.0, 'Sine frequency (Hz)')):
        declare(f'disturbance.{name}', float(disturbance.get(name, default)),
                ParameterDescriptor(description=description))


def config_from_values(v):
    """The SimConfig of the parameter values `v` (name -> value); ValueError names the
    parameter at fault."""
    if v['mode'] not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {v['mode']!r}")
    friction = list(v['friction'])
    if len(friction) != 3:
        raise ValueError(f'friction needs 3 values, got {len(friction)}')
    plant = PlantParams(v['m1'], v['m2'], v['m3'], v['I1'], v['g'], tuple(friction),
                        v['model'])
    if v['plant_seed'] >= 0:
        plant = set_plant(v['plant_seed'], v['plant_index'], plant)
    actuator_limit = limits_of_parameter('actuator_limit', v['actuator_limit'])
    for name in ('control_period', 'duration', 'disturbance.magnitude',
                 'disturbance.start', 'disturbance.duration', 'disturbance.frequency'):
        if not math.isfinite(v[name]):
            raise ValueError(f'{name} must be finite, got {v[name]}')
    period_ns = int(round(v['control_period'] * 1e9))
    # A lockstep episode ends at T; realtime runs until stopped (someone is watching).
    steps = int(round(v['duration'] * 1e9 / period_ns)) if v['mode'] == 'lockstep' else 0
    if v['disturbance.shape'] == 'none':
        disturbances = NO_DISTURBANCE
    else:
        disturbances = disturbance_row(
            v['disturbance.joint'], v['disturbance.shape'], v['disturbance.magnitude'],
            v['disturbance.start'], v['disturbance.duration'],
            v['disturbance.frequency'])[None, :]
    initial_state = list(v['initial_state'])
    # Realtime adds no delay of its own: the loop's latency is the delay there.
    delay = v['actuation_delay'] if v['mode'] == 'lockstep' else 0
    return SimConfig(plant=plant, period_ns=period_ns, substeps=v['substeps'], steps=steps,
                     initial_state=tuple(initial_state), disturbances=disturbances,
                     actuation_delay=delay,
                     actuator_limit=actuator_limit)
