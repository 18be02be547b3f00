"""Which project source a stage kind's result depends on: the modules its stage and config modules reach.

Found statically (no import, so the driver stays torch-free): every `import` / `from … import` anywhere in a module
(function-level imports included) and every string naming a module of the project (rsl_rl builds models from
"package.module:Class" strings), followed transitively within the project packages. A package's data files
(MJCF, YAML) count for every reached module of it. Editing the evaluation code then leaves the experts cached.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import re
from functools import lru_cache
from pathlib import Path

_DATA_SUFFIXES = (".yaml", ".yml", ".xml", ".json")


_NOT_DEPENDENCIES = ("stages.base",)  # the kind registry names every stage module; no one kind depends on them all


@lru_cache(maxsize=None)
def _package_root(top: str) -> Path | None:
    spec = importlib.util.find_spec(top)  # a top-level name: found without importing anything
    return Path(spec.origin).parent if spec and spec.origin else None


def _file_of(module: str) -> Path | None:
    """The module's source file by path (importing `a.b` to ask would run a/__init__ and whatever it imports)."""
    top, *rest = module.split(".")
    root = _package_root(top)
    if root is None:
        return None
    base = root.joinpath(*rest)
    for path in (base / "__init__.py", base.with_suffix(".py")):
        if path.is_file():
            return path
    return None  # a name imported from a module (a class), not a module


def _referenced(tree: ast.AST, module: str, is_package: bool, packages: tuple[str, ...]) -> set[str]:
    names = re.compile(rf"^(?:{'|'.join(map(re.escape, packages))})(?:\.\w+)*(?::\w+)?$")
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = module.split(".")[: len(module.split(".")) - node.level + (1 if is_package else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            out.update(f"{target}.{a.name}" for a in node.names)  # `from pkg import submodule`
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and names.match(node.value) \
                and module not in _NOT_DEPENDENCIES:
            out.add(node.value.split(":")[0])
    return {m for m in out if m.split(".")[0] in packages}


def module_closure(entries: tuple[str, ...], packages: tuple[str, ...]) -> dict[str, Path]:
    """module name -> source file, for every project module reachable from `entries` (their parents included:
    importing a.b.c runs a/__init__ and a/b/__init__)."""
    found: dict[str, Path] = {}
    todo = list(entries)
    while todo:
        module = todo.pop()
        if module in found:
            continue
        path = _file_of(module)
        if path is None:
            continue
        found[module] = path
        parts = module.split(".")
        todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
        tree = ast.parse(path.read_text(), str(path))
        todo.extend(_referenced(tree, module, path.name == "__init__.py", packages))
    return found


def closure_hash(entries: tuple[str, ...], packages: tuple[str, ...]) -> str:
    files = module_closure(entries, packages)
    dirs = {p.parent for p in files.values()}
    data = [f for d in dirs for f in d.iterdir() if f.suffix in _DATA_SUFFIXES]
    h = hashlib.sha256()
    for name, path in sorted(files.items()) + sorted((str(f), f) for f in data):
        h.update(f"{name}\0".encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]
