"""The workspace as a user meets it: colcon sees its six ament_python packages, `ros2 pkg`
and `ros2 run` find their executables, and the packages' manifests parse under catkin_pkg.

And its layering, read from the source: no package imports one above it or beside it (no node
package imports another), in production code and tests alike, each manifest names the project
packages its code imports, and the generic `ros2` command imports nothing of the
application."""

import ast
import os
import subprocess
import textwrap
import tomllib

from catkin_pkg.package import parse_package
import pytest


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGES = {'cyl_arm_model': set(), 'cyl_arm_interface': set(),
            'cyl_arm_bag': set(), 'cyl_arm_sim': {'sim', 'arm_view'},
            'cyl_arm_smc': {'smc', 'smc_managed'},
            'cyl_arm_ga': {'optimizer', 'evaluate', 'compare', 'realtime_check',
                           'worker', 'pair'}}


# The stack, bottom up. A package imports only packages on a lower layer: at the bottom the
# arm's dynamics (what the plant and the controller's nominal model both compute) and the ROS
# interface (names, QoS, status formats, wire format, node runner); on them the node packages,
# the bag library, the plant and the controller, on one layer so that none imports another
# (the bag depends on nothing of the project at all); the GA on all of them. tests/ and
# bench/ stand above every package.
LAYERS = {'cyl_arm_model': 0, 'cyl_arm_interface': 0,
          'cyl_arm_bag': 1, 'cyl_arm_sim': 1, 'cyl_arm_smc': 1, 'cyl_arm_ga': 2}
NODE_PACKAGES = ('cyl_arm_bag', 'cyl_arm_sim', 'cyl_arm_smc')
# The generic `ros2` command (tools/ros2cli) may use the bag library, nothing else.
TOOL = 'cyl_arm_ros2'
TOOL_MAY_IMPORT = {'cyl_arm_bag'}


def imported_top_levels(source):
    """The top-level names a module imports anywhere (functions too), including
    `importlib.import_module('x')` and `__import__('x')` with a literal name."""
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.add(node.module.split('.')[0])
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and getattr(node.func, 'attr', getattr(node.func, 'id', None))
              in ('import_module', '__import__')):
            names.add(node.args[0].value.split('.')[0])
    return names


def layer_violations(root):
    """(file, imported package) for every import that points up the stack or sideways."""
    owners = [(os.path.join('ros2_ws', 'src', package), package) for package in LAYERS]
    owners.append((os.path.join('tools', 'ros2cli'), TOOL))
    violations = set()
    for directory, owner in owners:
        for base, dirs, files in os.walk(os.path.join(root, directory)):
            dirs[:] = [d for d in dirs if d not in ('build', 'install', 'log', '__pycache__')]
            for name in (f for f in files if f.endswith('.py')):
                path = os.path.join(base, name)
                with open(path, encoding='utf-8') as stream:
                    imported = imported_top_levels(stream.read()) - {owner}
                if owner == TOOL:
                    bad = imported & (set(LAYERS) - TOOL_MAY_IMPORT)
                else:
                    bad = {p for p in imported & set(LAYERS) if LAYERS[p] >= LAYERS[owner]}
                bad |= imported & ({TOOL} if owner != TOOL else set())
                violations.update((os.path.relpath(path, root), p) for p in bad)
    return violations


def production_imports(root, package):
    """The top-level names a package's production modules import (its test/ folder aside)."""
    names = set()
    directory = os.path.join(root, 'ros2_ws', 'src', package, package)
    for base, dirs, files in os.walk(directory):
        dirs[:] = [d for d in dirs if d != '__pycache__']
        for name in (f for f in files if f.endswith('.py')):
            with open(os.path.join(base, name), encoding='utf-8') as stream:
                names |= imported_top_levels(stream.read())
    return names


