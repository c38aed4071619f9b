"""An EpisodeSpec (cyl_arm_ga.episodes.episode) as the parameters of the worker's nodes: what the
`smc` needs (controller, torque limit, reference, nominal model) and what the `sim` needs
(plant, sampling, length, initial state, disturbance, actuator), each sent in one atomic call
by the episode runner (cyl_arm_ga.workers.episode_runner)."""


from rcl_interfaces.msg import Parameter
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue

from cyl_arm_interface.parameters import limits_parameter
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.reference import Sine
from cyl_arm_smc.reference import sine_parameters


NOMINAL_FIELDS = ('m1', 'm2', 'm3', 'I1', 'g')


def parameter(name, value):
    if isinstance(value, (list, tuple)):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                           double_array_value=[float(x) for x in value])
    elif isinstance(value, int) and not isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
    elif isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    return Parameter(name=name, value=v)


def smc_values(spec, publish_diagnostics=False, gains=True):
    """The smc parameters of an EpisodeSpec: the controller (without its gains, law and
    scales when `gains` is false: the smc keeps its own), the reference and the nominal
    model. The smc follows sine references only (its reference.* parameters)."""
    if not all(isinstance(joint, Sine) for joint in spec.reference):
        raise ValueError('the smc node follows sine references only (reference.amplitude, '
                         f'.frequency, .phase, .offset), got {spec.reference}')
    config = spec.controller
    values = dict(zip(GENE_NAMES, config.genes)) if gains else {}
    if gains:
        values.update({'law': config.law, 'boundary_layer': config.boundary_layer,
                       'fuzzy.phi_s': config.phi_s, 'fuzzy.phi_r': config.phi_r})
    values['torque_limit'] = limits_parameter(config.torque_limit)
    values.update(sine_parameters(spec.reference))
    values.update({f'nominal.{name}': getattr(spec.nominal, name) for name in NOMINAL_FIELDS})
    values['nominal.model'] = spec.nominal.model
    values['publish_diagnostics'] = publish_diagnostics
    return values


def controller_parameters(spec, publish_diagnostics=False, gains=True):
    """smc_values as the Parameters of one atomic call."""
    return [parameter(name, value)
            for name, value in smc_values(spec, publish_diagnostics, gains).items()]


def sim_values(spec):
    """The sim parameters of an EpisodeSpec: the plant, the scenario's sampling, length,
    initial state and disturbance, and its actuator (delay, limits). The sim takes one
    disturbance."""
    scenario, plant = spec.scenario, spec.plant
    if len(scenario.disturbances) > 1:
        raise ValueError(f'{scenario.name}: the sim node takes one disturbance, the scenario '
                         f'has {len(scenario.disturbances)}')
    disturbance = dict(scenario.disturbances[0]) if scenario.disturbances else {}
    values = {'model': plant.model, 'm1': plant.m1, 'm2': plant.m2, 'm3': plant.m3,
              'I1': plant.I1, 'g': plant.g, 'friction': list(plant.friction),
              'plant_seed': -1, 'control_period': scenario.control_period,
              'substeps': int(scenario.substeps), 'duration': scenario.duration,
              'initial_state': list(scenario.initial_state),
              'actuation_delay': int(scenario.actuation_delay),
              'actuator_limit': limits_parameter(scenario.actuator_limit),
              'disturbance.shape': disturbance.get('shape', 'none'),
              'disturbance.joint': int(disturbance.get('joint', 3))}
    for name in ('magnitude', 'start', 'duration', 'frequency'):
        values[f'disturbance.{name}'] = float(disturbance.get(name, 0.0))
    return values
