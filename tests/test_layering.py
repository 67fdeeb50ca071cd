"""Import layering of the packages, read from their sources with ``ast`` (nothing is imported).

(a) ``structures`` and ``aerowarp`` stand alone: neither imports the other, nor ``stability``.
(b) No module of one package imports a private name of another: a module or a name starting
    with ``_`` (``from pkg._mod import x``, ``from pkg.mod import _x``, ``from pkg import _mod``,
    ``import pkg._mod``). A package's own modules (relative or absolute imports) may.
(c) No module-level mutable cache: a module-level dict, list or set (a literal, a
    comprehension or a call of ``dict``, ``list``, ``set``, ``defaultdict``, ``OrderedDict``
    or a weak dictionary) that a function of the module mutates (item assignment or deletion,
    or a mutating method), or whose name says it is a cache (``_MODELS``, ``*CACHE*``).

Cases known to fail are marked ``xfail(strict=True)`` in ``BEING_REMOVED``: once fixed, the case
passes, the strict mark turns that into a failure, and the entry is to be deleted.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("structures", "aerowarp", "stability")
STANDALONE = {"structures": {"aerowarp", "stability"}, "aerowarp": {"structures", "stability"}}

# "<rule>:<module path>" of the violations that are being removed (strict xfail). The imports
# of private names in stability/mapping.py and stability/timedomain.py and the module-level
# _MODELS of stability/static.py are gone already.
BEING_REMOVED: set[str] = {
}


def _modules(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


MODULES = [p for pkg in PACKAGES for p in _modules(pkg)]


def _cases(rule: str, paths: list[Path]):
    out = []
    for path in paths:
        ident = f"{rule}:{_rel(path)}"
        marks = ([pytest.mark.xfail(strict=True, reason="being removed: delete its BEING_REMOVED entry")]
                 if ident in BEING_REMOVED else [])
        out.append(pytest.param(path, id=_rel(path), marks=marks))
    return out


# ----------------------------------------------------------------------------- scanning
def imported_modules(tree: ast.AST) -> list[tuple[int, str, list[str]]]:
    """Absolute imports anywhere in ``tree`` (function-level ones too):
    ``(line, module, names imported from it)``; ``import a.b`` gives ``("a.b", [])``."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, alias.name, []) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module, [alias.name for alias in node.names]))
    return sorted(out)


def _private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def cross_package_imports(source: str, own: str, forbidden: set[str]) -> list[str]:
    """Imports of the packages ``forbidden`` in ``source`` (a module of package ``own``)."""
    tree = ast.parse(source)
    return [f"line {line}: {module}" for line, module, _ in imported_modules(tree)
            if module.split(".")[0] in forbidden - {own}]


def private_imports(source: str, own: str) -> list[str]:
    """Imports in ``source`` (a module of package ``own``) of private modules or names of the
    other packages."""
    found = []
    for line, module, names in imported_modules(ast.parse(source)):
        parts = module.split(".")
        if parts[0] not in PACKAGES or parts[0] == own:
            continue
        bad = [p for p in parts[1:] if _private(p)] + [n for n in names if _private(n)]
        if bad:
            found.append(f"line {line}: {module} ({', '.join(bad)})")
    return found


_MUTABLE_CALLS = {"dict", "list", "set", "defaultdict", "OrderedDict", "Counter",
                  "WeakValueDictionary", "WeakKeyDictionary", "WeakSet"}
_MUTATORS = {"update", "setdefault", "pop", "popitem", "clear", "append", "extend", "insert",
             "remove", "add", "discard", "__setitem__"}
_CACHE_NAME = re.compile(r"^_?MODELS$|CACHE|_cache$", re.IGNORECASE)


def _mutable_value(value: ast.AST | None) -> bool:
    if isinstance(value, (ast.Dict, ast.List, ast.Set, ast.DictComp, ast.ListComp, ast.SetComp)):
        return True
    if isinstance(value, ast.Call):
        func = value.func
        name = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""
        return name in _MUTABLE_CALLS
    return False