def imported_modules(source):
    """The dotted names a module imports anywhere: `import a.b` gives a.b, `from a.b import c`
    gives a.b and a.b.c (c may be a module)."""
    names = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            names.add(node.module)
            names.update(f'{node.module}.{alias.name}' for alias in node.names)
    return names


STUDIES = 'cyl_arm_ga.studies'


def studies_imports(root):
    """The production modules of cyl_arm_ga outside studies/ and commands/ that import
    cyl_arm_ga.studies: the GA, the episodes, the workers and the tuning stand below the
    studies; the executables (commands/) stand above them."""
    package = os.path.join(root, 'ros2_ws', 'src', 'cyl_arm_ga', 'cyl_arm_ga')
    found = set()
    for base, dirs, files in os.walk(package):
        dirs[:] = [d for d in dirs if d not in ('studies', 'commands', '__pycache__')]
        for name in (f for f in files if f.endswith('.py')):
            path = os.path.join(base, name)
            with open(path, encoding='utf-8') as stream:
                imported = imported_modules(stream.read())
            if any(m == STUDIES or m.startswith(STUDIES + '.') for m in imported):
                found.add(os.path.relpath(path, root))
    return found


# STYLE.md: functions <= 60 lines (from `def` to their last line), modules <= 400 lines.
MAX_FUNCTION_LINES = 60
MAX_MODULE_LINES = 400


def oversized(root):
    """(file, what, lines) of every production module over MAX_MODULE_LINES and function over
    MAX_FUNCTION_LINES, in the packages and tools/ros2cli (their test/ folders excepted)."""
    found = set()
    for directory in (os.path.join(root, 'ros2_ws', 'src'),
                      os.path.join(root, 'tools', 'ros2cli')):
        for base, dirs, files in os.walk(directory):
            dirs[:] = [d for d in dirs if d not in ('test', 'build', 'install', 'log',
                                                    '__pycache__')]
            for name in (f for f in files if f.endswith('.py')):
                path = os.path.join(base, name)
                with open(path, encoding='utf-8') as stream:
                    source = stream.read()
                relative = os.path.relpath(path, root)
                if len(source.splitlines()) > MAX_MODULE_LINES:
                    found.add((relative, 'module', len(source.splitlines())))
                for node in ast.walk(ast.parse(source)):
                    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                        length = node.end_lineno - node.lineno + 1
                        if length > MAX_FUNCTION_LINES:
                            found.add((relative, node.name, length))
    return found


def run(*cmd, timeout=60, **kwargs):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kwargs)


def test_colcon_lists_every_package_as_ament_python():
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
    project = set(PACKAGES)
    for package in ('cyl_arm_model', 'cyl_arm_interface', 'cyl_arm_bag'):
        assert not depends[package] & project, package
    for package in ('cyl_arm_sim', 'cyl_arm_smc'):
        assert depends[package] & project == {'cyl_arm_model', 'cyl_arm_interface'}, package
    assert project - {'cyl_arm_ga'} <= depends['cyl_arm_ga']


def test_each_manifest_names_the_project_packages_its_code_imports():
    missing = {}
    for package in PACKAGES:
        manifest = parse_package(os.path.join(ROOT, 'ros2_ws', 'src', package, 'package.xml'))
        listed = {d.name for d in manifest.exec_depends}
        unlisted = production_imports(ROOT, package) & set(PACKAGES) - {package} - listed
        if unlisted:
            missing[package] = sorted(unlisted)
    assert not missing, f'imported but not in package.xml <exec_depend>: {missing}'


def test_node_packages_share_a_layer_so_that_none_imports_another():
    """The layer check forbids sideways imports: the node packages on one layer is what keeps
    the controller from learning its interface or its model from the plant."""
    assert len({LAYERS[package] for package in NODE_PACKAGES}) == 1
    assert all(LAYERS[package] > LAYERS[base] for package in NODE_PACKAGES
               for base in ('cyl_arm_model', 'cyl_arm_interface'))


