"""Firmware logic talks to the world only through its HAL (DESIGN.md)."""
import ast
from pathlib import Path

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware_py"
FORBIDDEN_MODULES = {"socket", "time", "random", "select", "selectors", "asyncio"}


def logic_files():
    for path in sorted(FIRMWARE.rglob("*.py")):
        rel = path.relative_to(FIRMWARE)
        if rel.parts[0] == "hal" or rel.name == "__main__.py":
            continue
        yield rel, ast.parse(path.read_text(), str(path))


def test_firmware_logic_imports_no_socket_time_or_random():
    offenders = []
    for rel, tree in logic_files():
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module.split(".")[0]]
            offenders += [f"{rel}: {n}" for n in names if n in FORBIDDEN_MODULES]
    assert offenders == []


def test_firmware_logic_opens_no_files():
    offenders = []
    for rel, tree in logic_files():
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "open":
                offenders.append(f"{rel}:{node.lineno}")
            if isinstance(node, ast.Attribute) and node.attr in ("read_text", "write_text", "read_bytes",
                                                                 "write_bytes"):
                offenders.append(f"{rel}:{node.lineno}")
    assert offenders == []


def test_the_check_sees_the_whole_firmware():
    files = [str(rel) for rel, _ in logic_files()]
    assert "vehicle.py" in files and "scheduler.py" in files
    assert any(f.startswith("estimation/") for f in files) and any(f.startswith("control/") for f in files)
