"""The API reference: every public module of ``rise_arm`` and every public name, found by walking the package.

A module is public when no part of its dotted name starts with an underscore; each gets a page of its own, written
at each build into ``docs/reference/api/`` (not versioned). Each object is described once, in its home: the public
module that defines it, or, for what a private module defines, the deepest public package that exports it. A
package's page opens with a table of what it exports (its ``__all__``), linked to the homes.
"""

import ast
import functools
import importlib
import inspect
import pkgutil
from pathlib import Path

from sphinx.ext.napoleon import GoogleDocstring
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.nodes import make_refnode

PACKAGE = "rise_arm"


def public_modules(package: str = PACKAGE) -> list[str]:
    """The dotted names of the package and of its public subpackages and modules, sorted."""
    root = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(root.__path__, package + ".", onerror=_refuse):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names)


def _refuse(name):
    raise ImportError(f"the API reference cannot import {name}")


def _assigned_names(module) -> frozenset[str]:
    """The names a module's own source assigns at its top level (its data, as opposed to what it imports)."""
    path = getattr(module, "__file__", None)
    return _assigned_in(path) if path and Path(path).suffix == ".py" else frozenset()


@functools.cache
def _assigned_in(path: str) -> frozenset[str]:
    names = set()
    for node in ast.parse(Path(path).read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, ast.AnnAssign):
            targets = [node.target]
        else:
            continue
        for target in targets:
            names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
    return frozenset(names)


def _exports(module) -> list[str]:
    """The public names of a module: its ``__all__``, or else the public names its own source defines."""
    if hasattr(module, "__all__"):
        return list(module.__all__)
    own = _assigned_names(module)
    names = []
    for name, value in vars(module).items():
        if name.startswith("_") or inspect.ismodule(value):
            continue
        defined_here = getattr(value, "__module__", None) == module.__name__
        if (inspect.isclass(value) or inspect.isroutine(value)) and defined_here or name in own:
            names.append(name)
    return names


def _defines(module, name, value) -> bool:
    if inspect.isclass(value) or inspect.isroutine(value):
        return getattr(value, "__module__", None) == module.__name__ and value.__name__ == name
    return name in _assigned_names(module)


def homes(modules: list[str]) -> dict[tuple[str, str], str]:
    """``(module, name) → home module`` for each public name of each module.

    The home is the public module that defines and exports the name; else the deepest public module exporting it.
    """
    loaded = {name: importlib.import_module(name) for name in modules}
    result = {}
    for modname, module in loaded.items():
        for name in _exports(module):
            value = getattr(module, name)
            definers = [
                m
                for m in modules
                if getattr(loaded[m], name, _MISSING) is value
                and _defines(loaded[m], name, value)
                and name in _exports(loaded[m])
            ]
            if definers:
                result[modname, name] = definers[0]
                continue
            exporters = [m for m in modules if name in _exports(loaded[m]) and getattr(loaded[m], name) is value]
            result[modname, name] = max(exporters, key=lambda m: m.count("."))
    return result


_MISSING = object()


def _directive(value) -> str:
    if inspect.isclass(value):
        return "autoexception" if issubclass(value, BaseException) else "autoclass"
    if inspect.isroutine(value):
        return "autofunction"
    return "autodata"


def summary(modname: str, name: str, value) -> str:
    """The first line of an object's docstring (for data, of its ``#:`` comment); "" without one."""
    if inspect.isclass(value) or inspect.isroutine(value):
        doc = inspect.getdoc(value) or ""
    else:
        comments = ModuleAnalyzer.for_module(modname).find_attr_docs().get(("", name), [])
        doc = "\n".join(comments)
    return doc.strip().split("\n")[0].strip()


def exports_table(modname: str, home: dict[tuple[str, str], str]) -> list[str]:
    """The reStructuredText table of a package's exports: a link to each one's description, and its summary."""
    module = importlib.import_module(modname)
    rst = [".. rubric:: Exports", "", ".. list-table::", "   :widths: 30 70", ""]
    for name in _exports(module):
        where = home[modname, name]
        rst += [f"   * - :py:obj:`~{where}.{name}`", f"     - {summary(where, name, getattr(module, name))}"]
    return rst + [""]