def test_every_package_s_tests_are_collected_by_the_suite():
    with open(os.path.join(ROOT, 'pyproject.toml'), 'rb') as stream:
        testpaths = tomllib.load(stream)['tool']['pytest']['ini_options']['testpaths']
    for package in PACKAGES:
        assert f'ros2_ws/src/{package}/test' in testpaths, package


def test_every_package_has_a_place_in_the_stack():
    assert set(LAYERS) == set(PACKAGES)


def test_every_package_has_a_readme_and_a_line_in_the_docs_source_layout():
    with open(os.path.join(ROOT, 'docs', 'README.md'), encoding='utf-8') as stream:
        readme = stream.read()
    layout = readme[readme.index('\n## Source layout\n'):]
    layout = layout[:layout.index('\n## ', 1)]
    for package in PACKAGES:
        assert os.path.isfile(os.path.join(ROOT, 'ros2_ws', 'src', package, 'README.md')), package
        assert f'ros2_ws/src/{package}/{package}' in layout, package


def test_no_package_imports_one_above_or_beside_it_and_ros2_imports_no_application():
    violations = layer_violations(ROOT)  # a test that needs a higher package lives there
    assert not violations, 'imports up or across the stack: ' + ', '.join(
        f'{path} imports {package}' for path, package in sorted(violations))


def test_the_layer_check_reports_upward_sideways_and_tool_imports(tmp_path):
    """Control experiment on a synthetic tree: each kind of violation is found (a node package
    importing another, the controller's code or tests the plant's, the interface or the model
    anything of the project), a downward import and a package's import of itself are not."""
    files = {
        'ros2_ws/src/cyl_arm_sim/test/test_up.py': 'from cyl_arm_ga.episodes.twin import Twin\n',
        'ros2_ws/src/cyl_arm_sim/cyl_arm_sim/side.py': 'import cyl_arm_bag\n',
        'ros2_ws/src/cyl_arm_bag/cyl_arm_bag/late.py': textwrap.dedent("""\
            import importlib
            def load():
                return importlib.import_module('cyl_arm_smc.laws')
            """),
        'ros2_ws/src/cyl_arm_smc/cyl_arm_smc/down.py': 'from cyl_arm_model import dynamics\n'
                                                       'import cyl_arm_interface.topics\n',
        'ros2_ws/src/cyl_arm_smc/cyl_arm_smc/plant.py': 'from cyl_arm_sim import integrator\n',
        'ros2_ws/src/cyl_arm_smc/test/test_plant.py': 'from cyl_arm_sim.simulator import Sim\n',
        'ros2_ws/src/cyl_arm_sim/cyl_arm_sim/law.py': 'import cyl_arm_smc.laws\n',
        'ros2_ws/src/cyl_arm_interface/cyl_arm_interface/up.py': 'import cyl_arm_sim\n',
        'ros2_ws/src/cyl_arm_model/cyl_arm_model/side.py': 'import cyl_arm_interface\n',
        'ros2_ws/src/cyl_arm_ga/cyl_arm_ga/own.py': 'from cyl_arm_ga.episodes import metrics\n',
        'tools/ros2cli/cyl_arm_ros2/command/x.py': 'from cyl_arm_bag import BagReader\n'
                                                   'from cyl_arm_ga.bag import BagWriter\n',
        'ros2_ws/src/cyl_arm_ga/cyl_arm_ga/tool.py': 'import cyl_arm_ros2.cli\n',
    }
    for relative, text in files.items():
        path = tmp_path / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    assert layer_violations(str(tmp_path)) == {
        ('ros2_ws/src/cyl_arm_sim/test/test_up.py', 'cyl_arm_ga'),
        ('ros2_ws/src/cyl_arm_sim/cyl_arm_sim/side.py', 'cyl_arm_bag'),
        ('ros2_ws/src/cyl_arm_bag/cyl_arm_bag/late.py', 'cyl_arm_smc'),
        ('ros2_ws/src/cyl_arm_smc/cyl_arm_smc/plant.py', 'cyl_arm_sim'),
        ('ros2_ws/src/cyl_arm_smc/test/test_plant.py', 'cyl_arm_sim'),
        ('ros2_ws/src/cyl_arm_sim/cyl_arm_sim/law.py', 'cyl_arm_smc'),
        ('ros2_ws/src/cyl_arm_interface/cyl_arm_interface/up.py', 'cyl_arm_sim'),
        ('ros2_ws/src/cyl_arm_model/cyl_arm_model/side.py', 'cyl_arm_interface'),
        ('tools/ros2cli/cyl_arm_ros2/command/x.py', 'cyl_arm_ga'),
        ('ros2_ws/src/cyl_arm_ga/cyl_arm_ga/tool.py', TOOL),
    }


