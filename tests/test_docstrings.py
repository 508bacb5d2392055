"""Every public name documents its parameters in numpydoc form.

Modelled on python-control's ``control/tests/docstrings_test.py``: walk the
package, and for every name listed in every module's ``__all__`` compare the
docstring with the signature.  Unlike that test, every finding fails (none is
only a warning), the ``Parameters`` entries are found by parsing the numpydoc
sections rather than by a regular expression over the whole docstring, and
stale entries (a documented parameter the signature no longer has) fail too.

For a function or method:

* it has its own docstring, laid out in known numpydoc sections
  (``Name`` underlined by at least as many ``-``);
* every parameter of ``inspect.signature`` except ``self``/``cls`` has an
  entry ``name : type`` followed by an indented description in
  ``Parameters`` or ``Other Parameters`` (``*args`` and ``**kwargs`` by
  those names, the type optional); an entry for a parameter with a default
  says ``default``;
* no entry names a parameter that is not in the signature;
* if it returns something other than ``None`` (its return annotation, or a
  ``return <value>`` / ``yield`` in its source when unannotated) it has a
  ``Returns`` or ``Yields`` section;
* every lqverify exception class it raises directly (``raise X(...)`` in its
  source, not caught by an enclosing ``try`` of the same function) is named
  in a ``Raises`` section.

Parameters whose names start with ``_`` are private and not checked.

For a class, the class docstring documents the constructor the same way
(``Attributes`` counts as well as ``Parameters``, as dataclasses document
their fields there; a parameter may appear in both, and its default is
then stated in the ``Parameters`` entry); an ``Attributes`` entry that is
not a parameter must name an attribute the class has (a field, a
property, an annotation or a ``self.x`` set in ``__init__``); a dataclass
documents every public field; the ``Raises``
rule looks at its own ``__init__``/``__post_init__``; and every public
method and property defined in the class is checked as above (a property
needs only a docstring, and its own entry is not required in ``Attributes``).

Skipped by rule, not by list: names that are not callable (constants, type
aliases) and objects defined outside lqverify (``__module__`` not under
``lqverify``, e.g. numpy re-exports).  There is no hand-made skip list.
"""

from __future__ import annotations

import ast
import builtins
import dataclasses
import functools
import importlib
import inspect
import pkgutil
import re
import textwrap
from dataclasses import dataclass

import pytest

import lqverify

# ---------------------------------------------------------------------------
# A small numpydoc section parser.
# ---------------------------------------------------------------------------

#: The section titles numpydoc knows; any other underlined title fails.
KNOWN_SECTIONS = (
    "Parameters", "Other Parameters", "Attributes", "Methods", "Returns",
    "Yields", "Receives", "Raises", "Warns", "Warnings", "See Also", "Notes",
    "References", "Examples",
)
PARAMETER_SECTIONS = ("Parameters", "Other Parameters")
CLASS_PARAMETER_SECTIONS = ("Parameters", "Other Parameters", "Attributes")


@dataclass
class Entry:
    """One entry of a list section: ``names : type`` and its description."""

    names: list[str]
    type: str
    description: str
    header: str


def parse_sections(doc: str) -> tuple[dict[str, list[str]], list[str]]:
    """Split a cleaned docstring into ``{title: body lines}``.

    A section header is an unindented line followed by a line of only ``-``
    at least as long as it (numpydoc's rule).  Returns the sections and the
    problems found (unknown or repeated titles).
    """
    lines = doc.splitlines()
    sections: dict[str, list[str]] = {}
    problems: list[str] = []
    current: str | None = None
    i = 0
    while i < len(lines):
        line = lines[i]
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        title = line.strip()
        if (title and line == line.lstrip() and set(nxt.strip()) == {"-"}
                and nxt == nxt.lstrip() and len(nxt.strip()) >= len(title)):
            if title not in KNOWN_SECTIONS:
                problems.append(f"unknown section {title!r} (numpydoc knows {', '.join(KNOWN_SECTIONS)})")
            if title in sections:
                problems.append(f"section {title!r} appears twice")
            current = title
            sections.setdefault(title, [])
            i += 2
            continue
        if current is not None:
            sections[current].append(line)
        i += 1
    return sections, problems


