"""A Sphinx extension: pages whose reference sections are generated from the code at every build.

A page asks for a section with a line of its own, ``<!-- generated: NAME -->``; the line is replaced, when the
page is read, by the MyST Markdown that ``NAME``'s generator writes from the package (``api``: the public
modules and names, ``config``: the experiment file's keys, ``cli``: the ``rise-arm`` options). Such pages are
read again at every build, so that they follow the code even when their own text did not change.
"""

import re
from pathlib import Path

from api_page import (
    WholeAttributeDocstrings,
    api_reference,
    drop_object_base,
    resolve_short_names,
    skip_tuple_fields,
    write_module_pages,
)
from cli_page import cli_reference
from config_page import config_reference

GENERATORS = {"api": api_reference, "cli": cli_reference, "config": config_reference}
MARKER = re.compile(r"^<!-- generated: (?P<name>[\w-]+) -->$", re.M)


class UnknownGenerator(Exception):
    """A page names a generator that does not exist."""


def expand(text: str, docname: str) -> str:
    """``text`` with each ``<!-- generated: NAME -->`` line replaced by what its generator writes."""

    def replace(match):
        name = match["name"]
        if name not in GENERATORS:
            known = ", ".join(sorted(GENERATORS))
            raise UnknownGenerator(f"{docname}: no generator {name!r} for its generated section; known: {known}")
        return GENERATORS[name]()

    return MARKER.sub(replace, text)


def _source_read(app, docname, source):
    if MARKER.search(source[0]):
        app.env.metadata.setdefault(docname, {})
        app.env.rise_arm_generated = getattr(app.env, "rise_arm_generated", set()) | {docname}
        source[0] = expand(source[0], docname)


def _always_outdated(app, env, added, changed, removed):
    return sorted(getattr(env, "rise_arm_generated", set()) - set(removed))


def _write_api_pages(app):
    write_module_pages(Path(app.srcdir) / "reference" / "api")


def setup(app):
    """Register the expansion of generated sections."""
    app.connect("builder-inited", _write_api_pages)
    app.connect("source-read", _source_read)
    app.connect("env-get-outdated", _always_outdated)
    app.connect("autodoc-skip-member", skip_tuple_fields)
    app.connect("missing-reference", resolve_short_names)
    app.connect("autodoc-process-bases", drop_object_base)
    whole = WholeAttributeDocstrings()
    app.connect("autodoc-process-docstring", whole.before, priority=400)  # napoleon's runs at 500
    app.connect("autodoc-process-docstring", whole.after, priority=600)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
