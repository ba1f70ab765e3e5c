"""The project's own import graph, read from the source files (nothing is imported).

One abstraction: :func:`dependencies` maps a project module to the project modules it imports,
function-local imports included.  Two users: the numba cache, whose key must change when any
source that compiled code depends on changes (:func:`fingerprint`), and the layering test, which
asserts that the graph has no cycle and that the engines import nothing of the application.
"""
from __future__ import annotations

import ast
import functools
import hashlib
import importlib.util
from pathlib import Path

__all__ = ["ROOT", "module_file", "imports_of", "dependencies", "fingerprint", "project_modules"]

ROOT = "roughgas"


@functools.lru_cache(maxsize=None)
def _package_dir(name: str) -> Path | None:
    """The folder of a project package.  A subpackage of the root is asked of the import
    system (the installation maps ``roughgas.fast`` to the top-level folder ``fast/``), which
    imports only the root package; deeper packages are folders inside those."""
    parts = name.split(".")
    if len(parts) <= 2:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            return None
        return Path(list(spec.submodule_search_locations)[0])
    parent = _package_dir(".".join(parts[:-1]))
    if parent is None:
        return None
    d = parent / parts[-1]
    return d if (d / "__init__.py").exists() else None


def module_file(name: str) -> Path | None:
    """The source file of a project module or package, or None if there is none."""
    if name != ROOT and not name.startswith(ROOT + "."):
        return None
    d = _package_dir(name)
    if d is not None:
        return d / "__init__.py"
    parent, _, leaf = name.rpartition(".")
    pd = _package_dir(parent) if parent else None
    if pd is None:
        return None
    f = pd / f"{leaf}.py"
    return f if f.exists() else None


def imports_of(name: str, path: Path | None = None, templates: bool = False) -> set[str]:
    """The project modules that module ``name`` (file ``path``) imports anywhere in its text.
    ``from a import b`` counts as an import of ``a.b`` where that is a module, else of ``a``;
    with ``templates``, so do the templates a module names in ``__templates__`` (source it reads
    as text to generate code from: a dependency of its compiled code, not an import)."""
    path = path or module_file(name)
    tree = ast.parse(Path(path).read_text(), filename=str(path))
    is_pkg = Path(path).name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    found = set()
    for node in tree.body if templates else ():
        # a module that generates code from templates names them: __templates__ = ("_variant",)
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__templates__"
                                                for t in node.targets):
            for leaf in ast.literal_eval(node.value):
                found.add(f"{package}.{leaf}")
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == ROOT or a.name.startswith(ROOT + "."):
                    found.add(a.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not (mod == ROOT or mod.startswith(ROOT + ".")):
                continue
            for a in node.names:
                sub = f"{mod}.{a.name}"
                found.add(sub if module_file(sub) is not None else mod)
    found.discard(name)
    return found


def dependencies(name: str) -> set[str]:
    """Every project module whose source ``name`` depends on: what it imports, directly or
    through others, and the templates it generates code from (itself included)."""
    seen, todo = set(), [name]
    while todo:
        m = todo.pop()
        if m in seen or module_file(m) is None:
            continue
        seen.add(m)
        todo.extend(imports_of(m, templates=True))
    return seen


def fingerprint(names, extra: bytes = b"") -> str:
    """A short hash of the sources of ``names`` and of everything they import."""
    mods = set()
    for n in names:
        mods |= dependencies(n)
    h = hashlib.sha256(extra)
    for m in sorted(mods):
        h.update(m.encode())
        h.update(module_file(m).read_bytes())
    return h.hexdigest()[:16]


def project_modules() -> list[str]:
    """Every module of the installed project, subpackages at any depth included."""
    out = []
    todo = [ROOT, *(f"{ROOT}.{p}" for p in ("core", "reference", "fast", "dsmc", "theory", "verification"))]
    seen = set()
    while todo:
        pkg = todo.pop(0)
        d = _package_dir(pkg)
        if d is None or pkg in seen:
            continue
        seen.add(pkg)
        for f in sorted(d.glob("*.py")):
            out.append(pkg if f.name == "__init__.py" else f"{pkg}.{f.stem}")
        todo.extend(f"{pkg}.{sub.name}" for sub in sorted(d.iterdir())
                    if sub.is_dir() and (sub / "__init__.py").exists())
    return out
