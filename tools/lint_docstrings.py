"""Docstring lint: every argument of the public API is documented (numpydoc 'Parameters' sections), as in python-control.

Run by ``.ci/run`` (``python tools/lint_docstrings.py``; exit status 1 and one
line per problem when a rule is broken). It was a pytest module with one test
per callable (527 of the suite's tests); the rules are unchanged:

A public callable is a function or class named in a module's ``__all__``, and every public method of such a
class (its own or inherited from a chasles base class). A class's constructor is documented by the class
docstring (protocols, which cannot be instantiated, have none). Every public callable that takes an argument
(besides ``self``/``cls``) must have a 'Parameters' section that lists each argument; ``*args`` and
``**options`` may be written with or without their stars. The constructor of a dataclass takes its fields, so
there an 'Attributes' section, the numpydoc place for fields, documents them too; fields named ``_x`` are
private and need no entry.

Every public callable's signature is annotated too (the type checker, ``mypy src``, reads the annotations):
each argument besides ``self``/``cls``, and the return (a constructor's ``-> None`` only when it takes
nothing else); see :func:`unannotated`.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
import sys
import textwrap


def _modules() -> list[str]:
    """Every public module of the package, and the compiled API (private modules and kernels aside)."""
    import pkgutil

    import chasles

    names = ["chasles"]
    for info in pkgutil.walk_packages(chasles.__path__, "chasles."):
        private = any(part.startswith("_") for part in info.name.split(".")[1:])
        if not private or info.name == "chasles._compiled.api":
            names.append(info.name)
    return [n for n in names if not n.endswith("__main__")]


MODULES = _modules()

_SECTION = re.compile(r"\n[ \t]*([A-Z][A-Za-z ]+?)[ \t]*\n[ \t]*-{3,}[ \t]*\n")


def _sections(doc: str) -> dict[str, str]:
    """The numpydoc sections of a (cleaned) docstring, title -> body."""
    parts = _SECTION.split("\n" + doc)
    return {title: body for title, body in zip(parts[1::2], parts[2::2], strict=True)}


def _entries(body: str) -> list[tuple[str, bool]]:
    """The entry lines of a section body (those at its own indentation), each with whether a description follows."""
    lines = [line for line in body.splitlines() if line.strip()]
    if not lines:
        return []
    indent = min(len(line) - len(line.lstrip()) for line in lines)
    out = []
    for i, line in enumerate(lines):
        if len(line) - len(line.lstrip()) == indent:
            nxt = lines[i + 1] if i + 1 < len(lines) else ""
            out.append((line.strip(), len(nxt) - len(nxt.lstrip()) > indent))
    return out


def _documented(doc: str, titles: tuple[str, ...] = ("Parameters", "Other Parameters")) -> set[str]:
    """Names in the 'Parameters' (and 'Other Parameters') sections of a numpydoc docstring.

    An entry is a line at the section's own indentation: ``name : type`` or a bare ``name``;
    ``q, qd : array_like, shape (6,)`` documents both ``q`` and ``qd``. Indented lines are descriptions.
    """
    names: set[str] = set()
    for title, body in _sections(doc).items():
        if title not in titles:
            continue
        for entry, _ in _entries(body):
            head = entry.split(":", 1)[0]
            for name in head.split(","):
                name = name.strip().lstrip("*")
                if re.fullmatch(r"[A-Za-z_]\w*", name):
                    names.add(name)
    return names


def _returns_value(fn) -> bool:
    """Whether ``fn``'s own body (not a nested function's) has a ``return <value>`` or a ``yield``."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    except (OSError, TypeError):
        return False
    todo = list(ast.iter_child_nodes(tree.body[0]))
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            continue
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        if isinstance(node, ast.Return) and node.value is not None:
            if not (isinstance(node.value, ast.Constant) and node.value.value is None):
                return True
        todo.extend(ast.iter_child_nodes(node))
    return False


def _arguments(fn) -> list[str]:
    return [p for p in inspect.signature(fn).parameters if p not in ("self", "cls") and not p.startswith("_")]


# Constructors written by @dataclass: their arguments are the fields.
_DATACLASS_INITS: set = set()


