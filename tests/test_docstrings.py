"""Every public function, method and class of slung_ctrl documents its arguments (issue #14).

The check walks the package with :mod:`pkgutil`, imports every module whose dotted path has no
component starting with ``_`` (a module that needs an optional dependency, e.g.
``sim/kernel_numba.py`` without numba, is skipped with a note), and inspects the functions and
classes *defined* in that module (``obj.__module__ == module.__name__``; re-exports are checked
where they are defined). For each public callable (name without a leading underscore) it asks:

- every argument except ``self``/``cls`` is named in the numpydoc ``Parameters`` section
  (``x, y : float`` names both; ``*args``/``**kwargs`` may be written with or without stars),
  and the section names nothing that is not an argument (a stale entry after a rename), unless
  the function takes ``**kwargs``;
- a function whose return annotation is not ``None`` (or, unannotated, that has a
  ``return <value>`` in its own body) has a ``Returns`` section; a generator has ``Yields``
  or ``Returns``;
- a class documents its constructor: a dataclass names every init field in an ``Attributes``
  or ``Parameters`` section of the class docstring; another class names the arguments of its
  own ``__init__`` in the class docstring's or ``__init__``'s ``Parameters`` section.
  Enums, exceptions and other classes without their own ``__init__`` need only a docstring.

Public methods (defined in the class body, not inherited, not dunder) obey the function rules,
with one exception: a method that overrides a base-class method with the same arguments, where
the base's docstring passes these rules, needs only a docstring of its own (a protocol such as
``hybrid.records.Geometry`` documents its arguments once; each implementation says what it makes
of them).
Properties need a docstring but no sections (numpydoc documents them as attributes).
Only plain Python functions are inspected: compiled callables (numba dispatchers) are not.
The deprecation aliases at the hybrid planner's old paths (``trajectory/hybrid*.py``,
``models/hybrid.py``, ``sim/hybrid_tracking*.py``) define nothing: they forward names through a
module ``__getattr__``, so the walk imports them and finds nothing to check.
"""

from __future__ import annotations

import ast
import dataclasses
import enum
import importlib
import importlib.util
import inspect
import pkgutil
import re
import textwrap
import typing

import pytest

import slung_ctrl

#: section headers this check reads, as numpydoc spells them (underlined with dashes)
_SECTION_RE = re.compile(r"^(?P<name>[A-Z][A-Za-z ]+)\n-{3,}\s*$", re.MULTILINE)
#: modules whose import needs an optional dependency; skipped when that dependency is absent
OPTIONAL_MODULES = {"slung_ctrl.sim.kernel_numba": "numba", "slung_ctrl.sim.kernel_span": "numba"}


def sections(doc: str | None) -> dict[str, str]:
    """Split a numpydoc docstring into ``{section name: body}``.

    Parameters
    ----------
    doc : str or None
        The raw docstring (``obj.__doc__``).

    Returns
    -------
    dict of str to str
        Section title (``"Parameters"``, ``"Returns"``, ...) to the dedented text under its
        underline, up to the next section.
    """
    if not doc:
        return {}
    text = inspect.cleandoc(doc)
    found = list(_SECTION_RE.finditer(text))
    out: dict[str, str] = {}
    for i, m in enumerate(found):
        end = found[i + 1].start() if i + 1 < len(found) else len(text)
        out[m.group("name").strip()] = textwrap.dedent(text[m.end():end]).strip("\n")
    return out


def documented_names(body: str) -> set[str]:
    """Names declared in a ``Parameters``/``Attributes`` section body.

    Parameters
    ----------
    body : str
        Dedented section text; entries start at column 0 as ``name : type`` or ``name``, and
        ``a, b : float`` declares both.

    Returns
    -------
    set of str
        The declared names with leading ``*`` stripped.
    """
    names: set[str] = set()
    for line in body.splitlines():
        if not line or line[0].isspace():
            continue
        head = line.split(" : ", 1)[0].rstrip(":").strip()
        for part in head.split(","):
            part = part.strip().lstrip("*")
            if part.isidentifier():
                names.add(part)
    return names


