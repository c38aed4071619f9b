"""The documentation as a user follows it: every command it shows names an executable, a make
target and parameters that exist, every link leads to a file, the parameter tables match
what the nodes declare, and no page tells the story of how the project was built."""

import ast
import glob
import os
import re
import sys

import pytest


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'scripts'))

import parameter_tables  # noqa: E402


def _pages():
    """The README, the changelog, docs/ and the READMEs of the packages and the ros2 tool."""
    pages = [os.path.join(ROOT, 'README.md'), os.path.join(ROOT, 'CHANGELOG.md')]
    pages += sorted(glob.glob(os.path.join(ROOT, 'docs', '**', '*.md'), recursive=True))
    pages += sorted(glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', '*', 'README.md')))
    return pages + [os.path.join(ROOT, 'tools', 'ros2cli', 'README.md')]


PAGES = _pages()
PAGE_IDS = [os.path.relpath(p, ROOT) for p in PAGES]


def _read(path):
    with open(path, encoding='utf-8') as stream:
        return stream.read()


def code_of(text):
    """The commands a page shows: its fenced blocks (continuation lines joined) and its
    inline code spans."""
    blocks = re.findall(r'^```[^\n]*\n(.*?)^```', text, re.DOTALL | re.MULTILINE)
    rest = re.sub(r'^```[^\n]*\n.*?^```', '', text, flags=re.DOTALL | re.MULTILINE)
    lines = []
    for block in blocks:
        lines += block.replace('\\\n', ' ').splitlines()
    lines += re.findall(r'`([^`\n]+)`', rest)
    return [re.sub(r'\s#.*$', '', line) for line in lines]


def console_scripts():
    """package -> executables, from each package's setup.py console_scripts."""
    found = {}
    for setup in glob.glob(os.path.join(ROOT, 'ros2_ws', 'src', '*', 'setup.py')):
        tree = ast.parse(_read(setup))
        entries = [node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)
                   and isinstance(node.value, str) and re.match(r'^\w+ = [\w.]+:\w+$',
                                                                node.value)]
        found[os.path.basename(os.path.dirname(setup))] = {e.split(' = ')[0] for e in entries}
    return found


def make_targets():
    return set(re.findall(r'^([A-Za-z][\w-]*)\s*:(?!=)', _read(os.path.join(ROOT, 'Makefile')),
                          re.MULTILINE))


# The executables whose `--ros-args -p` go to nodes, and to which.
NODES_OF_EXECUTABLE = {('cyl_arm_sim', 'sim'): ('sim',), ('cyl_arm_smc', 'smc'): ('smc',),
                       ('cyl_arm_smc', 'smc_managed'): ('smc_managed',),
                       ('cyl_arm_sim', 'arm_view'): ('arm_view',),
                       ('cyl_arm_ga', 'optimizer'): ('optimizer',),
                       ('cyl_arm_ga', 'pair'): ('sim', 'smc')}
# `worker` reads `-p scenario:=NAME` itself, for the sim it starts.
WORKER_PARAMETERS = {'scenario'}


@pytest.fixture(scope='module')
def declared():
    """node -> {parameter: formatted default}, from the nodes themselves."""
    return {node: {row[0]: row[2] for row in parameter_tables.declared_parameters(node)}
            for node in parameter_tables.NODES}


def ros2_runs(page):
    """(package, executable, the rest of the command) of each `ros2 run` a page shows; ROS
    package names are lower case (REP 144), so `ros2 run PACKAGE EXECUTABLE` is prose."""
    for line in code_of(_read(page)):
        for match in re.finditer(r'ros2 run ([a-z]\w*) ([a-z]\w*)(.*?)(?=ros2 run|$)', line):
            yield match.group(1), match.group(2), match.group(3)


def installed_executables(package):
    """The executables of an installed ROS package other than the workspace's (the ament
    index's lib/<package>/), or None when it is not installed here."""
    from ament_index_python.packages import get_package_prefix
    from ament_index_python.packages import PackageNotFoundError
    try:
        directory = os.path.join(get_package_prefix(package), 'lib', package)
    except PackageNotFoundError:
        return None
    return set(os.listdir(directory)) if os.path.isdir(directory) else set()


