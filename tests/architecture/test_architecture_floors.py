"""The package's floors: every import between rooms points down, and no rooms import each other in a circle.

The test reads every module of ``transgrasp`` with :mod:`ast` (nothing is imported), collects each
``import`` / ``from ... import`` — at module level, inside a function or under ``TYPE_CHECKING`` — and
checks two rules over the rooms (a room is a subpackage, e.g. ``sim``, or a top-level module, e.g.
``pipeline``):

- **floors**: a module imports its own room, or a room on a lower storey of :data:`FLOORS`; an arrow up,
  or sideways to another room of the same storey, fails;
- **no circles**: the graph of rooms has no cycle (``a`` imports ``b`` imports ... imports ``a``).

A new room must be placed on a storey before the test passes.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import transgrasp

PACKAGE = Path(transgrasp.__file__).resolve().parent

FLOORS: tuple[tuple[str, tuple[tuple[str, ...], ...]], ...] = (
    ("core", (("transgrasp", "core"),)),
    # weight files and the shipped assets are leaves beside geometry and labware
    ("geometry/labware", (("geometry", "labware", "checkpoint", "assets"),)),
    # the domain floor, bottom-up: readers, the networks and the object models know nothing of each other;
    # the grasp stage builds on the object models, execution on grasps, the MuJoCo world on execution, synthesis
    # on the world (settling, bodies) and the evaluators on the networks, readers and the grasp stage
    ("domain", (
        ("datasets", "perception", "depth", "shape"),
        ("grasp",),
        ("execution",),
        ("sim",),
        ("synth", "evaluation"),
    )),
    ("training", (("training",),)),
    ("pipeline", (("pipeline", "frame_io"), ("report",), ("results",))),
    # the twin campaigns that run the user's Pipeline on synthetic scenes
    ("trials", (("trials",),)),
    ("cli", (("demo", "bench"), ("commands",), ("cli",), ("__main__",))),
)

def _storeys() -> dict[str, int]:
    order: dict[str, int] = {}
    level = 0
    for _floor, storeys in FLOORS:
        for storey in storeys:
            for room in storey:
                order[room] = level
            level += 1
    return order


STOREY = _storeys()


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


MODULES = _modules()


def room_of(module: str) -> str:
    """``transgrasp.sim.trial`` -> ``sim``, ``transgrasp.pipeline`` -> ``pipeline``, the package -> ``transgrasp``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _resolve(module: str, path: Path, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: str, path: Path) -> Iterator[tuple[str, int]]:
    """``(imported transgrasp module, line)`` for every import in the file, at any depth.

    ``from pkg import name`` counts as importing ``pkg.name`` when that is a module, else ``pkg``.
    """
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "transgrasp":
                    yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, path, node)
            if target.split(".")[0] != "transgrasp":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                yield (sub if sub in MODULES else target), node.lineno


def _graph() -> dict[str, dict[str, int]]:
    graph: dict[str, dict[str, int]] = {}
    for module, path in MODULES.items():
        edges: dict[str, int] = {}
        for target, line in imports_of(module, path):
            if target != module:
                edges.setdefault(target, line)
        graph[module] = edges
    return graph


GRAPH = _graph()


def test_every_room_has_a_storey() -> None:
    unplaced = sorted({room_of(m) for m in MODULES} - set(STOREY))
    assert not unplaced, f"rooms on no floor: {unplaced}; add each to FLOORS where its imports put it"


def arrows_not_down(graph: dict[str, dict[str, int]]) -> list[str]:
    """``module:line: a -> b (room -> room, up|sideways)`` for every import between rooms that does not point down."""
    bad = []
    for module, edges in graph.items():
        src = room_of(module)
        for target, line in edges.items():
            dst = room_of(target)
            if dst == src:
                continue
            if STOREY.get(dst, len(STOREY)) >= STOREY.get(src, -1):
                way = "sideways" if STOREY.get(dst) == STOREY.get(src) else "up"
                bad.append(f"{module}:{line}: {module} -> {target} ({src} -> {dst}, {way})")
    return bad


def test_every_import_points_down() -> None:
    bad = arrows_not_down(GRAPH)
    assert not bad, "imports that do not point down a floor:\n  " + "\n  ".join(bad)


def test_upward_and_sideways_arrows_are_found() -> None:
    graph = {
        "transgrasp.perception.model": {"transgrasp.training.loop": 3, "transgrasp.core.errors": 4},
        "transgrasp.depth.model": {"transgrasp.datasets.sample": 5, "transgrasp.depth.config": 6},
    }
    assert arrows_not_down(graph) == [
        "transgrasp.perception.model:3: transgrasp.perception.model -> transgrasp.training.loop"
        " (perception -> training, up)",
        "transgrasp.depth.model:5: transgrasp.depth.model -> transgrasp.datasets.sample (depth -> datasets, sideways)",
    ]


def room_graph() -> dict[str, set[str]]:
    """Room -> the other rooms it imports."""
    rooms: dict[str, set[str]] = {room_of(m): set() for m in MODULES}
    for module, edges in GRAPH.items():
        for target in edges:
            if room_of(target) != room_of(module):
                rooms[room_of(module)].add(room_of(target))
    return rooms


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of ``graph`` with more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_circles_between_rooms() -> None:
    found = circles(room_graph())
    assert not found, "rooms that import each other in a circle:\n  " + "\n  ".join(" <-> ".join(c) for c in found)


def test_circles_are_found() -> None:
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set(), "c": {"c"}}) == []


def test_convention_room_of_and_resolve() -> None:
    assert room_of("transgrasp.sim.trial") == "sim"
    assert room_of("transgrasp.pipeline") == "pipeline"
    assert room_of("transgrasp") == "transgrasp"
    node = ast.parse("from ..core.errors import InputError").body[0]
    assert isinstance(node, ast.ImportFrom)
    assert _resolve("transgrasp.grasp.refine", PACKAGE / "grasp" / "refine.py", node) == "transgrasp.core.errors"
    pkg = ast.parse("from .bodies import SimBody").body[0]
    assert isinstance(pkg, ast.ImportFrom)
    assert _resolve("transgrasp.sim", PACKAGE / "sim" / "__init__.py", pkg) == "transgrasp.sim.bodies"