def _returns_value(func) -> bool:
    """True when ``func`` returns something other than None (annotation first, else its AST)."""
    try:
        hints = typing.get_type_hints(func)
        ann = hints.get("return", inspect.Signature.empty)
    except (NameError, TypeError, AttributeError, SyntaxError):  # unresolvable: the raw annotation
        ann = inspect.signature(func).return_annotation
    if ann is None or ann is type(None) or ann == "None":
        return False
    if ann is not inspect.Signature.empty:
        return True
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):
        return False
    fn = tree.body[0]

    def walk(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)):
                continue
            yield child
            yield from walk(child)

    return any(
        (isinstance(n, ast.Return) and n.value is not None
         and not (isinstance(n.value, ast.Constant) and n.value.value is None))
        or isinstance(n, (ast.Yield, ast.YieldFrom))
        for n in walk(fn)
    )


def _arg_names(func) -> list[str]:
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return []
    return [p for p in sig.parameters if p not in ("self", "cls")]


def function_problems(func, where: str) -> list[str]:
    """What is missing from the docstring of one public function or method.

    Parameters
    ----------
    func : callable
        A plain function (methods passed unbound, static/class methods unwrapped).
    where : str
        Dotted name for the messages.

    Returns
    -------
    list of str
        One message per problem, empty when the docstring is complete.
    """
    doc = inspect.getdoc(func)
    if not doc:
        return [f"{where}: no docstring"]
    secs = sections(func.__doc__)
    problems = []
    args = _arg_names(func)
    named = documented_names(secs.get("Parameters", ""))
    missing = [a for a in args if a not in named]
    if missing:
        problems.append(f"{where}: arguments {missing} not in its Parameters section")
    try:
        var_kw = any(p.kind is p.VAR_KEYWORD for p in inspect.signature(func).parameters.values())
    except (TypeError, ValueError):
        var_kw = True
    stale = sorted(named - set(args) - {"self", "cls"})
    if stale and not var_kw:  # **kwargs may document the keywords it forwards
        problems.append(f"{where}: Parameters section names {stale}, which are not arguments")
    if _returns_value(func) and not ({"Returns", "Yields"} & secs.keys()):
        problems.append(f"{where}: returns a value but has no Returns section")
    return problems


def class_problems(cls, where: str) -> list[str]:
    """What is missing from a public class's docstring and its public methods' docstrings.

    Parameters
    ----------
    cls : type
        A class defined in the module being checked.
    where : str
        Dotted name for the messages.

    Returns
    -------
    list of str
        One message per problem, empty when everything is documented.
    """
    if not inspect.getdoc(cls) or cls.__doc__ is None:
        return [f"{where}: no docstring"]
    problems = []
    secs = sections(cls.__doc__)
    if dataclasses.is_dataclass(cls):
        fields = [f.name for f in dataclasses.fields(cls) if f.init]
        named = documented_names(secs.get("Parameters", "")) | documented_names(
            secs.get("Attributes", ""))
        missing = [f for f in fields if f not in named]
        if missing:
            problems.append(f"{where}: fields {missing} not in an Attributes/Parameters section")
    elif not issubclass(cls, (enum.Enum, BaseException)) and "__init__" in vars(cls):
        init = vars(cls)["__init__"]
        named = documented_names(secs.get("Parameters", "")) | documented_names(
            sections(init.__doc__).get("Parameters", ""))
        missing = [a for a in _arg_names(init) if a not in named]
        if missing:
            problems.append(f"{where}: constructor arguments {missing} not documented")
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, (staticmethod, classmethod)):
            member = member.__func__
        if isinstance(member, property):
            if not (member.fget and inspect.getdoc(member.fget)):
                problems.append(f"{where}.{name}: property without a docstring")
            continue
        if inspect.isfunction(member):
            if documented_override(cls, name, member):
                if not (member.__doc__ or "").strip():  # getdoc() would inherit the base's
                    problems.append(f"{where}.{name}: no docstring")
                continue
            problems.extend(function_problems(member, f"{where}.{name}"))
    return problems