@pytest.mark.parametrize('page', PAGES, ids=PAGE_IDS)
def test_every_ros2_run_names_an_executable_of_the_workspace(page):
    executables = console_scripts()
    missing = [f'ros2 run {package} {exe}' for package, exe, _ in ros2_runs(page)
               if exe not in (executables[package] if package in executables
                              else installed_executables(package) or ())]
    assert not missing, f'{os.path.relpath(page, ROOT)} names executables that neither the ' \
        f'workspace nor an installed package has: {missing}'


def make_targets_named(page):
    """The targets of each `make TARGET` a page shows (`make run OBJECTIVE=ise`: run)."""
    return {m for line in code_of(_read(page))
            for m in re.findall(r'(?:^|[;&(]\s*|\s)make ([a-z][\w-]*)(?![\w=-])', line)}


@pytest.mark.parametrize('page', PAGES, ids=PAGE_IDS)
def test_every_make_target_a_page_names_is_in_the_makefile(page):
    targets = make_targets()
    named = make_targets_named(page)
    assert not named - targets, f'{os.path.relpath(page, ROOT)} names make targets the ' \
        f'Makefile lacks: {sorted(named - targets)} (it has {sorted(targets)})'


def shown_parameters(page):
    """(node names, parameter, the command) of each `-p name:=value` and `ros2 param set
    /node name` a page shows."""
    for package, exe, rest in ros2_runs(page):
        for name in re.findall(r'(?:-p|--param)\s+["\']?([\w.]+):=', rest):
            nodes = NODES_OF_EXECUTABLE.get((package, exe), ())
            yield nodes, name, f'ros2 run {package} {exe} … -p {name}:=', (package, exe)
    for line in code_of(_read(page)):
        for args in re.findall(r'make run\b.*?ARGS=["\']([^"\']*)["\']', line):
            for name in re.findall(r'-p\s+([\w.]+):=', args):
                yield ('optimizer',), name, f'make run ARGS=… -p {name}:=', ('make', 'run')
        for node, name in re.findall(r'ros2 param (?:set|get|describe) /?([\w/]+) ([\w.]+)',
                                     line):
            yield (node.split('/')[-1],), name, f'ros2 param … {node} {name}', ('param', node)


@pytest.mark.parametrize('page', PAGES, ids=PAGE_IDS)
def test_every_parameter_a_page_sets_is_declared_by_its_node(page, declared):
    unknown = []
    for nodes, name, command, (package, exe) in shown_parameters(page):
        if name in parameter_tables.RCLPY_PARAMETERS:
            continue  # every node has them
        if (package, exe) == ('cyl_arm_ga', 'worker'):
            known = name in WORKER_PARAMETERS
        elif nodes and all(node in declared for node in nodes):
            known = any(name in declared[node] for node in nodes)
        else:
            continue  # not a node of the project (an executable the test above checks)
        if not known:
            unknown.append(command)
    assert not unknown, f'{os.path.relpath(page, ROOT)} sets parameters no node declares: ' \
        f'{unknown}'


def test_the_command_reader_sees_continued_lines_and_inline_code_not_prose(tmp_path):
    page = tmp_path / 'page.md'
    page.write_text('```bash\nros2 run cyl_arm_ga optimizer --ros-args \\\n'
                    '  -p seed:=1   # not -p x:=2\nmake bench\n```\n'
                    'Then `make run ARGS="-p plants:=4"`; make sure of it.\n', encoding='utf-8')
    assert sorted(name for _, name, _, _ in shown_parameters(str(page))) == ['plants', 'seed']
    assert make_targets_named(str(page)) == {'bench', 'run'}


def table_rows(text, node):
    """name -> default cell of the node's table between its markers in nodes.md."""
    begin, end = parameter_tables.markers(node)
    assert begin in text and end in text, f'nodes.md lacks the markers of {node}'
    body = text[text.index(begin):text.index(end)]
    rows = {}
    for line in body.splitlines():
        cells = [c.strip() for c in re.split(r'(?<!\\)\|', line)[1:-1]]
        if len(cells) >= 3 and cells[0].startswith('`'):
            rows[cells[0].strip('`')] = cells[2].strip('`').replace('\\|', '|')
    return rows


@pytest.mark.parametrize('node', sorted(parameter_tables.NODES))
def test_the_parameter_table_lists_every_declared_parameter_with_its_default(node, declared):
    rows = table_rows(_read(parameter_tables.PAGE), node)
    missing = sorted(set(declared[node]) - set(rows))
    stale = sorted(set(rows) - set(declared[node]))
    wrong = {name: (rows[name], default) for name, default in declared[node].items()
             if name in rows and rows[name] != default}
    assert not missing, f'docs/reference/nodes.md lacks {node} parameters {missing} ' \
        '(scripts/parameter_tables.py --write)'
    assert not stale, f'docs/reference/nodes.md lists {node} parameters it does not ' \
        f'declare: {stale}'
    assert not wrong, f'docs/reference/nodes.md: {node} defaults (table, declared): {wrong}'


