"""The layout's promises: the core and the offline tools run without ROS."""
import subprocess
import sys

import pytest

from conftest import REPO

ROS_FREE = ['klwind_ros.trainer', 'klwind_ros.simulate', 'klwind_ros.demos',
            'klwind_ros.bag_tool', 'klwind_ros.core.simulation',
            'klwind_ros.core.control.controller', 'klwind_ros.teach.teacher',
            'klwind_ros.data.training', 'klwind_ros.topics']


@pytest.mark.parametrize('module', ROS_FREE)
def test_imports_no_rclpy(module):
    code = (f'import sys, importlib; importlib.import_module({module!r}); '
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'rcl_interfaces', 'sensor_msgs', 'std_msgs')))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         cwd=REPO, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '[]', out.stdout


def test_core_has_no_ros_import():
    for path in (REPO / 'klwind_ros' / 'core').rglob('*.py'):
        text = path.read_text()
        for name in ('rclpy', 'sensor_msgs', 'geometry_msgs', 'std_msgs'):
            assert f'import {name}' not in text and f'from {name}' not in text, (path, name)


def _imports() -> dict[str, set[str]]:
    """Every klwind_ros module and the klwind_ros modules it imports, at its top or inside a
    function (a lazy import hides a cycle, it does not remove it)."""
    import ast
    package = REPO / 'klwind_ros'
    modules = {}
    for path in package.rglob('*.py'):
        parts = path.relative_to(REPO).with_suffix('').parts
        name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        modules[name] = (path, parts[-1] == '__init__')
    graph = {}
    for name, (path, is_package) in modules.items():
        here = name.split('.') if is_package else name.split('.')[:-1]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = (here[:len(here) - node.level + 1] if node.level else [])
                stem = '.'.join(base + ([node.module] if node.module else []))
                targets = [stem] + [f'{stem}.{a.name}' for a in node.names]
            else:
                continue
            found |= {t for t in targets if t in modules and t != name}
        graph[name] = found
    return graph


def test_the_core_imports_no_layer_above_it():
    """core/ is the ROS-free numeric ground: it imports nothing from the data layer, the main
    job, the teachers or the nodes (the package's file lookup is on the ground floor,
    klwind_ros.files)."""
    above = ('klwind_ros.data', 'klwind_ros.job', 'klwind_ros.teach', 'klwind_ros.ros',
             'klwind_ros.pipeline', 'klwind_ros.planner', 'klwind_ros.mock_baxter')
    wrong = sorted((m, t) for m, targets in _imports().items() if m.startswith('klwind_ros.core')
                   for t in targets if t.startswith(above))
    assert wrong == [], wrong


def test_no_import_cycle_in_the_package():
    """No module reaches itself through the modules it imports (Tarjan's strongly connected
    components of the import graph, packages' own __init__ left out as they import nothing)."""
    graph = _imports()
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    assert cycles == [], cycles


def test_no_bench_imports_another_bench_or_a_private_name():
    """bench/ and bench/studies/ are tools on the package's public API: none imports another
    script (what they share lives in the package, e.g. klwind_ros.teach.search) or a name
    with a leading underscore from the package."""
    import ast
    scripts = sorted((REPO / 'bench').rglob('*.py'))
    names = {p.stem for p in scripts}
    assert len(names) == len(scripts), 'two scripts of one name'
    wrong = []
    for path in scripts:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                wrong += [(path.name, a.name) for a in node.names
                          if a.name.split('.')[0] in names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                if node.level or node.module.split('.')[0] in names:
                    wrong.append((path.name, node.module))
                elif node.module.split('.')[0] == 'klwind_ros':
                    wrong += [(path.name, f'{node.module}.{a.name}') for a in node.names
                              if a.name.startswith('_')]
    assert not wrong, wrong


def test_the_readmes_status_cells_are_a_line_each():
    """Issue 35: the status table says where each piece stands in a line; the measurements
    belong to the pages it links (a cell had grown to 2,000 characters)."""
    lines = (REPO / 'README.md').read_text().splitlines()
    start = lines.index('## Status')
    table, seen = [], False
    for line in lines[start + 1:]:
        if line.startswith('|'):
            table.append(line)
            seen = True
        elif seen:
            break
    assert len(table) > 10
    long = [cell.strip()[:60] for row in table for cell in row.strip('|').split(' | ')
            if len(cell) > 300]
    assert not long, long


def test_the_readme_stays_short_and_its_links_resolve():
    """Issue 35: the README says what the package is, how to run it and where things stand,
    under 250 lines; the rest is in docs/, and every relative link it makes names a file
    that is there."""
    import re
    text = (REPO / 'README.md').read_text()
    assert len(text.splitlines()) < 250
    targets = {m.split('#')[0] for m in re.findall(r'\]\(([^)#:]+[^)]*)\)', text)}
    missing = [t for t in targets if t and '://' not in t and not (REPO / t).exists()]
    assert not missing, missing


def test_every_page_s_relative_links_resolve():
    """The docs link each other and their figures; a page or figure moved or removed (the
    results page's history went to git, its figures are now written by the runs) must not
    leave a link that names nothing."""
    import re
    pages = [REPO / 'README.md', *sorted((REPO / 'docs').glob('*.md')),
             REPO / 'bags' / 'README.md', REPO / 'bench' / 'studies' / 'README.md']
    missing = []
    for page in pages:
        for link in re.findall(r'\]\(([^)\s]+)\)', page.read_text()):
            target = link.split('#')[0]
            if target and '://' not in target and not (page.parent / target).exists():
                missing.append(f'{page.relative_to(REPO)}: {link}')
    assert not missing, missing
