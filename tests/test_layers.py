"""The layers point one way: every import of every module of the three packages goes to its own layer or a
lower one (read from the source with ``ast``, imports inside functions and ``TYPE_CHECKING`` blocks too).
docs/architecture.md draws the layers."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("arena", "agents", "tournaments")
# Lowest first. A module belongs to the layer of its longest matching prefix; a package's bare
# ``__init__`` (a docstring) to the layer named for it.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("basics", ("arena", "arena.core")),
    ("worlds", ("arena.worlds", "arena.pong_v0")),
    ("players", ("agents",)),
    ("playing games", ("tournaments", "tournaments.play")),
    ("results", ("tournaments.results",)),
    ("competitions", ("tournaments.competitions",)),
    ("reports", ("tournaments.reports",)),
    ("batch", ("tournaments.batch",)),
    ("web", ("tournaments.web",)),
    ("cli", ("arena.cli",)),
)
EXACT = {"arena", "tournaments"}  # these prefixes name the package's own __init__ only


def layer_of(module: str) -> int | None:
    """The index in LAYERS of a module of ours, None for a module of another project."""
    if module.partition(".")[0] not in PACKAGES:
        return None
    best: tuple[int, int] | None = None  # (prefix length, layer)
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            matches = module == prefix if prefix in EXACT else module == prefix or module.startswith(prefix + ".")
            if matches and (best is None or len(prefix) > best[0]):
                best = (len(prefix), index)
    if best is None:
        raise AssertionError(f"{module} is in no layer; add its package to LAYERS and docs/architecture.md")
    return best[1]


def modules() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def imported(module: str, path: Path) -> set[str]:
    """Every module ``module``'s source imports (``from X import y`` counts X, and X.y when it is a module)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    targets: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            targets.add(base)
            targets.update(f"{base}.{alias.name}" for alias in node.names)
    return targets


def upward_imports(module: str, path: Path, known: dict[str, Path]) -> list[str]:
    """The modules of a higher layer, among ``known`` (all of ours), that ``module`` (source at ``path``)
    imports."""
    own = layer_of(module)
    assert own is not None
    return [
        f"{target} ({LAYERS[layer][0]})"
        for target in sorted(imported(module, path))
        if target in known and (layer := layer_of(target)) is not None and layer > own
    ]


def test_every_module_is_in_a_layer():
    for module in modules():
        assert layer_of(module) is not None


def test_imports_point_down_the_layers():
    known = modules()
    offenders = [
        f"{module} ({LAYERS[layer_of(module)][0]}) imports from a higher layer: {', '.join(upward)}"
        for module, path in sorted(known.items())
        if (upward := upward_imports(module, path, known))
    ]
    assert not offenders, "\n".join(["imports that point up the layers:", *offenders])


def test_the_check_sees_upward_imports_of_every_form(tmp_path):
    source = tmp_path / "player.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "from tournaments.play import game\n"
        "if TYPE_CHECKING:\n"
        "    import arena.cli.app\n"
        "def later():\n"
        "    from tournaments.results.store import ResultStore\n"
    )
    assert upward_imports("agents.player", source, modules()) == [
        "arena.cli.app (cli)",
        "tournaments.play (playing games)",
        "tournaments.play.game (playing games)",
        "tournaments.results.store (results)",
    ]


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The circles of ``graph`` (module -> the modules of ours it imports): its strongly connected parts of
    more than one module (Tarjan's algorithm), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for target in graph.get(module, ()):
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in on_stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            part = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                part.append(member)
                if member == module:
                    break
            if len(part) > 1:
                circles.append(sorted(part))

    for module in sorted(graph):
        if module not in index:
            visit(module)
    return sorted(circles)


def test_no_modules_import_each_other():
    """Within a layer imports may point either way, but never round in a circle (a module that needs another
    that needs it, at import or inside a function: executors.py and ray_backend.py did)."""
    known = modules()
    graph = {module: {target for target in imported(module, path) if target in known and target != module}
             for module, path in known.items()}  # fmt: skip
    assert import_circles(graph) == []


def test_the_circle_check_finds_a_circle_through_three_modules():
    assert import_circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_tests_and_the_shipped_code_import_no_benchmark():
    """A benchmark measures what the code does; the tests and the package stand without one (a measurement
    the tests share with a benchmark lives under tests/, which the benchmark reads)."""
    paths = [*(ROOT / "tests").rglob("*.py"), *modules().values()]
    offenders = [
        str(path.relative_to(ROOT))
        for path in paths
        if any(target.partition(".")[0] == "benchmarks" for target in imported(path.stem, path))
    ]
    assert not offenders, f"import benchmarks/: {', '.join(offenders)}"