def parse_entries(body: list[str]) -> list[Entry]:
    """The entries of a list section (Parameters, Returns, Raises, ...).

    An entry starts at an unindented line ``name1, name2 : type`` (or only
    ``name``); the indented lines after it are its description.
    """
    entries: list[Entry] = []
    for line in body:
        if not line.strip():
            if entries:
                entries[-1].description += "\n"
            continue
        if line == line.lstrip():
            header = line.strip()
            names_part, sep, type_part = header.partition(" : ")
            if not sep and header.endswith(" :"):
                names_part, type_part = header[:-2], ""
            names = [n.strip() for n in names_part.split(",") if n.strip()]
            entries.append(Entry(names, type_part.strip(), "", header))
        elif entries:
            entries[-1].description += line.strip() + "\n"
    return entries


# ---------------------------------------------------------------------------
# What a callable needs.
# ---------------------------------------------------------------------------


def _source_tree(func) -> ast.AST | None:
    try:
        source = inspect.getsource(func)
    except (OSError, TypeError):
        return None
    return ast.parse(textwrap.dedent(source))


def _outer_function(tree: ast.AST | None) -> ast.AST | None:
    if tree is None:
        return None
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            return node
    return None


def _own_nodes(fn: ast.AST):
    """Nodes of ``fn``'s body, not descending into nested functions or classes."""
    stack = list(ast.iter_child_nodes(fn))
    while stack:
        node = stack.pop()
        yield node
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
            stack.extend(ast.iter_child_nodes(node))


def returns_value(func) -> bool:
    """Whether ``func`` returns something other than ``None``."""
    annotation = inspect.signature(func).return_annotation
    if annotation is not inspect.Signature.empty:
        return annotation not in (None, "None", "NoReturn", "Never", "typing.NoReturn")
    fn = _outer_function(_source_tree(inspect.unwrap(func)))
    if fn is None:
        return False
    for node in _own_nodes(fn):
        if isinstance(node, (ast.Yield, ast.YieldFrom)):
            return True
        if isinstance(node, ast.Return) and node.value is not None and not (
                isinstance(node.value, ast.Constant) and node.value.value is None):
            return True
    return False


def _resolve(expr: ast.AST, namespace: dict):
    if isinstance(expr, ast.Call):
        return _resolve(expr.func, namespace)
    if isinstance(expr, ast.Name):
        return namespace.get(expr.id, getattr(builtins, expr.id, None))
    if isinstance(expr, ast.Attribute):
        base = _resolve(expr.value, namespace)
        return getattr(base, expr.attr, None) if base is not None else None
    return None


def _caught(handler: ast.ExceptHandler, namespace: dict) -> tuple[type, ...]:
    if handler.type is None:
        return (BaseException,)
    types = handler.type.elts if isinstance(handler.type, ast.Tuple) else [handler.type]
    out = tuple(t for t in (_resolve(e, namespace) for e in types) if inspect.isclass(t))
    return out


def raised_lqverify_errors(func) -> set[str]:
    """Names of the lqverify exception classes ``func`` raises directly.

    A ``raise`` inside a ``try`` whose ``except`` catches the class does not
    count (it does not leave ``func``); one in a nested helper does (the
    helper raises through ``func``).
    """
    func = inspect.unwrap(func)
    fn = _outer_function(_source_tree(func))
    if fn is None:
        return set()
    namespace = getattr(func, "__globals__", {})
    out = set()

    def visit(node: ast.AST, caught: tuple[type, ...]) -> None:
        if isinstance(node, ast.Try):
            inner = caught + tuple(t for h in node.handlers for t in _caught(h, namespace))
            for child in node.body:
                visit(child, inner)
            for child in [*node.handlers, *node.orelse, *node.finalbody]:
                visit(child, caught)
            return
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = _resolve(node.exc, namespace)
            if (inspect.isclass(exc) and issubclass(exc, BaseException)
                    and exc.__module__.startswith("lqverify") and not issubclass(exc, caught)):
                out.add(exc.__name__)
        for child in ast.iter_child_nodes(node):
            visit(child, caught)

    visit(fn, ())
    return out


def _own_doc(obj) -> str | None:
    """``obj``'s own docstring, cleaned; ``None`` when it has none.

    Not ``inspect.getdoc``, which falls back to a base class's docstring;
    and the ``Name(field: type, ...)`` text dataclasses write when a class
    has no docstring does not count.
    """
    doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    if not doc or not doc.strip():
        return None
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and doc.startswith(obj.__name__ + "("):
        return None
    return inspect.cleandoc(doc)


