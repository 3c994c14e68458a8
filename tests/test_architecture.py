"""The house keeps its rules: docs/architecture.md's table of what each room may import is what
the code imports, no module imports itself round a cycle, and no firmware room outgrows one job.

The table is read from the document, so the page and the code cannot drift apart.
"""
from __future__ import annotations

import ast
import re
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("quadsitl_common", "sitl_plant", "firmware_py", "gcs_tools")
MAX_FIRMWARE_LINES = 400
MAX_CLASS_ATTRIBUTES = 25


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def room(module: str) -> str:
    """firmware_py is many rooms (one per sub-package or top-level module); the others are one each."""
    parts = module.split(".")
    if parts[0] == "firmware_py" and len(parts) > 1:
        return f"firmware_py/{parts[1]}"
    return parts[0]


def resolve(name: str) -> str | None:
    """The repository module ``name`` refers to (longest known prefix), or None outside the repo."""
    parts = name.split(".")
    while parts and ".".join(parts) not in MODULES:
        parts.pop()
    return ".".join(parts) if parts else None


def _type_checking(node) -> bool:
    return isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)


def imports(module: str, *, top_level_only: bool = False, source: str | None = None) -> list[tuple[str, int]]:
    """(imported name, line) for every import in the module; relative imports made absolute."""
    path = MODULES[module]
    tree = ast.parse(path.read_text() if source is None else source, str(path))
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    if top_level_only:
        nodes = [n for n in tree.body if not _type_checking(n)]
        nodes = [m for n in nodes for m in ast.walk(n)
                 if not isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))]
    else:
        nodes = list(ast.walk(tree))
    out = []
    for node in nodes:
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            out.append((mod, node.lineno))
            out += [(f"{mod}.{a.name}", node.lineno) for a in node.names]   # `from pkg import module`
    return out


def rules() -> dict[str, tuple[set[str], set[str]]]:
    """room -> (rooms it may import, third-party packages it may import), from the document."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    rows = re.findall(r"^\| `([\w/]+)` \| (.*?) \| (.*?) \|$", text, re.M)
    assert len(rows) >= 10, "the rule table of docs/architecture.md was not found"
    all_rooms = {room(m) for m in MODULES}
    out = {}
    for name, allowed, third in rows:
        if allowed.startswith("everything"):
            rooms = set(all_rooms)
        elif allowed.startswith("every `firmware_py` room but"):
            but = set(re.findall(r"`([\w/]+)`", allowed.split("but", 1)[1]))
            rooms = {r for r in all_rooms if r.startswith("firmware_py/") and r.split("/")[1] not in but}
        else:
            rooms = set(re.findall(r"`([\w/]+)`", allowed))
        out[name] = (rooms | {name}, {t.strip() for t in third.split(",") if t.strip() not in ("", "-")})
    return out


RULES = rules()


def test_every_room_has_a_rule():
    assert sorted({room(m) for m in MODULES} - set(RULES) - {"firmware_py"}) == []
    assert sorted(set(RULES) - {room(m) for m in MODULES}) == [], "a rule for a room that does not exist"


def test_every_import_is_allowed_by_docs_architecture():
    broken = []
    for module in MODULES:
        here = room(module)
        if here not in RULES:
            continue
        rooms, third = RULES[here]
        for name, line in imports(module):
            top = name.split(".")[0]
            where = f"{MODULES[module].relative_to(ROOT)}:{line} imports {name}"
            if top in PACKAGES:
                target = resolve(name)
                if target is not None and room(target) not in rooms and room(target) != "firmware_py":
                    broken.append(f"{where} ({here} may not import {room(target)})")
            elif top not in sys.stdlib_module_names and top != "__future__" and top not in third:
                broken.append(f"{where} (third-party {top} not allowed in {here})")
    assert broken == []


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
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
                cycles.append(sorted(component))

    for v in list(graph):
        if v not in index:
            visit(v)
    return cycles


def test_no_import_cycles():
    graph = defaultdict(set)
    for module in MODULES:
        for name, _ in imports(module, top_level_only=True):
            target = resolve(name)
            if target is not None and target != module and not module.startswith(target + "."):
                graph[module].add(target)
    assert len(graph) > 50          # the check saw the repository
    assert find_cycles(dict(graph)) == []


def test_frozen_records_are_told_from_rooms():
    tree = ast.parse("from dataclasses import dataclass\n@dataclass(frozen=True)\nclass A:\n    x: int\n"
                     "@dataclass\nclass B:\n    x: int\nclass C:\n    def __init__(self):\n        self.y = 1\n")
    a, b, c = [n for n in tree.body if isinstance(n, ast.ClassDef)]
    assert frozen_record(a) and not frozen_record(b) and not frozen_record(c)
    assert class_attributes(b) == {"x"} and class_attributes(c) == {"y"}


def test_the_cycle_check_can_fail():
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def firmware_files():
    return [(m, p) for m, p in MODULES.items() if m.startswith("firmware_py")]


def test_no_firmware_file_outgrows_one_job():
    big = [f"{p.relative_to(ROOT)}: {n} lines" for _, p in firmware_files()
           if (n := len(p.read_text().splitlines())) > MAX_FIRMWARE_LINES]
    assert big == []


def class_attributes(cls: ast.ClassDef) -> set[str]:
    names = {n.target.id for n in cls.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    for node in ast.walk(cls):
        targets = []
        if isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
        for t in targets:
            for e in ast.walk(t):
                if isinstance(e, ast.Attribute) and isinstance(e.value, ast.Name) and e.value.id == "self":
                    names.add(e.attr)
    return names


def frozen_record(cls: ast.ClassDef) -> bool:
    """A @dataclass(frozen=True): a row of data (a configuration, a message), not a room with state."""
    return any(isinstance(d, ast.Call) and ast.unparse(d.func).endswith("dataclass")
               and any(k.arg == "frozen" and ast.unparse(k.value) == "True" for k in d.keywords)
               for d in cls.decorator_list)


def test_no_firmware_class_holds_more_than_25_attributes():
    crowded = []
    for _, path in firmware_files():
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.ClassDef) and not frozen_record(node)
                    and len(attrs := class_attributes(node)) > MAX_CLASS_ATTRIBUTES):
                crowded.append(f"{path.relative_to(ROOT)}: {node.name} has {len(attrs)}")
    assert crowded == []


@pytest.mark.parametrize("source,allowed", [
    ("from firmware_py.gcs import services\n", False),
    ("from ..hal import sitl\n", False),
    ("from ..storage.gains import decode_table\n", False),
    ("import pymavlink\n", False),
    ("import numpy\n", True),
    ("from ..model import VehicleModel\n", True),
])
def test_the_rule_check_can_fail(monkeypatch, source, allowed):
    """A maths room importing the GCS, the HAL, storage or MAVLink is caught; what it may import is not."""
    probe = "firmware_py.control._rule_probe"
    monkeypatch.setitem(MODULES, probe, ROOT / "firmware_py" / "control" / "_rule_probe.py")
    rooms, third = RULES["firmware_py/control"]
    verdicts = []
    for name, _ in imports(probe, source=source):
        top = name.split(".")[0]
        if top in PACKAGES:
            target = resolve(name)
            verdicts.append(target is None or room(target) in rooms)
        else:
            verdicts.append(top in sys.stdlib_module_names or top in third)
    assert all(verdicts) is allowed
