"""What compiled code can reach: the source files a cached numba kernel depends on.

numba's cache checks only the file that defines a compiled function; the constants it freezes
and the compiled functions it calls may live elsewhere.  :func:`reachable_sources` finds those
files by reading the sources (nothing is imported), starting from the compiled code:

* every function decorated with a numba decorator (``@njit``, ``@jit``, ``@vectorize``, ...,
  whether the name comes from numba or :mod:`mfi.jit`), every module-level name bound to a call
  of one (``g = njit(f)``), and every top-level function or class that makes compiled functions
  (a factory such as :func:`mfi.dispatch.compiled_dispatch`, whose closures are compiled);
* from there, every name a followed statement uses, resolved in the module that binds it: a
  module-level constant and the expression that defines it, a function or class (its whole
  body), the module-level statements that fill it (``LAWS.add(...)``, ``X[k] = v``, a decorator
  naming it), a name imported from a package module (resolved in that module, so re-exports are
  followed to their origin), ``module.NAME`` of an imported package module, and a name that is a
  package module itself (that module's compiled code).

Names of other packages (numpy, math, numba) end the search.  What fills a registry is found in
the modules through which compiled code reaches it (where it is bound or imported); the parts a
registry holds for a dispatch are compiled functions, hashed as roots in any case.  Imports
inside a Python function are not followed unless something compiled uses that function.  The
result over-approximates (a local variable that shadows a module-level name is followed too),
which costs at most a needless recompile; it never leaves out a file whose edit could change
compiled code reached through names.

This module imports nothing of the package, so that :mod:`mfi.codehash` can use it before any
kernel is compiled.
"""

from __future__ import annotations

import ast
from pathlib import Path

__all__ = ["JIT_DECORATORS", "reachable_sources"]

#: Names (last part of a dotted name) that make a function compiled code.
JIT_DECORATORS = frozenset({"njit", "jit", "vectorize", "guvectorize", "cfunc", "stencil",
                            "generated_jit", "overload", "overload_method", "register_jitable",
                            "intrinsic"})
# a file without any of these words holds no compiled code (a cheap test before parsing)
_WORDS = ("jit", "vectorize", "cfunc", "stencil", "overload", "intrinsic")


def _is_jit(node: ast.expr) -> bool:
    """``njit``, ``numba.njit``, ``njit(cache=True)``, ``njit(cache=True)(f)``."""
    if isinstance(node, ast.Call):
        return _is_jit(node.func)
    if isinstance(node, ast.Attribute):
        return node.attr in JIT_DECORATORS
    return isinstance(node, ast.Name) and node.id in JIT_DECORATORS


def _holds_compiled(stmt: ast.stmt) -> bool:
    """A statement that decorates or compiles a function, anywhere inside it."""
    for node in ast.walk(stmt):
        if isinstance(node, ast.FunctionDef) and any(map(_is_jit, node.decorator_list)):
            return True
        if isinstance(node, ast.Call) and _is_jit(node):
            return True
    return False


def _base_name(node: ast.expr) -> str | None:
    """``LAWS`` of ``LAWS.add(...)``, ``LAWS[k]``, ``LAWS.x.y``; None for other expressions."""
    while isinstance(node, ast.Attribute | ast.Subscript | ast.Call | ast.Starred):
        node = node.func if isinstance(node, ast.Call) else node.value
    return node.id if isinstance(node, ast.Name) else None


