"""Architecture rules (issue 13): the import graph of src/ has no cycle, and no src/ module is
longer than 500 lines. Both are read from the source (AST), nothing is imported."""
from __future__ import annotations

import ast
import os

TOP = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(TOP, 'src')
MAX_LINES = 500


def package_modules(src: str = SRC) -> dict[str, str]:
    """{dotted module name: file} of every module of every package under ``src`` (its
    ``<package>/<package>/`` tree; setup.py, tests and launch files are not modules)."""
    out = {}
    for pkg in sorted(os.listdir(src)):
        root = os.path.join(src, pkg, pkg)
        if not os.path.isfile(os.path.join(root, '__init__.py')):
            continue
        for dirpath, dirnames, filenames in os.walk(root):
            dirnames[:] = sorted(d for d in dirnames if d != '__pycache__')
            rel = os.path.relpath(dirpath, os.path.join(src, pkg)).split(os.sep)
            for fn in sorted(filenames):
                if fn.endswith('.py'):
                    parts = rel + ([] if fn == '__init__.py' else [fn[:-3]])
                    out['.'.join(parts)] = os.path.join(dirpath, fn)
    return out


def _resolve(module: str, is_package: bool, level: int, name: str | None) -> str:
    """Absolute dotted name of ``from <level dots><name> import ...`` inside ``module``."""
    if not level:
        return name or ''
    base = module.split('.')
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (level - 1)]
    return '.'.join(base + ([name] if name else []))


def import_graph(modules: dict[str, str]) -> dict[str, set[str]]:
    """{module: modules of ``modules`` it imports} (any import statement anywhere in the file,
    function-local ones included: a deferred import is still a dependency)."""
    graph = {}
    for mod, path in modules.items():
        is_pkg = path.endswith('__init__.py')
        with open(path, encoding='utf-8') as fh:
            tree = ast.parse(fh.read(), path)
        deps = set()
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _resolve(mod, is_pkg, node.level, node.module)
                targets = [base] + [f'{base}.{a.name}' for a in node.names]
            for t in targets:
                # the module itself, or the package a name was imported from
                while t and t not in modules:
                    t = t.rpartition('.')[0]
                if t and t != mod:
                    deps.add(t)
        graph[mod] = deps
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each as one
    cycle through it ``[a, b, ..., a]``."""
    index, low, stack, on_stack, comps = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_cycle_in(graph, set(c)) for c in comps]


def _cycle_in(graph, comp: set[str]) -> list[str]:
    """One cycle through the first module of a strongly connected component (BFS back)."""
    start = min(comp)
    prev = {start: None}
    queue = [start]
    while queue:
        v = queue.pop(0)
        for w in sorted(graph[v] & comp):
            if w == start:
                path = [v]
                while prev[path[-1]] is not None:
                    path.append(prev[path[-1]])
                return list(reversed(path)) + [start]
            if w not in prev:
                prev[w] = v
                queue.append(w)
    return sorted(comp)  # pragma: no cover - a component always holds a cycle


def test_the_checker_finds_a_planted_cycle_and_resolves_relative_imports(tmp_path):
    pkg = tmp_path / 'pkg' / 'pkg'
    pkg.mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'a.py').write_text('from .b import x\n')
    (pkg / 'b.py').write_text('def f():\n    from pkg import c\n')
    (pkg / 'c.py').write_text('import pkg.a\n')
    (pkg / 'd.py').write_text('from . import a\n')
    graph = import_graph(package_modules(str(tmp_path)))
    assert graph['pkg.d'] == {'pkg', 'pkg.a'}
    assert find_cycles(graph) == [['pkg.a', 'pkg.b', 'pkg.c', 'pkg.a']]


def test_src_has_no_import_cycle():
    modules = package_modules()
    assert len(modules) > 20, modules
    cycles = find_cycles(import_graph(modules))
    assert not cycles, 'import cycles in src/:\n' + '\n'.join(
        '  ' + ' -> '.join(c) for c in cycles)


def test_no_src_module_is_over_500_lines():
    too_long = []
    for dirpath, dirnames, filenames in os.walk(SRC):
        dirnames[:] = [d for d in dirnames if d not in ('__pycache__', 'build', 'install')]
        for fn in filenames:
            if fn.endswith('.py'):
                path = os.path.join(dirpath, fn)
                with open(path, encoding='utf-8') as fh:
                    n = sum(1 for _ in fh)
                if n > MAX_LINES:
                    too_long.append(f'  {os.path.relpath(path, TOP)}: {n} lines')
    assert not too_long, f'src/ modules over {MAX_LINES} lines:\n' + '\n'.join(sorted(too_long))