def _param_doc_name(param: inspect.Parameter) -> str:
    if param.kind is inspect.Parameter.VAR_POSITIONAL:
        return "*" + param.name
    if param.kind is inspect.Parameter.VAR_KEYWORD:
        return "**" + param.name
    return param.name


def check_parameters(params: list[inspect.Parameter], sections: dict[str, list[str]],
                     allowed_sections, *, extra_known=frozenset(),
                     required_extra=()) -> list[str]:
    """Problems with the parameter entries of ``sections`` against ``params``.

    ``extra_known`` are names an ``Attributes`` entry may document besides
    the parameters (class attributes, properties); ``required_extra`` are
    names that must be documented although not parameters (dataclass fields
    outside ``__init__``).
    """
    problems = []
    # name -> [(section, entry)]; a class may document a constructor
    # parameter in Parameters and the attribute it becomes in Attributes.
    documented: dict[str, list[tuple[str, Entry]]] = {}
    for title in allowed_sections:
        for entry in parse_entries(sections.get(title, [])):
            for name in entry.names:
                if any(t == title for t, _ in documented.get(name, [])):
                    problems.append(f"{name!r} is documented twice in {title}")
                documented.setdefault(name, []).append((title, entry))
    wanted = {}
    for p in params:
        if p.name in ("self", "cls") and p.kind is p.POSITIONAL_OR_KEYWORD:
            continue
        if p.name.startswith("_"):  # private (e.g. a dataclass's cache field): not API
            continue
        wanted[_param_doc_name(p)] = p
    for name in wanted:
        if name not in documented:
            problems.append(f"parameter {name!r} is not documented in {' or '.join(allowed_sections)}")
    for name in required_extra:
        if name not in documented and name not in wanted:
            problems.append(f"field {name!r} is not documented in {' or '.join(allowed_sections)}")
    for name, places in documented.items():
        p = wanted.get(name)
        for title, entry in places:
            if p is None:
                if title == "Attributes" and (name in extra_known or name in required_extra):
                    continue
                hint = ""
                if ":" in entry.header and " : " not in entry.header:
                    hint = " (numpydoc wants 'name : type', with spaces around the colon)"
                problems.append(f"{title} documents {name!r}, which is not a parameter{hint}")
                continue
            if not entry.type and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                # numpydoc lets ``*args`` and ``**kwargs`` go without a type
                problems.append(f"{name!r} has no type (numpydoc: 'name : type')")
            if not entry.description.strip():
                problems.append(f"{name!r} has no description")
        # The default is stated where the parameter is documented as one
        # (an Attributes entry describes the attribute, not the argument).
        as_param = [e for t, e in places if t != "Attributes"]
        if p is not None and as_param and p.default is not inspect.Parameter.empty and \
                not any("default" in (e.type + " " + e.description).lower() for e in as_param):
            problems.append(f"{name!r} has a default ({p.default!r}) that its entry does not state")
    return problems


def check_function(func) -> list[str]:
    """Every problem of ``func``'s docstring; an empty list when it is fine."""
    doc = _own_doc(func)
    if doc is None:
        return ["no docstring"]
    sections, problems = parse_sections(doc)
    sig = inspect.signature(func)
    problems += check_parameters(list(sig.parameters.values()), sections, PARAMETER_SECTIONS)
    if returns_value(func) and not ({"Returns", "Yields"} & sections.keys()):
        problems.append("returns a value but has no Returns (or Yields) section")
    problems += _check_raises(raised_lqverify_errors(func), sections)
    return problems


def _check_raises(raised: set[str], sections) -> list[str]:
    if not raised:
        return []
    if "Raises" not in sections:
        return [f"raises {', '.join(sorted(raised))} but has no Raises section"]
    text = " ".join(e.header for e in parse_entries(sections["Raises"]))
    return [f"Raises does not name {name}" for name in sorted(raised)
            if not re.search(rf"\b{name}\b", text)]


def _constructor(cls):
    """The Python ``__init__`` that builds ``cls`` (its own, a base's or the
    dataclass one); ``None`` for the builtin one of ``Exception``/``object``."""
    for klass in cls.__mro__:
        if "__init__" in vars(klass):
            init = vars(klass)["__init__"]
            return init if inspect.isfunction(init) else None
    return None


def class_members(cls):
    """``(name, member)`` for the public methods and properties ``cls`` defines."""
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if isinstance(member, (property, functools.cached_property)) or inspect.isfunction(member):
            yield name, member


