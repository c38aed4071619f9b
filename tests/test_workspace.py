"""The workspace as a user meets it: colcon sees three ament_python packages, `ros2 pkg`
and `ros2 run` find their executables, and the packages' manifests parse under catkin_pkg."""

import os
import subprocess

from catkin_pkg.package import parse_package
import pytest


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = {'cyl_arm_sim': {'sim'}, 'cyl_arm_smc': {'smc'},
            'cyl_arm_ga': {'optimizer', 'evaluate', 'compare', 'realtime_check'}}


def run(*cmd, timeout=60, **kwargs):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kwargs)


def test_colcon_lists_three_ament_python_packages():
    result = run('colcon', 'list', cwd=os.path.join(ROOT, 'ros2_ws'))
    assert result.returncode == 0, result.stderr
    listed = {line.split()[0]: line.split()[-1] for line in result.stdout.splitlines()}
    assert listed == {name: '(ros.ament_python)' for name in PACKAGES}


@pytest.mark.parametrize('package', sorted(PACKAGES))
def test_manifest_parses_with_a_valid_maintainer(package):
    manifest = parse_package(os.path.join(ROOT, 'ros2_ws', 'src', package, 'package.xml'))
    assert manifest.package_format == 3
    assert manifest.get_build_type() == 'ament_python'
    assert all('@' in m.email for m in manifest.maintainers)


def test_dependencies_point_down_the_stack_only():
    depends = {}
    for package in PACKAGES:
        manifest = parse_package(os.path.join(ROOT, 'ros2_ws', 'src', package, 'package.xml'))
        depends[package] = {d.name for d in manifest.exec_depends}
    assert not depends['cyl_arm_sim'] & {'cyl_arm_smc', 'cyl_arm_ga'}
    assert 'cyl_arm_ga' not in depends['cyl_arm_smc']
    assert 'cyl_arm_sim' in depends['cyl_arm_smc']
    assert {'cyl_arm_sim', 'cyl_arm_smc'} <= depends['cyl_arm_ga']


def test_ros2_pkg_executables_lists_every_executable():
    result = run('ros2', 'pkg', 'executables')
    assert result.returncode == 0, result.stderr
    found = {}
    for line in result.stdout.splitlines():
        package, executable = line.split()
        found.setdefault(package, set()).add(executable)
    for package, executables in PACKAGES.items():
        assert found.get(package) == executables


def test_ros2_run_passes_arguments_and_exit_code():
    good = run('ros2', 'run', 'cyl_arm_ga', 'evaluate', '--scenario', '1khz_quick',
               '--preset', 'conventional_smc', timeout=120)
    assert good.returncode == 0, good.stderr
    assert '"scenario": "1khz_quick"' in good.stdout
    bad = run('ros2', 'run', 'cyl_arm_ga', 'evaluate', '--gains', '1,2,3')
    assert bad.returncode == 2
    assert '--gains needs 9 values' in bad.stderr
    assert '[ros2run]: Process exited with failure 2' in bad.stdout


def test_ros2_run_unknown_package_or_executable():
    unknown_package = run('ros2', 'run', 'no_such_package', 'sim')
    assert unknown_package.returncode == 1
    assert "Package 'no_such_package' not found" in unknown_package.stderr
    unknown_executable = run('ros2', 'run', 'cyl_arm_sim', 'no_such_executable')
    assert unknown_executable.returncode == 1
    assert 'No executable found' in unknown_executable.stderr


def test_shipped_configuration_is_installed():
    prefix = run('ros2', 'pkg', 'prefix', '--share', 'cyl_arm_smc').stdout.strip()
    for preset in ('table2', 'conventional_smc', 'fuzzy_smc'):
        assert os.path.isfile(os.path.join(prefix, 'config', f'{preset}.yaml'))
    share = run('ros2', 'pkg', 'prefix', '--share', 'cyl_arm_sim').stdout.strip()
    assert os.path.isfile(os.path.join(share, 'config', 'scenarios.yaml'))