def _mutated_names(tree: ast.Module) -> set[str]:
    """Names that some function of the module mutates in place."""
    names = set()
    for func in ast.walk(tree):
        if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        for node in ast.walk(func):
            if (isinstance(node, ast.Subscript) and isinstance(node.ctx, (ast.Store, ast.Del))
                    and isinstance(node.value, ast.Name)):
                names.add(node.value.id)
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr in _MUTATORS and isinstance(node.func.value, ast.Name)):
                names.add(node.func.value.id)
    return names


def module_caches(source: str) -> list[str]:
    """Module-level mutable containers that are mutated by a function or named as caches."""
    tree = ast.parse(source)
    mutated = _mutated_names(tree)
    found = []
    for node in tree.body:
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign):
            targets, value = [node.target], node.value
        else:
            continue
        if not _mutable_value(value):
            continue
        for target in targets:
            if not isinstance(target, ast.Name):
                continue
            if target.id in mutated:
                found.append(f"line {node.lineno}: {target.id} (mutated in a function)")
            elif _CACHE_NAME.search(target.id):
                found.append(f"line {node.lineno}: {target.id} (named as a cache)")
    return found


# ----------------------------------------------------------------------------- the rules
@pytest.mark.parametrize("path", _cases("standalone", [p for pkg in STANDALONE for p in _modules(pkg)]))
def test_leaf_packages_import_no_other_package(path):
    own = _rel(path).split("/")[0]
    found = cross_package_imports(path.read_text(), own, STANDALONE[own])
    assert not found, f"{_rel(path)} imports {sorted(STANDALONE[own])}: {found}"


@pytest.mark.parametrize("path", _cases("private", MODULES))
def test_no_private_names_of_another_package(path):
    own = _rel(path).split("/")[0]
    found = private_imports(path.read_text(), own)
    assert not found, f"{_rel(path)} imports private names of another package: {found}"


@pytest.mark.parametrize("path", _cases("cache", MODULES))
def test_no_module_level_mutable_cache(path):
    found = module_caches(path.read_text())
    assert not found, f"{_rel(path)} keeps module-level mutable state: {found}"


def test_being_removed_names_existing_cases():
    rules = {"standalone", "private", "cache"}
    stale = sorted(e for e in BEING_REMOVED
                   if e.split(":", 1)[0] not in rules or not (ROOT / e.split(":", 1)[1]).exists())
    assert not stale, f"BEING_REMOVED entries that match no case: {stale}"


# ----------------------------------------------------------------------------- the scanner itself
def test_scanner_flags_each_kind_of_violation():
    assert len(MODULES) > 20 and all(any(_rel(p).startswith(pkg) for p in MODULES) for pkg in PACKAGES)
    leaf = "import numpy\ndef f():\n    import stability.cases\nfrom aerowarp import Lattice\n"
    assert cross_package_imports(leaf, "structures", STANDALONE["structures"]) == [
        "line 3: stability.cases", "line 4: aerowarp"]
    private = ("from structures._rotation import crv_to_matrix\n"
               "from structures.beam import _shape_functions, Beam\n"
               "from aerowarp import _far_wake\n"
               "import aerowarp._device as dev\n"
               "from structures import __version__, rotation\n"
               "from stability._reference import table\n"
               "from ._reference import table\n")
    assert private_imports(private, "stability") == [
        "line 1: structures._rotation (_rotation)", "line 2: structures.beam (_shape_functions)",
        "line 3: aerowarp (_far_wake)", "line 4: aerowarp._device (_device)"]
    caches = ("_MODELS = {}\n"
              "TABLE: dict = dict()\n"
              "ORDER = ['a', 'b']\n"
              "_STEPS = []\n"
              "CHORD = 0.1\n"
              "def remember(x):\n"
              "    TABLE[id(x)] = x\n"
              "    _STEPS.append(x)\n"
              "    return ORDER[0]\n")
    assert module_caches(caches) == ["line 1: _MODELS (named as a cache)",
                                     "line 2: TABLE (mutated in a function)",
                                     "line 4: _STEPS (mutated in a function)"]
