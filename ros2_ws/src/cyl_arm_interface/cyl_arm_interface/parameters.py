"""How the nodes' parameters are spelled and where their parameter files are found.

Per-joint limits are `inf` (none) in the cores and 0 in a ROS parameter or parameter file,
where a double array cannot hold inf; both spellings are converted here. A package's
shipped files (presets, scenarios) live in its `config/` folder, installed as
`share/<package>/config/`.
"""

import math
import os


def config_path(filename, package):
    """`share/<package>/config/<filename>` when installed, else the source tree's copy."""
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    source = os.path.join(os.path.dirname(here), package, 'config', filename)
    try:
        from ament_index_python.packages import get_package_share_directory
        installed = os.path.join(get_package_share_directory(package), 'config', filename)
        if os.path.isfile(installed):
            return installed
    except (ImportError, LookupError, ValueError):
        pass
    return source


def limits_parameter(limits):
    """Per-joint limits (inf: none) as the nodes' parameters and parameter files spell
    them: 0 for none."""
    return [float(v) if math.isfinite(v) else 0.0 for v in limits]


def limits_of_parameter(name, values):
    """Per-joint limits (inf: none) of a parameter `name` spelled as limits_parameter."""
    problem = f'{name} needs 3 finite values >= 0 (0: none), got'
    try:
        limits = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ValueError(f'{problem} {values!r}') from None
    if len(limits) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in limits):
        raise ValueError(f'{problem} {limits}')
    return tuple(v if v > 0.0 else math.inf for v in limits)