def check_class(cls) -> list[str]:
    """Problems of the class docstring (constructor and fields); not its methods."""
    doc = _own_doc(cls)
    if doc is None:
        return ["no docstring"]
    sections, problems = parse_sections(doc)
    init = _constructor(cls)
    params = []
    if init is not None:
        params = list(inspect.signature(init).parameters.values())[1:]
    fields = [f.name for f in dataclasses.fields(cls)] if dataclasses.is_dataclass(cls) else []
    fields = [f for f in fields if not f.startswith("_")]
    known = {n for k in cls.__mro__ for n in vars(k)} | {
        n for k in cls.__mro__ for n in getattr(k, "__annotations__", {})}
    if init is not None:
        tree = _outer_function(_source_tree(init))
        if tree is not None:
            known |= {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)
                      and isinstance(node.value, ast.Name) and node.value.id == "self"}
    problems += check_parameters(params, sections, CLASS_PARAMETER_SECTIONS,
                                 extra_known=frozenset(known), required_extra=fields)
    raised = set()
    for hook in ("__init__", "__post_init__", "__new__"):
        if hook in vars(cls) and inspect.isfunction(vars(cls)[hook]):
            raised |= raised_lqverify_errors(vars(cls)[hook])
    problems += _check_raises(raised, sections)
    return problems


def check_member(member) -> list[str]:
    """Problems of one method or property."""
    if isinstance(member, (property, functools.cached_property)):
        return [] if _own_doc(member) is not None else ["no docstring"]
    return check_function(member)


# ---------------------------------------------------------------------------
# What to check: every name in every ``__all__``.
# ---------------------------------------------------------------------------


def modules_with_all():
    """Every lqverify module that defines ``__all__`` (``__main__`` is not imported: it runs the CLI)."""
    names = ["lqverify"] + [
        info.name for info in pkgutil.walk_packages(lqverify.__path__, "lqverify.")
        if not info.name.endswith("__main__")]
    modules = [importlib.import_module(name) for name in sorted(names)]
    return [m for m in modules if "__all__" in vars(m)]


MODULES = modules_with_all()
ALL_NAMES = [(m.__name__, name) for m in MODULES for name in m.__all__]


def _lqverify_object(obj) -> bool:
    return callable(obj) and str(getattr(obj, "__module__", "") or "").startswith("lqverify")


def _cases():
    cases, seen = [], set()
    for module_name, name in ALL_NAMES:
        obj = getattr(importlib.import_module(module_name), name)
        if not _lqverify_object(obj):
            continue
        cases.append(pytest.param(obj, id=f"{module_name}.{name}"))
        if inspect.isclass(obj) and obj not in seen:
            seen.add(obj)
            for member_name, member in class_members(obj):
                cases.append(pytest.param(member, id=f"{obj.__module__}.{obj.__qualname__}.{member_name}"))
    return cases


CASES = _cases()


def _defining_name(obj) -> str:
    if isinstance(obj, property):
        obj = obj.fget
    if isinstance(obj, functools.cached_property):
        obj = obj.func
    return f"{obj.__module__}.{obj.__qualname__}"


@pytest.mark.parametrize("obj", CASES)
def test_docstring(obj):
    problems = check_class(obj) if inspect.isclass(obj) else check_member(obj)
    name = _defining_name(obj)
    assert not problems, f"{name}:\n  " + "\n  ".join(problems)


def test_every_name_in_every_all_is_checked_or_skipped_by_rule():
    """The walk finds the subpackages, every ``__all__`` name exists, and the
    names not checked are exactly the non-callables and non-lqverify objects."""
    found = {m.__name__ for m in MODULES}
    assert {"lqverify", "lqverify.riccati", "lqverify.algorithms", "lqverify.certificates",
            "lqverify.cli"} <= found
    checked = skipped = 0
    for module_name, name in ALL_NAMES:
        module = importlib.import_module(module_name)
        assert hasattr(module, name), f"{module_name}.__all__ lists {name!r}, which it does not define"
        if _lqverify_object(getattr(module, name)):
            checked += 1
        else:
            skipped += 1
    assert checked + skipped == len(ALL_NAMES)
    assert checked > 150, checked


# ---------------------------------------------------------------------------
# The checker can fail.
# ---------------------------------------------------------------------------


