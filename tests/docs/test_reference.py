"""The generated references: the schema's descriptions match its keys, and each page names all it must."""

import argparse
import sys

from helpers import ROOT

from rise_arm.cli import build_parser
from rise_arm.experiment.config import DEFAULTS, DESCRIPTIONS

sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import api_page  # noqa: E402  (docs/_ext, on the path above; needs the docs extra)
from cli_page import cli_reference  # noqa: E402
from config_page import config_reference  # noqa: E402


def test_every_config_key_has_a_unit_and_a_meaning_and_no_other():
    """DESCRIPTIONS has the sections and keys of DEFAULTS, each a (unit, one-line meaning) pair of strings."""
    assert {s: list(keys) for s, keys in DESCRIPTIONS.items()} == {s: list(keys) for s, keys in DEFAULTS.items()}
    for section, keys in DESCRIPTIONS.items():
        for key, entry in keys.items():
            unit, meaning = entry
            assert isinstance(unit, str) and isinstance(meaning, str), f"{section}.{key}"
            assert meaning.strip() and "\n" not in meaning, f"{section}.{key} needs a one-line meaning"


def test_config_reference_has_a_row_per_key():
    """The experiment-file page has one table row per key of each section, with its default."""
    text = config_reference()
    for section, keys in DEFAULTS.items():
        assert f"## `[{section}]`" in text
        for key in keys:
            assert text.count(f"\n| `{key}` |") >= 1, f"{section}.{key} is missing"
    assert "| `dt` | `0.001` | s |" in text


def _options(parser, seen):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _options(sub, seen)
        elif action.help != argparse.SUPPRESS and not isinstance(action, argparse._HelpAction):
            seen.append((parser.prog, action.option_strings[0] if action.option_strings else action.dest))


def test_cli_reference_names_every_option_of_every_subcommand():
    """Each sub-command has a section and each of its options a row in it."""
    text = cli_reference()
    options = []
    _options(build_parser(), options)
    assert len(options) > 30
    for prog, option in options:
        section = text.split(f"`{prog}`\n", 1)[1].split("\n#", 1)[0]
        assert f"`{option}" in section, f"{prog} {option} is missing from its section"


def test_api_pages_cover_every_public_module_and_no_private_one():
    """The walked modules include every public subpackage and no module with an underscore part."""
    modules = api_page.public_modules()
    assert {"rise_arm", "rise_arm.control", "rise_arm.control.rise", "rise_arm.sim", "rise_arm.model"} <= set(modules)
    assert not [m for m in modules if any(part.startswith("_") for part in m.split("."))]


def test_every_export_of_rise_arm_is_described_in_exactly_one_home():
    """Each name of rise_arm.__all__ has one home module, whose page describes it."""
    import rise_arm

    modules = api_page.public_modules()
    home = api_page.homes(modules)
    for name in rise_arm.__all__:
        where = home["rise_arm", name]
        assert where in modules
        assert f":: {where}.{name}\n" in api_page.module_rst(where, home), f"{name} is not described in {where}"
    lines = [line for m in modules for line in api_page.module_rst(m, home).splitlines()]
    described = [line for line in lines if line.startswith(".. auto")]
    targets = [line.split("::", 1)[1].strip() for line in described if "automodule" not in line]
    assert len(targets) == len(set(targets)), "an object is described twice"