def _chain(node: ast.Attribute) -> list[str] | None:
    """``a.b.c`` -> ``["a", "b", "c"]``; None if the chain does not start at a name."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return [node.id, *reversed(parts)]


def _module_level(body: list[ast.stmt]):
    """Statements run at import time: the body and the blocks of ``if``/``try``/``with``/loops,
    not the bodies of functions and classes."""
    for stmt in body:
        yield stmt
        if isinstance(stmt, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            continue
        for block in ("body", "orelse", "finalbody"):
            yield from _module_level(getattr(stmt, block, []))
        for handler in getattr(stmt, "handlers", []):
            yield from _module_level(handler.body)


class _Module:
    """The module-level bindings of one source file.

    Attributes
    ----------
    imports : dict
        Local name -> ``(module, attribute)``; attribute None where the name is the module.
    binds, fills : dict
        Local name -> the statements that bind it, and those that change it in place.
    stars : list of str
        Modules imported with ``*``.
    roots : list of str
        Names of the statements that hold compiled code.
    """

    def __init__(self, name: str, path: Path, is_package: bool):
        self.name, self.path = name, path
        self.package = name if is_package else name.rpartition(".")[0]
        self.imports: dict[str, tuple[str, str | None]] = {}
        self.binds: dict[str, list[ast.stmt]] = {}
        self.fills: dict[str, list[ast.stmt]] = {}
        self.stars: list[str] = []
        self.roots: list[str] = []
        self.calls: list[ast.Expr] = []
        for stmt in _module_level(ast.parse(path.read_bytes(), str(path)).body):
            self._index(stmt)

    def _absolute(self, node: ast.ImportFrom) -> str:
        if not node.level:
            return node.module or ""
        base = self.package.split(".")
        base = base[:len(base) - (node.level - 1)]
        return ".".join(base + ([node.module] if node.module else []))

    def _target(self, target: ast.expr, stmt: ast.stmt) -> list[str]:
        """Record what assigning to ``target`` binds or fills; the names bound."""
        if isinstance(target, ast.Name):
            self.binds.setdefault(target.id, []).append(stmt)
            return [target.id]
        if isinstance(target, ast.Tuple | ast.List):
            return [n for t in target.elts for n in self._target(t, stmt)]
        if isinstance(target, ast.Starred):
            return self._target(target.value, stmt)
        base = _base_name(target)
        if base is not None:
            self.fills.setdefault(base, []).append(stmt)
        return []

    def _index(self, stmt: ast.stmt) -> None:
        if isinstance(stmt, ast.Import):
            for a in stmt.names:
                if a.asname:
                    self.imports[a.asname] = (a.name, None)
                else:
                    top = a.name.partition(".")[0]
                    self.imports[top] = (top, None)
        elif isinstance(stmt, ast.ImportFrom):
            module = self._absolute(stmt)
            for a in stmt.names:
                if a.name == "*":
                    self.stars.append(module)
                else:
                    self.imports[a.asname or a.name] = (module, a.name)
        elif isinstance(stmt, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            self.binds.setdefault(stmt.name, []).append(stmt)
            for d in stmt.decorator_list:  # @REGISTRY.add(...) fills REGISTRY
                base = _base_name(d)
                if base is not None and not _is_jit(d):
                    self.fills.setdefault(base, []).append(stmt)
            if _holds_compiled(stmt):
                self.roots.append(stmt.name)
        elif isinstance(stmt, ast.Assign | ast.AnnAssign | ast.AugAssign):
            targets = stmt.targets if isinstance(stmt, ast.Assign) else [stmt.target]
            bound = [n for t in targets for n in self._target(t, stmt)]
            if stmt.value is not None and _holds_compiled(stmt):
                self.roots.extend(bound)
        elif isinstance(stmt, ast.Expr | ast.Delete):
            if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Call):
                self.calls.append(stmt)
            for node in [stmt.value] if isinstance(stmt, ast.Expr) else stmt.targets:
                base = _base_name(node)
                if base is not None:
                    self.fills.setdefault(base, []).append(stmt)
        elif isinstance(stmt, ast.For | ast.AsyncFor):
            self._target(stmt.target, stmt)
        elif isinstance(stmt, ast.With | ast.AsyncWith):
            for item in stmt.items:
                if item.optional_vars is not None:
                    self._target(item.optional_vars, stmt)


class _Tracer:
    """Follows names from the compiled code of the package under ``root``."""

    def __init__(self, root: Path):
        self.root, self.package = root, root.name
        self._modules: dict[str, _Module | None] = {}
        self.files: set[Path] = set()
        self._seen: set[tuple[str, str]] = set()
        self._todo: list[tuple[str, str]] = []

    def module(self, dotted: str) -> _Module | None:
        """The parsed package module ``dotted``; None outside the package or for no file."""
        if dotted not in self._modules:
            parts = dotted.split(".")
            found = None
            if parts[0] == self.package:
                base = self.root.joinpath(*parts[1:])
                for path, is_package in ((base / "__init__.py", True),
                                         (base.with_suffix(".py"), False)):
                    if (len(parts) > 1 or is_package) and path.is_file():
                        found = _Module(dotted, path, is_package)
                        break
            self._modules[dotted] = found
        return self._modules[dotted]

    def run(self) -> list[Path]:
        for path in sorted(self.root.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            if any(w in path.read_text() for w in _WORDS):
                rel = path.relative_to(self.root).with_suffix("").parts
                dotted = ".".join((self.package, *rel[:len(rel) - (rel[-1] == "__init__")]))
                m = self.module(dotted)
                if m is not None:
                    self._todo.extend((dotted, r) for r in m.roots)
        while self._todo:
            self._resolve(*self._todo.pop())
        return sorted(self.files)

    def _whole_module(self, dotted: str) -> None:
        m = self.module(dotted)
        if m is not None:
            self.files.add(m.path)
            self._todo.extend((dotted, r) for r in m.roots)

    def _resolve(self, dotted: str, name: str) -> None:
        if (dotted, name) in self._seen:
            return
        self._seen.add((dotted, name))
        m = self.module(dotted)
        if m is None:
            return
        self.files.add(m.path)
        if name in m.imports:
            source, attr = m.imports[name]
            if attr is None or self.module(f"{source}.{attr}") is not None:
                self._whole_module(source if attr is None else f"{source}.{attr}")
            else:
                self._todo.append((source, attr))
        for stmt in m.binds.get(name, []) + m.fills.get(name, []) + self._filling(m, name):
            self._follow(m, stmt)
        if name not in m.imports and name not in m.binds:
            self._todo.extend((s, name) for s in m.stars)

    def _filling(self, m: _Module, name: str) -> list[ast.stmt]:
        """The module-level calls of ``m`` that may fill ``name``: those that name it, and
        those of a function (of ``m`` or imported from a package module) whose body names it
        (``register(lqr.LAW)``, where ``register`` adds to the registry)."""
        origin = m.imports.get(name, (None, name))[1] or name
        out = []
        for stmt in m.calls:
            if any(isinstance(n, ast.Name) and n.id == name for n in ast.walk(stmt)):
                out.append(stmt)
                continue
            f = _base_name(stmt.value.func)
            where, fname = m, f
            if f in m.imports:
                source, fname = m.imports[f]
                where = self.module(source) if fname is not None else None
            body = [] if where is None else where.binds.get(fname, [])
            if any(isinstance(n, ast.Name) and n.id == origin
                   for d in body if isinstance(d, ast.FunctionDef) for n in ast.walk(d)):
                out.append(stmt)
        return out

    def _follow(self, m: _Module, stmt: ast.stmt) -> None:
        """Queue every name ``stmt`` uses, and ``module.NAME`` of imported package modules."""
        for node in ast.walk(stmt):
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load):
                self._todo.append((m.name, node.id))
            elif isinstance(node, ast.Attribute):
                chain = _chain(node)
                target = None if chain is None else m.imports.get(chain[0])
                if target is not None:  # x.NAME of an imported module x (else: nothing)
                    source, attr = target
                    self._attribute(source if attr is None else f"{source}.{attr}", chain[1:])

    def _attribute(self, dotted: str, attrs: list[str]) -> None:
        """``dotted.a.b...``: the deepest package module named, then the name in it."""
        if self.module(dotted) is None:
            return
        for a in attrs:
            if self.module(f"{dotted}.{a}") is None:
                self._todo.append((dotted, a))
                return
            dotted = f"{dotted}.{a}"
            self._whole_module(dotted)


def reachable_sources(root: str | Path) -> list[Path]:
    """The ``.py`` files of the package in ``root`` that its compiled code can reach (sorted).

    Parameters
    ----------
    root : str or Path
        The package folder (its name is the package name: ``.../site-packages/mfi``).

    Returns
    -------
    list of Path
        The files that hold compiled code and those that bind a name compiled code reaches.
    """
    return _Tracer(Path(root)).run()
