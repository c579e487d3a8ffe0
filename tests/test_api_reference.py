"""docs/api.md is what tools/api_reference.py generates now, and lists every env var read."""

import ast
import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "frugalrl"
API = ROOT / "docs" / "api.md"

DYNAMIC_READS = {"runner/provenance.py": ("XLA_*", "JAX_*")}
"""Files that read variables by a computed name, and the patterns the table must list."""


def _tool():
    spec = importlib.util.spec_from_file_location(
        "api_reference", ROOT / "tools" / "api_reference.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _is_environ(node: ast.AST) -> bool:
    return isinstance(node, ast.Attribute) and node.attr == "environ"


def _env_reads(tree: ast.Module) -> tuple[set[str], int]:
    """Names read through os.environ / os.getenv, and how many reads had a computed name."""
    constants = {
        target.id: stmt.value.value
        for stmt in tree.body
        if isinstance(stmt, ast.Assign)
        and isinstance(stmt.value, ast.Constant)
        and isinstance(stmt.value.value, str)
        for target in stmt.targets
        if isinstance(target, ast.Name)
    }
    keys: list[ast.expr] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and _is_environ(node.value):
            keys.append(node.slice)
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            func = node.func
            reads = (_is_environ(func.value) and func.attr in ("get", "pop", "setdefault")) or (
                func.attr == "getenv"
            )
            if reads and node.args:
                keys.append(node.args[0])
        elif isinstance(node, ast.Compare) and any(_is_environ(c) for c in node.comparators):
            keys.append(node.left)
    names, dynamic = set(), 0
    for key in keys:
        if isinstance(key, ast.Constant) and isinstance(key.value, str):
            names.add(key.value)
        elif isinstance(key, ast.Name) and key.id in constants:
            names.add(constants[key.id])
        else:
            dynamic += 1
    return names, dynamic


def test_api_reference_is_current():
    expected = _tool().render()
    current = API.read_text() if API.exists() else ""
    assert current == expected, (
        "docs/api.md is stale: run `python tools/api_reference.py` and commit docs/api.md"
    )


def test_every_env_var_read_is_documented():
    documented = {name for name, _ in _tool().ENV_VARS}
    patterns = {p.strip() for name in documented for p in name.split(",")}
    missing = []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        names, dynamic = _env_reads(ast.parse(path.read_text()))
        missing += [f"{rel}: {name}" for name in sorted(names - patterns)]
        if dynamic:
            expected = DYNAMIC_READS.get(rel)
            assert expected, f"{rel} reads an environment variable by a computed name: list it"
            missing += [f"{rel}: {p}" for p in expected if p not in patterns]
    assert not missing, f"add to ENV_VARS in tools/api_reference.py: {missing}"
    text = API.read_text()
    for name, _ in _tool().ENV_VARS:
        assert f"`{name}`" in text