def documented_override(cls, name: str, member) -> bool:
    """Whether ``member`` overrides a documented base-class method with the same arguments.

    Parameters
    ----------
    cls : type
        The class that defines ``member``.
    name : str
        The method's name.
    member : callable
        The plain function defined in ``cls``'s body.

    Returns
    -------
    bool
        True when the nearest base class that defines ``name`` has a plain function there whose
        argument names equal ``member``'s and whose docstring passes :func:`function_problems`.
    """
    for base in cls.__mro__[1:]:
        if name in vars(base):
            inherited = vars(base)[name]
            return (inspect.isfunction(inherited) and _arg_names(inherited) == _arg_names(member)
                    and not function_problems(inherited, name))
    return False


def public_modules() -> tuple[list, list[str]]:
    """Import every public module of slung_ctrl.

    Returns
    -------
    modules : list of module
        The imported public modules, the package itself first.
    skipped : list of str
        Optional modules that could not be imported, with the reason.
    """
    modules, skipped = [slung_ctrl], []
    for info in pkgutil.walk_packages(slung_ctrl.__path__, prefix="slung_ctrl."):
        if any(part.startswith("_") for part in info.name.split(".")):
            continue
        try:
            modules.append(importlib.import_module(info.name))
        except ImportError as exc:
            if info.name in OPTIONAL_MODULES:
                skipped.append(f"{info.name}: {exc}")
                continue
            raise
    return modules, skipped


def module_problems(module) -> tuple[int, list[str]]:
    """Check every public function and class defined in ``module``.

    Parameters
    ----------
    module : module
        An imported module.

    Returns
    -------
    count : int
        How many public functions, methods and classes were checked.
    problems : list of str
        The problems found.
    """
    count, problems = 0, []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        where = f"{module.__name__}.{name}"
        if inspect.isclass(obj):
            count += 1 + sum(
                1 for k, v in vars(obj).items()
                if not k.startswith("_") and (inspect.isfunction(v)
                                              or isinstance(v, (staticmethod, classmethod))))
            problems.extend(class_problems(obj, where))
        elif inspect.isfunction(obj):
            count += 1
            problems.extend(function_problems(obj, where))
    return count, problems


def test_every_public_callable_documents_its_arguments_and_return():
    modules, skipped = public_modules()
    total, problems = 0, []
    for module in modules:
        n, p = module_problems(module)
        total += n
        problems.extend(p)
    names = {m.__name__ for m in modules}
    for expected in ("slung_ctrl.params", "slung_ctrl.control.cascade", "slung_ctrl.verify.checks",
                     "slung_ctrl.synth.search", "slung_ctrl.report.figures", "slung_ctrl.cli",
                     "slung_ctrl.hybrid.planner", "slung_ctrl.trajectory.hybrid"):
        assert expected in names, f"the walk missed {expected}"
    assert total > 200, f"only {total} public callables found: is the walk broken? {skipped}"
    assert not problems, f"{len(problems)} documentation problems:\n" + "\n".join(problems)


def test_optional_modules_are_skipped_only_when_their_dependency_is_missing():
    _, skipped = public_modules()
    for entry in skipped:
        module = entry.split(":", 1)[0]
        dep = OPTIONAL_MODULES[module]
        assert importlib.util.find_spec(dep) is None, f"{module} failed although {dep} is present"


# --- the check must be able to fail -------------------------------------------------------


def _undocumented(x, y=1.0):
    """Add two numbers."""
    return x + y


