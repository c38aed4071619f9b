"""The controller presets of SPEC 2, read from the shipped parameter files in `config/`."""

import math

import yaml

from cyl_arm_interface.parameters import config_path
from cyl_arm_interface.parameters import limits_of_parameter
from cyl_arm_interface.parameters import limits_parameter
from cyl_arm_smc.laws import ControllerConfig
from cyl_arm_smc.laws import GENE_NAMES
from cyl_arm_smc.reference import sine_parameters


PRESETS = ('table2', 'conventional_smc', 'fuzzy_smc')


def parameters_from_file(path):
    """The ros__parameters of a ROS parameter file, flattened to dotted names.

    Takes the `/**` entry, else the only entry; raises ValueError naming the file otherwise.
    """
    with open(path) as stream:
        document = yaml.safe_load(stream)
    if not isinstance(document, dict) or not document:
        raise ValueError(f'{path}: not a ROS parameter file (expected node: ros__parameters)')
    entry = document.get('/**') or (next(iter(document.values())) if len(document) == 1
                                    else None)
    if not isinstance(entry, dict) or 'ros__parameters' not in entry:
        raise ValueError(f'{path}: no `/**: ros__parameters:` entry')
    flat = {}

    def walk(prefix, table):
        for key, value in table.items():
            if isinstance(value, dict):
                walk(f'{prefix}{key}.', value)
            else:
                flat[prefix + key] = value
    walk('', entry['ros__parameters'])
    return flat


NO_TORQUE_LIMIT = (math.inf, math.inf, math.inf)


def config_from_parameters(values, source=None):
    """ControllerConfig from flat parameter values (gains, law, boundary layer, fuzzy,
    torque_limit); errors name `source` (a file) when given."""
    where = f'{source}: ' if source else ''
    missing = [name for name in GENE_NAMES if name not in values]
    if missing:
        raise ValueError(f'{where}missing {", ".join(missing)}')
    genes = []
    for name in GENE_NAMES:
        try:
            genes.append(float(values[name]))
        except (TypeError, ValueError):
            raise ValueError(f'{where}{name} must be a number, '
                             f'got {values[name]!r}') from None
    try:
        torque_limit = limits_of_parameter('torque_limit', values.get('torque_limit', (0.0,) * 3))
    except ValueError as error:
        raise ValueError(f'{where}{error}') from None
    return ControllerConfig(
        genes=tuple(genes), law=values.get('law', 'smc'),
        boundary_layer=float(values.get('boundary_layer', 0.0)),
        phi_s=float(values.get('fuzzy.phi_s', 0.05)),
        phi_r=float(values.get('fuzzy.phi_r', 500.0)), torque_limit=torque_limit)


def load_preset(name):
    if name not in PRESETS:
        raise ValueError(f'unknown preset {name!r}; known: {", ".join(PRESETS)}')
    path = config_path(f'{name}.yaml', package='cyl_arm_smc')
    return config_from_parameters(parameters_from_file(path), source=path)


def write_parameter_file(path, config, comment='', reference=None):
    """A parameter file that `smc --ros-args --params-file` loads as is; with `reference`
    (three Sine trajectories) also the smc's reference.* parameters."""
    parameters = {'law': config.law, 'boundary_layer': config.boundary_layer}
    parameters.update({name: value for name, value in zip(GENE_NAMES, config.genes)})
    if config.law == 'fuzzy_smc':
        parameters['fuzzy'] = {'phi_s': config.phi_s, 'phi_r': config.phi_r}
    if config.torque_limit != NO_TORQUE_LIMIT:  # what the gains were tuned or chosen under
        parameters['torque_limit'] = limits_parameter(config.torque_limit)
    if reference is not None:
        parameters['reference'] = {name.removeprefix('reference.'): values
                                   for name, values in sine_parameters(reference).items()}
    text = ''.join(f'# {line}\n' for line in comment.splitlines())
    text += yaml.safe_dump({'/**': {'ros__parameters': parameters}}, sort_keys=False)
    with open(path, 'w') as stream:
        stream.write(text)
