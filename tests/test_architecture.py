"""Import rules and house rules, checked on the source (with ``ast``, nothing is imported).

Dependency direction: server -> missions -> planner. ``planner`` is pure numpy/scipy/numba;
``missions`` is the data contract (pydantic); only ``server`` speaks HTTP, and one of its modules
draws with viser. Each test runs once per source file so a failure names the file.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("planner", "missions", "server")

# package -> top-level module names it must not import
FORBIDDEN_IMPORTS: dict[str, frozenset[str]] = {
    "planner": frozenset(
        {
            "missions",
            "server",
            "pydantic",
            "pydantic_core",
            "fastapi",
            "starlette",
            "uvicorn",
            "viser",
            "matplotlib",
            "httpx",
        }
    ),
    "missions": frozenset({"server", "fastapi", "starlette", "uvicorn", "viser"}),
    "server": frozenset(),
}

# np.random callables that do not touch the global state: explicit generators and seeding.
ALLOWED_NP_RANDOM = frozenset(
    {"default_rng", "Generator", "SeedSequence", "BitGenerator", "PCG64", "PCG64DXSM", "Philox", "SFC64"}
)


NUMPY_RANDOM_HOMES = ("numpy", "numpy.random")


def _sources(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _file_id(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


ALL_FILES = [path for package in PACKAGES for path in _sources(package)]
LIBRARY_FILES = _sources("planner") + _sources("missions")
PLANNER_FILES = _sources("planner")


def _parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _package_of(path: Path) -> str:
    return path.relative_to(ROOT).parts[0]


def _where(path: Path, node: ast.AST) -> str:
    return f"{path.relative_to(ROOT).as_posix()}:{getattr(node, 'lineno', '?')}"


def imported_modules(path: Path, tree: ast.Module) -> list[tuple[str, ast.AST]]:
    """Absolute names of every module the file imports, anywhere in it (lazy imports included)."""
    package_parts = path.relative_to(ROOT).parent.parts
    found: list[tuple[str, ast.AST]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend((alias.name, node) for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                base: tuple[str, ...] = ()
            else:
                base = package_parts[: len(package_parts) - (node.level - 1)]
            names = [node.module] if node.module else [alias.name for alias in node.names]
            found.extend((".".join((*base, name)), node) for name in names)
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and _dotted(node.func) in {"importlib.import_module", "import_module", "__import__"}
        ):
            found.append((node.args[0].value, node))
    return found


def _dotted(node: ast.AST) -> str:
    """``a.b.c`` for a chain of attribute accesses on a name, else ''."""
    parts: list[str] = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return ""
    parts.append(node.id)
    return ".".join(reversed(parts))


def global_random_calls(tree: ast.Module) -> list[tuple[str, ast.AST]]:
    """Calls into numpy's global random state, however numpy or numpy.random was imported."""
    aliases: dict[str, str] = {}  # local name -> the numpy name it stands for
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.asname and alias.name in NUMPY_RANDOM_HOMES:
                    aliases[alias.asname] = alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module in NUMPY_RANDOM_HOMES:
            for alias in node.names:
                aliases[alias.asname or alias.name] = f"{node.module}.{alias.name}"
    found: list[tuple[str, ast.AST]] = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = _dotted(node.func)
        if not name:
            continue
        head, _, rest = name.partition(".")
        full = ".".join(filter(None, (aliases.get(head, head), rest)))
        prefix, _, function = full.rpartition(".")
        if prefix == "numpy.random" and function not in ALLOWED_NP_RANDOM:
            found.append((full, node))
    return found


def test_the_sources_are_found() -> None:
    assert PLANNER_FILES, f"no .py files under {ROOT / 'planner'}: the rules below would check nothing"


@pytest.mark.parametrize("path", ALL_FILES, ids=_file_id)
def test_imports_follow_the_dependency_direction(path: Path) -> None:
    package = _package_of(path)
    forbidden = FORBIDDEN_IMPORTS[package]
    bad = [
        f"{_where(path, node)} imports {name}"
        for name, node in imported_modules(path, _parse(path))
        if name.split(".")[0] in forbidden
    ]
    assert not bad, f"{package}/ must not import any of {sorted(forbidden)}:\n" + "\n".join(bad)


@pytest.mark.parametrize("path", ALL_FILES, ids=_file_id)
def test_module_is_named_after_one_concept(path: Path) -> None:
    assert path.name != "utils.py", f"{path.relative_to(ROOT)}: name the module after its one concept"


@pytest.mark.parametrize("path", LIBRARY_FILES, ids=_file_id)
def test_library_code_neither_prints_nor_exits(path: Path) -> None:
    bad = [
        f"{_where(path, node)} calls {_dotted(node.func)}()"
        for node in ast.walk(_parse(path))
        if isinstance(node, ast.Call) and _dotted(node.func) in {"print", "sys.exit", "exit", "quit"}
    ]
    message = "planner/ and missions/ return results or raise; they never print or exit:\n"
    assert not bad, message + "\n".join(bad)


@pytest.mark.parametrize("path", PLANNER_FILES, ids=_file_id)
def test_planner_uses_no_global_numpy_random(path: Path) -> None:
    bad = [f"{_where(path, node)} calls {name}()" for name, node in global_random_calls(_parse(path))]
    message = "pass rng: np.random.Generator instead of using numpy's global random state:\n"
    assert not bad, message + "\n".join(bad)


def test_at_most_one_server_module_imports_viser() -> None:
    importers = sorted(
        path.relative_to(ROOT).as_posix()
        for path in _sources("server")
        if any(name.split(".")[0] == "viser" for name, _ in imported_modules(path, _parse(path)))
    )
    assert len(importers) <= 1, f"only one server module may import viser, found: {importers}"


@pytest.mark.parametrize(
    ("source", "expected"),
    [
        ("import numpy as np\nnp.random.seed(0)", ["numpy.random.seed"]),
        ("import numpy as np\nnp.random.rand(3)", ["numpy.random.rand"]),
        ("import numpy\nnumpy.random.normal()", ["numpy.random.normal"]),
        ("import numpy.random as npr\nnpr.uniform()", ["numpy.random.uniform"]),
        ("from numpy import random\nrandom.randint(3)", ["numpy.random.randint"]),
        ("from numpy.random import shuffle\nshuffle([])", ["numpy.random.shuffle"]),
        ("import numpy as np\nrng = np.random.default_rng(0)\nrng.normal()", []),
        ("import numpy as np\nnp.random.Generator(np.random.PCG64(np.random.SeedSequence(1)))", []),
        ("import random\nrandom.random()", []),  # stdlib, not numpy: outside this rule
    ],
)
def test_global_random_detector(source: str, expected: list[str]) -> None:
    assert [name for name, _ in global_random_calls(ast.parse(source))] == expected


@pytest.mark.parametrize(
    ("relative_path", "source", "expected"),
    [
        ("planner/sonar.py", "from missions.schema import Mission", ["missions.schema"]),
        ("planner/sonar.py", "def f():\n    import viser", ["viser"]),
        ("missions/compile.py", "from .. import server", ["server"]),
        ("server/api/runs.py", "from ..live_view import scene", ["server.live_view"]),
        ("planner/sonar.py", "import importlib\nimportlib.import_module('httpx')", ["importlib", "httpx"]),
    ],
)
def test_import_detector(relative_path: str, source: str, expected: list[str]) -> None:
    names = [name for name, _ in imported_modules(ROOT / relative_path, ast.parse(source))]
    assert names == expected