def _half_documented(x, *args, scale=2.0, **kwargs) -> float:
    """Scale a number.

    Parameters
    ----------
    x : float
        The number.
    *args
        Ignored.
    """
    return scale * x


def _documented(x, y, *args, **kwargs) -> float:
    """Add two numbers.

    Parameters
    ----------
    x, y : float
        The numbers [m].
    *args, **kwargs
        Ignored.

    Returns
    -------
    float
        ``x + y`` [m].
    """
    return x + y


def _no_return_value(x) -> None:
    """Do nothing.

    Parameters
    ----------
    x : object
        Ignored.
    """


@dataclasses.dataclass(frozen=True)
class _Record:
    """A record.

    Attributes
    ----------
    a : float
        First.
    """

    a: float
    b: float


class _Plain:
    """A plain class.

    Parameters
    ----------
    n : int
        Size.
    """

    def __init__(self, n, m):
        self.n, self.m = n, m

    def area(self, w):
        """Area."""
        return self.n * w


def test_the_check_fails_on_undocumented_functions():
    problems = function_problems(_undocumented, "_undocumented")
    assert any("['x', 'y']" in p for p in problems)
    assert any("no Returns section" in p for p in problems)

    problems = function_problems(_half_documented, "_half_documented")
    assert any("['scale', 'kwargs']" in p for p in problems), problems
    assert any("no Returns section" in p for p in problems)

    assert function_problems(lambda: None, "lambda") == ["lambda: no docstring"]


def _stale(x) -> None:
    """Renamed an argument and forgot the docstring.

    Parameters
    ----------
    y : float
        The old name.
    """


def test_the_check_fails_on_a_stale_parameter_entry():
    problems = function_problems(_stale, "_stale")
    assert "_stale: arguments ['x'] not in its Parameters section" in problems
    assert "_stale: Parameters section names ['y'], which are not arguments" in problems


def test_the_check_passes_a_documented_function():
    assert function_problems(_documented, "_documented") == []
    assert function_problems(_no_return_value, "_no_return_value") == []


class _Protocol:
    """A protocol whose method documents its arguments once."""

    def area(self, w: float) -> float:
        """Area of a strip.

        Parameters
        ----------
        w : float
            Width [m].

        Returns
        -------
        float
            Area [m^2].
        """
        raise NotImplementedError

    def volume(self, w: float) -> float:
        """Volume (undocumented arguments: overrides must document their own)."""
        raise NotImplementedError


class _Implementation(_Protocol):
    """An implementation of the protocol."""

    def area(self, w: float) -> float:
        """Unit height."""
        return w

    def volume(self, w: float) -> float:
        """Unit height and depth."""
        return w


class _Renamed(_Protocol):
    """An implementation that renamed the argument."""

    def area(self, width: float) -> float:
        """Unit height."""
        return width


class _Silent(_Protocol):
    """An implementation without a docstring on its method."""

    def area(self, w: float) -> float:
        return w


def test_an_override_of_a_documented_protocol_method_needs_only_a_docstring():
    assert class_problems(_Implementation, "_Implementation") == [
        "_Implementation.volume: arguments ['w'] not in its Parameters section",
        "_Implementation.volume: returns a value but has no Returns section"]
    problems = class_problems(_Renamed, "_Renamed")
    assert any(p.startswith("_Renamed.area: arguments ['width']") for p in problems), problems
    assert class_problems(_Silent, "_Silent") == ["_Silent.area: no docstring"]


def test_the_check_fails_on_undocumented_fields_constructor_and_methods():
    assert class_problems(_Record, "_Record") == [
        "_Record: fields ['b'] not in an Attributes/Parameters section"]
    problems = class_problems(_Plain, "_Plain")
    assert "_Plain: constructor arguments ['m'] not documented" in problems
    assert any(p.startswith("_Plain.area: arguments ['w']") for p in problems)
    assert any(p.startswith("_Plain.area: returns a value") for p in problems)