def _good(game, P, *, tol=1e-9):
    """Do a thing.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    P : ndarray, shape (d, d)
        A matrix.
    tol : float, default 1e-9
        Tolerance.

    Returns
    -------
    float
        A number.

    Raises
    ------
    InvalidOptionError
        If ``tol <= 0``.
    """
    if tol <= 0:
        raise lqverify.InvalidOptionError("tol must be positive")
    return 1.0


def _undocumented_parameter(game, P):
    """Do a thing.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    """


def _stale_parameter(game):
    """Do a thing.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : ndarray
        A gain this function no longer takes.
    """


def _missing_returns(game) -> float:
    """Do a thing.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    """
    return 1.0


def _missing_returns_unannotated(game):
    """Do a thing.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    """
    return 1.0


def _missing_raises(game):
    """Do a thing.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    """
    raise lqverify.AlgorithmError("no")


def _wrong_form(game, *args, tol=1.0, **kwargs):
    """Do a thing.

    Parameter
    ---------
    game: ZeroSumLQGame
        The game.
    """


@dataclass
class _Record:
    """A record.

    Attributes
    ----------
    a : int
        A number.
    """

    a: int
    b: float = 0.0

    def total(self) -> float:
        return self.a + self.b


def _raises_and_catches(game):
    """Do a thing.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    """
    try:
        raise lqverify.AlgorithmError("no")
    except lqverify.LQVerifyError:
        pass


def test_checker_accepts_a_good_docstring():
    assert check_function(_good) == []
    assert check_function(_raises_and_catches) == []


@pytest.mark.parametrize("func, expected", [
    (_undocumented_parameter, "parameter 'P' is not documented"),
    (_stale_parameter, "documents 'K', which is not a parameter"),
    (_missing_returns, "no Returns"),
    (_missing_returns_unannotated, "no Returns"),
    (_missing_raises, "raises AlgorithmError but has no Raises"),
    (_wrong_form, "unknown section 'Parameter'"),
    (lambda x: x, "no docstring"),
])
def test_checker_rejects_a_broken_docstring(func, expected):
    problems = check_function(func)
    assert any(expected in p for p in problems), problems


def test_checker_rejects_wrong_forms():
    problems = "\n".join(check_function(_wrong_form))
    assert "'game' is not documented" in problems          # the section was misspelled
    assert "'*args' is not documented" in problems
    assert "'**kwargs' is not documented" in problems
    doc = _wrong_form.__doc__.replace("Parameter\n    ---------", "Parameters\n    ----------")
    sections, _ = parse_sections(inspect.cleandoc(doc))
    found = check_parameters(list(inspect.signature(_wrong_form).parameters.values()),
                             sections, PARAMETER_SECTIONS)
    assert any("spaces around the colon" in p for p in found), found


def test_checker_rejects_an_undocumented_default():
    doc = _good.__doc__.replace("tol : float, default 1e-9", "tol : float")
    sections, _ = parse_sections(inspect.cleandoc(doc))
    found = check_parameters(list(inspect.signature(_good).parameters.values()),
                             sections, PARAMETER_SECTIONS)
    assert found == ["'tol' has a default (1e-09) that its entry does not state"]


def test_checker_rejects_an_undocumented_dataclass_field_and_method():
    assert any("parameter 'b' is not documented" in p for p in check_class(_Record))
    assert check_member(_Record.total) == ["no docstring"]


class _Error(Exception):
    """An error.

    Parameters
    ----------
    message : str
        The message.
    where : str or None, default None
        Where it happened.

    Attributes
    ----------
    where : str or None
        Where it happened.
    """

    def __init__(self, message, *, where=None):
        super().__init__(message)
        self.where = where


def test_checker_accepts_a_parameter_that_is_also_an_attribute():
    assert check_class(_Error) == []
    doc = inspect.cleandoc(_Error.__doc__).replace(
        "where : str or None, default None", "where : str or None")
    sections, _ = parse_sections(doc)
    params = list(inspect.signature(_Error.__init__).parameters.values())[1:]
    assert check_parameters(params, sections, CLASS_PARAMETER_SECTIONS,
                            extra_known=frozenset({"where"})) == [
        "'where' has a default (None) that its entry does not state"]
    twice = doc.replace("Attributes\n----------", "").replace("\nwhere : str or None\n    Where",
                                                               "\nwhere : str\n    Where", 1)
    sections, _ = parse_sections(twice)
    assert "'where' is documented twice in Parameters" in check_parameters(
        params, sections, CLASS_PARAMETER_SECTIONS)