def test_ros2_pkg_executables_lists_every_executable():
    result = run('ros2', 'pkg', 'executables')
    assert result.returncode == 0, result.stderr
    found = {}
    for line in result.stdout.splitlines():
        package, executable = line.split()
        found.setdefault(package, set()).add(executable)
    for package, executables in PACKAGES.items():
        assert found.get(package, set()) == executables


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


def test_nothing_below_the_studies_imports_them():
    found = studies_imports(ROOT)
    assert not found, 'imports of cyl_arm_ga.studies from below: ' + ', '.join(sorted(found))


def test_the_studies_check_finds_both_import_forms(tmp_path):
    """Control experiment: `from cyl_arm_ga import studies` and `import cyl_arm_ga.studies.x`
    outside studies/ and commands/ are found; studies/ importing itself and the GA is not,
    nor an executable of commands/ importing the studies."""
    package = tmp_path / 'ros2_ws' / 'src' / 'cyl_arm_ga' / 'cyl_arm_ga'
    files = {
        'tuning/run.py': 'from cyl_arm_ga import studies\n',
        'ga/algorithm.py': 'def late():\n    import cyl_arm_ga.studies.report\n',
        'episodes/twin.py': 'from cyl_arm_ga.episodes.metrics import METRICS\n',
        'studies/comparison.py': 'from cyl_arm_ga.studies.report import write_report\n'
                                 'from cyl_arm_ga.episodes.twin import Twin\n',
        'commands/compare.py': 'from cyl_arm_ga.studies.report import write_report\n',
    }
    for relative, text in files.items():
        path = package / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    prefix = 'ros2_ws/src/cyl_arm_ga/cyl_arm_ga/'
    assert studies_imports(str(tmp_path)) == {prefix + 'tuning/run.py',
                                              prefix + 'ga/algorithm.py'}


def test_no_function_over_60_lines_and_no_module_over_400():
    found = oversized(ROOT)
    assert not found, 'too long: ' + ', '.join(
        f'{path} {what} ({lines} lines)' for path, what, lines in sorted(found))


def test_the_size_check_finds_long_functions_and_modules_outside_tests(tmp_path):
    """Control experiment: a 61-line function and a 401-line module are found, a 60-line
    function is not, nor anything in a test/ folder."""
    def function(name, lines):
        return f'def {name}():\n' + '    x = 1\n' * (lines - 1)
    files = {
        'ros2_ws/src/cyl_arm_sim/cyl_arm_sim/long.py': function('long', 61) + function('ok', 60),
        'tools/ros2cli/cyl_arm_ros2/big.py': 'x = 1\n' * 401,
        'ros2_ws/src/cyl_arm_sim/test/test_long.py': function('test_long', 80) + 'x = 1\n' * 400,
        'tools/ros2cli/test/test_big.py': 'x = 1\n' * 500,
    }
    for relative, text in files.items():
        path = tmp_path / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    assert oversized(str(tmp_path)) == {
        ('ros2_ws/src/cyl_arm_sim/cyl_arm_sim/long.py', 'long', 61),
        ('tools/ros2cli/cyl_arm_ros2/big.py', 'module', 401),
    }
