"""The smc's parameters and the controller built from them.

`declare_smc_parameters` declares them on a node with their descriptors (ranges rclpy shows
and enforces); `Controller` is everything one control step needs, built whole from their
values and validated, so that a refused set of values leaves the running controller as it is.
"""

from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import ParameterDescriptor

from cyl_arm_interface.topics import JOINT_NAMES
from cyl_arm_model.dynamics import MODELS
from cyl_arm_model.dynamics import PlantParams
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.presets import config_from_parameters
from cyl_arm_smc.reference import reference_table
from cyl_arm_smc.reference import Sine
from cyl_arm_smc.reference import sine_parameters
from cyl_arm_smc.reference import sines_of_parameters
from cyl_arm_smc.reference_clock import joints_of
from cyl_arm_smc.reference_clock import TIME_ORIGINS
from cyl_arm_smc.reference_clock import timeout_of


DEFAULT_GENES = (20.0, 1.0, 20.0, 1.0, 20.0, 1.0, 50.0, 50.0, 50.0)  # conventional_smc
NOMINAL = ('m1', 'm2', 'm3', 'I1', 'g')
# Ranges rclpy shows (`ros2 param describe`) and enforces; the node's own checks add what a
# range cannot say (b > 0, a boundary layer φ of 0 meaning sign).
GAIN_RANGE = (0.0, 1e6)
SCALE_RANGE = (0.0, 1e9)
STATE_TIMEOUT_RANGE = (0.0, 3600.0)


def _range(low, high):
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


class Controller:
    """Everything one control step needs, built and validated from parameter values."""

    def __init__(self, values):
        self.config = config_from_parameters(values)
        self.reference = reference_table(sines_of_parameters(values))
        model = values['nominal.model']
        if model not in MODELS:
            raise ValueError(f'nominal.model must be one of {MODELS}, got {model!r}')
        nominal = PlantParams(*(float(values[f'nominal.{name}']) for name in NOMINAL),
                              model=model)
        self.nominal = nominal.as_array()
        self.publish_diagnostics = bool(values['publish_diagnostics'])
        self.genes = self.config.gene_array()
        self.settings = self.config.settings_array()
        self.joints = joints_of(values['joints'])
        self.state_timeout = timeout_of(values['state_timeout'])
        if values['time_origin'] not in TIME_ORIGINS:
            raise ValueError(f'time_origin must be one of {TIME_ORIGINS}, '
                             f"got {values['time_origin']!r}")
        self.time_origin = values['time_origin']


def declare_smc_parameters(node):
    """Declare the controller's parameters on `node` (the sim's defaults)."""
    declare = node.declare_parameter
    for name, value in zip(GENE_NAMES, DEFAULT_GENES):
        joint = (GENE_NAMES.index(name) // 2 + 1) if name.startswith('c') else int(name[-1])
        role = ('λ, switching gain (>= 0)' if name.startswith('lambda')
                else ('a, weight of e (>= 0)' if int(name[1]) % 2 else 'b, weight of ė (> 0)'))
        declare(name, value, ParameterDescriptor(
            description=f'Joint {joint} {role}', floating_point_range=_range(*GAIN_RANGE)))
    declare('law', 'smc', ParameterDescriptor(
        description="'smc' (sign, or sat with boundary_layer > 0) or 'fuzzy_smc'"))
    declare('boundary_layer', 0.0, ParameterDescriptor(
        description='Boundary layer φ of smc (0: sign)',
        floating_point_range=_range(*GAIN_RANGE)))
    declare('fuzzy.phi_s', 0.05, ParameterDescriptor(
        description='Fuzzy-SMC scale of s (> 0)', floating_point_range=_range(*SCALE_RANGE)))
    declare('fuzzy.phi_r', 500.0, ParameterDescriptor(
        description='Fuzzy-SMC scale of ṡ (> 0)', floating_point_range=_range(*SCALE_RANGE)))
    declare('torque_limit', [0.0, 0.0, 0.0], ParameterDescriptor(
        description='Per-joint |τ| limit [N·m, N, N] the command is saturated to; 0 = none'))
    for name, values in sine_parameters([Sine()] * 3).items():
        declare(name, values, ParameterDescriptor(
            description=f"Sine reference {name.removeprefix('reference.')} per joint "
                        '(q_d = A sin(2πft + φ) + offset)'))
    nominal = PlantParams()
    for name in NOMINAL:
        declare(f'nominal.{name}', getattr(nominal, name), ParameterDescriptor(
            description=f'Controller nominal model {name}'))
    declare('nominal.model', nominal.model, ParameterDescriptor(
        description="Controller nominal model: 'lagrange' (SPEC 1.1) or 'paper' (the "
        "printed matrices, SPEC 1.2; the plant's when the sim runs model 'paper')"))
    declare('publish_diagnostics', True, ParameterDescriptor(
        description='Publish smc/reference, smc/tracking_error, smc/sliding_surface'))
    declare('joints', list(JOINT_NAMES), ParameterDescriptor(
        description='The 3 joint names (base revolute, vertical prismatic, radial prismatic) '
        'read from joint_states by name, in the order of the command array', read_only=True))
    declare('time_origin', 'first_state', ParameterDescriptor(
        description="'first_state': the reference's t = 0 at the first state answered after "
        "a start, an activation or a stamp that goes back; 'stamp': t = the state's stamp"))
    declare('state_timeout', 0.0, ParameterDescriptor(
        description='s without a state after which zero effort is published once and the '
        'memory cleared (0: no watchdog)', floating_point_range=_range(*STATE_TIMEOUT_RANGE)))
