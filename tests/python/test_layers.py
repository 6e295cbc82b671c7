"""The package's layers (docs/design.md, "The Python package's layers"): every import of every
module of python/ringleader/, at the top or inside a function, goes only where the table in
docs/design.md allows, and no module imports itself through others (no circle)."""

from __future__ import annotations

import ast
import pathlib
import re
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PKG = ROOT / "python" / "ringleader"
DESIGN = ROOT / "docs" / "design.md"
# top-level modules of the `cli` layer: the command and the package
TOP_CLI = {"__init__", "cli", "__main__"}


def allowed_table() -> dict[str, set[str]]:
    """layer -> the layers it may import, from the table after the `<!-- layers` marker."""
    text = DESIGN.read_text(encoding="utf-8")
    start = text.index("<!-- layers")
    table: dict[str, set[str]] = {}
    for line in text[start:].splitlines()[1:]:
        if not line.startswith("|"):
            if table:
                break
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        m = re.fullmatch(r"`([a-z_]+)`", cells[0])
        if m is None:  # the header and the |---| line
            continue
        table[m.group(1)] = set(re.findall(r"`([a-z_]+)`", cells[-1]))
    return table


def layer_of(module: str) -> str:
    """ringleader.sim.netsim -> sim; ringleader.results -> results; ringleader.cli -> cli."""
    parts = module.split(".")
    assert parts[0] == "ringleader", module
    if len(parts) == 1 or parts[1] in TOP_CLI:
        return "cli"
    return parts[1]


def modules() -> dict[str, pathlib.Path]:
    out = {}
    for f in sorted(PKG.rglob("*.py")):
        rel = f.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts.pop()
        out[".".join(parts)] = f
    return out


def imports_of(name: str, path: pathlib.Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every ringleader module that ``name`` imports, anywhere in the
    file; ``from X import y`` counts as an import of X.y when X.y is a module, else of X."""
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    known = modules()
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("ringleader")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("ringleader"):
                continue
            subs = [f"{mod}.{a.name}" for a in node.names
                    if f"{mod}.{a.name}" in known or a.name == "_core"]
            out += [(node.lineno, s) for s in subs] or [(node.lineno, mod)]
    return out


def test_the_table_names_every_layer_once_and_has_no_circle():
    table = allowed_table()
    folders = {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    top = {p.stem for p in PKG.glob("*.py")} - TOP_CLI
    assert set(table) == folders | top | {"cli"}, "docs/design.md's layer table and the folders"
    for layer, deps in table.items():
        assert deps <= set(table) | {"_core"}, f"{layer}: unknown layers {deps - set(table)}"
    # the allowed directions form no circle: a layer never reaches itself
    for layer in table:
        seen, todo = set(), list(table[layer])
        while todo:
            d = todo.pop()
            assert d != layer, f"the layer table has a circle through {layer}"
            if d not in seen and d in table:
                seen.add(d)
                todo += table[d]


@pytest.mark.parametrize("name", sorted(modules()))
def test_every_import_goes_down(name):
    table = allowed_table()
    own = layer_of(name)
    bad = []
    for line, target in imports_of(name, modules()[name]):
        other = "_core" if target == "ringleader._core" else layer_of(target)
        if other != own and other not in table[own]:
            bad.append(f"{modules()[name].relative_to(PKG.parent)}:{line}: {own} imports {target}")
    assert not bad, "\n".join(bad)


def test_no_module_imports_itself_through_others():
    known = modules()
    graph = {n: {t for _, t in imports_of(n, p) if t in known and t != n}
             for n, p in known.items()}
    state: dict[str, int] = {}  # 1 on the path, 2 done

    def visit(n: str, path: list[str]) -> None:
        state[n] = 1
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                loop = path[path.index(m):] + [m] if m in path else [n, m]
                pytest.fail("import circle: " + " -> ".join(loop))
            if m not in state:
                visit(m, path + [m])
        state[n] = 2

    for n in sorted(graph):
        if n not in state:
            visit(n, [n])


def test_the_checker_sees_an_upward_import_and_a_circle(tmp_path, monkeypatch):
    """The checks above can fail: a report module importing the swarm layer, and two modules
    importing each other, are both caught."""
    pkg = tmp_path / "ringleader"
    for d in ("report", "swarm"):
        (pkg / d).mkdir(parents=True)
        (pkg / d / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "report" / "a.py").write_text("from ..swarm import b\n")
    (pkg / "swarm" / "b.py").write_text("def f():\n    from ..report import a\n")
    monkeypatch.setattr(sys.modules[__name__], "PKG", pkg)
    names = modules()
    assert set(names) == {"ringleader", "ringleader.report", "ringleader.report.a",
                          "ringleader.swarm", "ringleader.swarm.b"}
    assert imports_of("ringleader.report.a", names["ringleader.report.a"]) == \
        [(1, "ringleader.swarm.b")]
    with pytest.raises(AssertionError, match="report imports ringleader.swarm.b"):
        test_every_import_goes_down("ringleader.report.a")
    with pytest.raises(pytest.fail.Exception, match="import circle: ringleader.report.a -> "
                       "ringleader.swarm.b -> ringleader.report.a"):
        test_no_module_imports_itself_through_others()
