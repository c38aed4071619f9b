"""The numerical cores are ROS-free (STYLE.md, "Numerical cores"): importing and running them
in a fresh interpreter loads no rclpy, no message package and no plotting library.

A system test (it imports the cores of every package), so it lives above the packages."""

import json
import os
import subprocess
import sys

import pytest

import cyl_arm_ga
import cyl_arm_interface
import cyl_arm_model
import cyl_arm_sim
import cyl_arm_smc


CORES = ('cyl_arm_model.dynamics', 'cyl_arm_interface.wire', 'cyl_arm_interface.parameters',
         'cyl_arm_sim.integrator', 'cyl_arm_sim.scenarios', 'cyl_arm_smc.reference',
         'cyl_arm_smc.laws', 'cyl_arm_ga.episodes.metrics', 'cyl_arm_ga.episodes.twin',
         'cyl_arm_ga.episodes.episode', 'cyl_arm_ga.tuning.problems')

# Imports every core, optionally runs a short episode through them (numba compiles or loads
# from its cache lazily, so the call paths are exercised too), then lists the forbidden
# modules that are loaded.
IMPORT = """
import importlib, json, sys
for name in {cores!r}:
    importlib.import_module(name)
"""
EPISODE = """
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.scenarios import Scenario, get_scenario
get_scenario('paper')
twin = Twin(Scenario(name='short', control_period=1e-3, substeps=1, duration=0.01))
twin.episode([20.0, 1.0] * 3 + [50.0] * 3)
twin.fitness([[20.0, 1.0] * 3 + [50.0] * 3])
"""
REPORT = """
forbidden = sorted(m for m in sys.modules
                   if m.split('.')[0] in ('rclpy', 'matplotlib', 'rosidl_runtime_py')
                   or any(part.endswith('_msgs') for part in m.split('.')))
print(json.dumps(forbidden))
"""


def package_roots():
    """Where the cores are imported from in this session (install space or source tree)."""
    roots = [os.path.dirname(os.path.dirname(package.__file__))
             for package in (cyl_arm_model, cyl_arm_interface, cyl_arm_sim, cyl_arm_smc,
                             cyl_arm_ga)]
    return os.pathsep.join(roots + [os.environ.get('PYTHONPATH', '')])


def forbidden_modules(*body):
    program = IMPORT.format(cores=CORES) + ''.join(body) + REPORT
    env = dict(os.environ, PYTHONPATH=package_roots())
    # Generous timeout: on a cold numba cache the episode compiles every kernel.
    result = subprocess.run([sys.executable, '-c', program], env=env, capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_cores_import_no_ros_and_no_plotting():
    assert forbidden_modules(EPISODE) == []


def test_the_check_sees_ros_modules_when_they_are_loaded():
    """Control experiment: the same check, with ROS imported after the cores, reports it."""
    pytest.importorskip('rclpy')
    pytest.importorskip('std_msgs.msg')
    found = forbidden_modules('import rclpy\nimport std_msgs.msg\n')
    assert 'rclpy' in found and 'std_msgs' in found and 'std_msgs.msg' in found