def _methods(cls):
    """Public methods of ``cls``: its own, then those inherited from chasles base classes."""
    seen: set[str] = set()
    for klass in inspect.getmro(cls):
        if not klass.__module__.startswith("chasles"):
            continue
        for name, attr in vars(klass).items():
            if name.startswith("_") or name in seen:
                continue
            if isinstance(attr, (staticmethod, classmethod)):
                attr = attr.__func__
            if inspect.isfunction(attr):
                seen.add(name)
                yield name, attr


def _public_callables():
    """(qualified name, callable whose signature is checked, docstring that documents it)."""
    for modname in MODULES:
        module = importlib.import_module(modname)
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if inspect.isclass(obj):
                constructs = "__init__" in vars(obj) and not getattr(obj, "_is_protocol", False)
                if obj.__module__.startswith("chasles") and constructs:
                    if dataclasses.is_dataclass(obj):
                        _DATACLASS_INITS.add(obj.__init__)
                    yield f"{modname}.{name}", obj.__init__, obj.__doc__ or ""
                for meth_name, meth in _methods(obj):
                    # An override without a docstring shows its base's (as help() does).
                    yield f"{modname}.{name}.{meth_name}", meth, inspect.getdoc(meth) or ""
            elif callable(obj):
                yield f"{modname}.{name}", obj, obj.__doc__ or ""


def unannotated(fn) -> list[str]:
    """The arguments of ``fn`` without an annotation, and ``"return"`` if its return is not annotated.

    ``self``/``cls`` need none; a constructor needs no return annotation when one of its arguments has
    one (the type checker then checks it, returning ``None``).
    """
    fn = getattr(fn, "py_func", fn)  # a numba dispatcher: the Python function it compiles
    sig = inspect.signature(fn)
    params = [p for name, p in sig.parameters.items() if name not in ("self", "cls")]
    missing = [p.name for p in params if p.annotation is inspect.Parameter.empty]
    constructor_checked = fn.__name__ == "__init__" and len(missing) < len(params)
    if sig.return_annotation is inspect.Signature.empty and not constructor_checked:
        missing.append("return")
    return missing


def annotation_problems() -> list[str]:
    """One line per public callable whose signature lacks an annotation (empty when all are annotated)."""
    out = []
    seen = 0
    for qual, fn, _doc in _public_callables():
        seen += 1
        missing = unannotated(fn)
        if missing:
            out.append(f"{qual}: not annotated: {missing}")
    if seen < 700:  # the check must see the API: a broken import would make it vacuous
        out.append(f"only {seen} public callables found, expected >= 700")
    return out


def problems() -> list[str]:
    """Every broken rule, one line each (empty when the public API is documented)."""
    cases = [(qual, fn, doc) for qual, fn, doc in _public_callables() if _arguments(fn)]
    out = []
    if len(cases) < 185:  # the lint must see the API: a broken import would make it vacuous
        out.append(f"only {len(cases)} public callables with arguments found, expected >= 185")
    for qual, fn, raw in cases:
        doc = inspect.cleandoc(raw)
        sections = _sections(doc)
        titles = ("Parameters", "Other Parameters") + (("Attributes",) if fn in _DATACLASS_INITS else ())
        if not set(titles) & set(sections):
            out.append(f"{qual}: no {' or '.join(titles)} section for {_arguments(fn)}")
            continue
        missing = [p for p in _arguments(fn) if p not in _documented(doc, titles)]
        if missing:
            out.append(f"{qual}: undocumented argument(s) {missing}")
        bare = [
            entry
            for title in ("Parameters", "Other Parameters")
            for entry, described in _entries(sections.get(title, ""))
            if not described
        ]
        if bare:
            out.append(f"{qual}: parameter entries without a description line: {bare}")
    returning = [(q, f, d) for q, f, d in cases if f.__name__ != "__init__" and _returns_value(f)]
    if len(returning) < 151:
        out.append(f"only {len(returning)} returning public callables found, expected >= 151")
    for qual, _fn, raw in returning:
        if not {"Returns", "Yields"} & set(_sections(inspect.cleandoc(raw))):
            out.append(f"{qual} returns a value but has no 'Returns' section")
    return out + annotation_problems()


def main() -> int:
    found = problems()
    for line in found:
        print(line)
    print(f"docstring lint: {len(found)} problem(s)" if found else "docstring lint: ok")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