def test_the_table_parser_reads_each_default_beside_an_escaped_pipe():
    text = parameter_tables.with_tables(
        '<!-- parameters:sim:begin -->\n<!-- parameters:sim:end -->',
        {'sim': parameter_tables.table([('mode', 'string', "'lockstep'", '—', 'no', 'x|y')])})
    assert table_rows(text, 'sim') == {'mode': "'lockstep'"}


def _anchors(path):
    """GitHub's heading anchors of a Markdown file."""
    anchors = set()
    for heading in re.findall(r'^#+\s+(.*)$', _read(path), re.MULTILINE):
        slug = re.sub(r'[^\w\- ]', '', heading.strip().lower().replace('`', ''))
        anchors.add(slug.replace(' ', '-'))
    return anchors


def broken_links(page):
    """The relative links of a page (outside code blocks) that lead to no file, or to no
    heading of a Markdown file."""
    text = re.sub(r'^```.*?^```', '', _read(page), flags=re.DOTALL | re.MULTILINE)
    broken = []
    for target in re.findall(r'\]\(([^)\s]+)(?:\s+"[^"]*")?\)', text):
        if re.match(r'^[a-z]+:', target):
            continue  # a web address
        path, _, anchor = target.partition('#')
        resolved = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path \
            else page
        if not os.path.exists(resolved):
            broken.append(target)
        elif anchor and resolved.endswith('.md') and anchor not in _anchors(resolved):
            broken.append(target)
    return broken


@pytest.mark.parametrize('page', PAGES, ids=PAGE_IDS)
def test_every_link_leads_to_a_file_and_heading(page):
    broken = broken_links(page)
    assert not broken, f'{os.path.relpath(page, ROOT)} links to nothing: {broken}'


def test_the_link_check_finds_a_missing_file_and_a_missing_heading(tmp_path):
    (tmp_path / 'other.md').write_text('# `sim` — the plant\n', encoding='utf-8')
    page = tmp_path / 'page.md'
    page.write_text('[a](other.md#sim--the-plant) [b](other.md#smc) [c](gone.md) '
                    '[d](https://example.org/x) [e](#here)\n\n## Here\n', encoding='utf-8')
    assert broken_links(str(page)) == ['other.md#smc', 'gone.md']


# UTC as a word: "outcome" holds the letters too.
HISTORY = re.compile(r'session|issue [0-9]|load average|\bUTC\b', re.IGNORECASE)
# The senses of "session" that are not history: pytest's and a process's.
NOT_HISTORY = ("scope='session'", 'pytest session', 'test session', 'its own session',
               'session fixture')
HISTORY_PAGES = PAGES + [os.path.join(ROOT, 'bench', 'README.md')]


def history_lines(text):
    """The lines of `text` that tell development history, with their numbers."""
    found = []
    for number, line in enumerate(text.splitlines(), 1):
        cleared = line
        for phrase in NOT_HISTORY:
            cleared = re.sub(re.escape(phrase), '', cleared, flags=re.IGNORECASE)
        if HISTORY.search(cleared):
            found.append(f'{number}: {line.strip()[:120]}')
    return found


@pytest.mark.parametrize('page', HISTORY_PAGES,
                         ids=[os.path.relpath(p, ROOT) for p in HISTORY_PAGES])
def test_no_page_tells_the_history_of_its_development(page):
    found = history_lines(_read(page))
    assert not found, f'{os.path.relpath(page, ROOT)} tells development history:\n' + \
        '\n'.join(found)


def test_the_history_check_tells_a_dated_run_from_a_pytest_session():
    text = ('The outcome of a pytest session fixture.\n'
            'Measured at 17:02 UTC, load average 3, in the ninth session (issue 18).\n'
            'The daemon runs in its own session.\n')
    assert [line.split(':')[0] for line in history_lines(text)] == ['2']


def test_the_readme_reads_in_five_minutes():
    lines = _read(os.path.join(ROOT, 'README.md')).count('\n')
    assert lines <= 250, f'README.md has {lines} lines (at most 250)'