def module_rst(modname: str, home: dict[tuple[str, str], str]) -> str:
    """The reStructuredText of one module: its docstring, the table of its exports, the names it is home to."""
    module = importlib.import_module(modname)
    rst = [f".. automodule:: {modname}", "   :no-members:", ""]
    if hasattr(module, "__path__") and _exports(module):
        rst += exports_table(modname, home)
    for name in _exports(module):
        if home[modname, name] == modname:
            value = getattr(module, name)
            rst += [f".. {_directive(value)}:: {modname}.{name}"]
            if _directive(value) == "autodata" and len(repr(value)) > 80:
                rst.append("   :no-value:")  # a long table: its docstring says what it holds
            rst.append("")
    return "\n".join(rst)


def module_page(modname: str, home: dict[tuple[str, str], str]) -> str:
    """The MyST page of one module."""
    return f"# `{modname}`\n\n```{{eval-rst}}\n{module_rst(modname, home)}\n```\n"


def write_module_pages(folder: Path) -> list[str]:
    """Write one page per public module but the package itself into ``folder`` (emptied first); their names."""
    modules = public_modules()
    home = homes(modules)
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.md"):
        old.unlink()
    for modname in modules[1:]:
        (folder / f"{modname}.md").write_text(module_page(modname, home), encoding="utf-8")
    return modules[1:]


def api_reference() -> str:
    """The package's own section, and the table of contents of the module pages."""
    modules = public_modules()
    home = homes(modules)
    toc = "\n".join(f"api/{name}" for name in modules[1:])
    return (
        f"```{{eval-rst}}\n{module_rst(PACKAGE, home)}\n```\n\n"
        f"## Modules\n\n```{{toctree}}\n:maxdepth: 1\n\n{toc}\n```\n"
    )


def skip_tuple_fields(app, what, name, obj, skip, options):
    """Leave out a named tuple's field accessors: its docstring's ``Attributes:`` section describes the fields.

    Without this, each field would be described twice (by napoleon and by autodoc), a duplicate object warning.
    """
    return True if what == "class" and _is_tuple_field(obj) else None


def _is_tuple_field(obj) -> bool:
    return type(obj).__name__ == "_tuplegetter" or (obj.__doc__ or "").startswith("Alias for field number")


class WholeAttributeDocstrings:
    """Stop napoleon from reading a data or property docstring's first words, up to a colon, as its type.

    Napoleon takes ``#: Velocity limit given to joints without one: ...`` as of the type "Velocity limit given to
    joints without one". This project states types in annotations and units in brackets, never inline, so such a
    docstring is parsed as any other: :meth:`before` (ahead of napoleon) keeps its text, :meth:`after` (behind
    napoleon) parses that text again as a Google docstring with no name, which has no inline type.
    """

    KINDS = ("attribute", "data", "property")

    def __init__(self):
        self.kept = {}

    def before(self, app, what, name, obj, options, lines):
        if what in self.KINDS:
            self.kept[what, name] = list(lines)

    def after(self, app, what, name, obj, options, lines):
        if (what, name) in self.kept:
            lines[:] = GoogleDocstring(self.kept.pop((what, name)), app.config, app, "", "", obj, options).lines()


def resolve_short_names(app, env, node, contnode):
    """Link a Python name the domain missed to the one object its dotted tail names, if exactly one.

    Docstrings name objects as their readers do: ``:func:`load_robot``` from another module, or the re-exported
    ``rise_arm.Regressor`` whose description lives in its home, ``rise_arm.model.regressor.Regressor``. The
    longest tail of the target that names a single object of a fitting kind wins; otherwise the name stays text.
    """
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    kinds = set(domain.objtypes_for_role(node["reftype"]) or ())
    parts = node["reftarget"].lstrip("~.").split(".")
    for start in range(len(parts)):
        tail = ".".join(parts[start:])
        found = [
            (name, entry)
            for name, entry in domain.objects.items()
            if (name == tail or name.endswith("." + tail)) and entry.objtype in kinds and not entry.aliased
        ]
        if len(found) == 1:
            name, entry = found[0]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, name)
        if found:
            return None
    return None


def drop_object_base(app, name, obj, options, bases):
    """Show a class's bases only where it has some beyond ``object``, which every class has."""
    bases[:] = [base for base in bases if base is not object]
