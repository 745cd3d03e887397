"""The house's layer rules, read from the sources' imports (every import, lazy ones too).

``annav_gym`` imports neither ``agents`` nor ``benchmarks``; ``agents`` never imports
``benchmarks``; no two modules import each other, directly or around a cycle.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("annav_gym", "agents", "benchmarks")
FORBIDDEN = {"annav_gym": {"agents", "benchmarks"}, "agents": {"benchmarks"}}


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def imports(path: Path, known: set[str]) -> set[str]:
    """Project modules ``path`` imports (``from a import b`` counts as ``a.b`` if a module)."""
    out: set[str] = set()
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                     for a in node.names]  # fmt: skip
        else:
            continue
        for name in names:
            while name and name not in known:  # a symbol or an outside package: its module
                name = name.rpartition(".")[0]
            if name and name != me:
                out.add(name)
    return out


def graph() -> dict[str, set[str]]:
    mods = modules()
    return {m: imports(p, set(mods)) for m, p in mods.items()}


def test_the_graph_sees_imports():
    g = graph()
    assert "benchmarks.episode" in g["benchmarks.run.worker"]
    assert "agents.base" in g["agents.paper"]
    assert len(g) > 40


@pytest.mark.parametrize("layer", sorted(FORBIDDEN))
def test_lower_layers_never_import_higher_ones(layer):
    bad = {m: sorted(d for d in deps if d.split(".")[0] in FORBIDDEN[layer])
           for m, deps in graph().items() if m.split(".")[0] == layer}  # fmt: skip
    assert not {m: d for m, d in bad.items() if d}


def test_no_import_cycles():
    g = graph()
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    cycles: list[list[str]] = []

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for d in sorted(g[m]):
            if state.get(d) == 1:
                cycles.append([*stack[stack.index(d) :], d])
            elif d not in state:
                visit(d, [*stack, d])
        state[m] = 2

    for m in sorted(g):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles[:5]
