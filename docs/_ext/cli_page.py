"""The command-line reference: every sub-command of ``rise-arm`` and its options, read from its argparse parser."""

import argparse
import re

PUNCTUATION = re.compile(r"([!-/:-@\[-`{-~])")


def literal(text: str) -> str:
    """``text`` as plain Markdown text: every ASCII punctuation sign escaped, newlines folded."""
    return PUNCTUATION.sub(r"\\\1", " ".join(str(text).split()))


def code(text: str) -> str:
    """``text`` as one inline code span of a table cell."""
    text = " ".join(str(text).split()).replace("|", "\\|")
    fence = "``" if "`" in text else "`"
    return f"{fence} {text} {fence}" if fence == "``" else f"`{text}`"


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _option(parser, action) -> tuple[str, str, str]:
    """``(invocation, meaning)`` of one option, as table cells; the meaning ends with the default."""
    formatter = parser._get_formatter()
    if action.option_strings:
        names = ", ".join(action.option_strings)
        if action.nargs != 0:
            names += " " + formatter._format_args(action, formatter._get_default_metavar_for_optional(action))
    else:
        names = formatter._format_args(action, formatter._get_default_metavar_for_positional(action))
    helptext = formatter._expand_help(action) if action.help else ""
    if action.choices and not isinstance(action, argparse._SubParsersAction):
        helptext += f"; one of {', '.join(map(str, action.choices))}"
    if action.default not in (None, argparse.SUPPRESS, False, []) and "default" not in helptext:
        helptext += f" (default {action.default})"
    return code(names), literal(helptext)


def command_section(name: str, parser: argparse.ArgumentParser, level: int) -> list[str]:
    """The Markdown of one (sub-)command: its description, usage line and option tables by group."""
    lines = [f"{'#' * level} `{name}`", ""]
    if parser.description:
        lines += [literal(parser.description), ""]
    lines += ["```text", parser.format_usage().strip(), "```", ""]
    for group in parser._action_groups:
        actions = [
            a
            for a in group._group_actions
            if a.help != argparse.SUPPRESS and not isinstance(a, (argparse._SubParsersAction, argparse._HelpAction))
        ]
        if not actions:
            continue
        lines += [f"**{literal(group.title.capitalize())}**", ""]
        if group.description:
            lines += [literal(group.description), ""]
        lines += ["| Option | Meaning |", "| --- | --- |"]
        lines += ["| {} | {} |".format(*_option(parser, action)) for action in actions]
        lines.append("")
    for sub, subparser in _subcommands(parser).items():
        lines += command_section(f"{name} {sub}", subparser, level + 1)
    return lines


def cli_reference() -> str:
    """The reference of the ``rise-arm`` command, from ``rise_arm.cli.build_parser()``."""
    from rise_arm.cli import build_parser

    return "\n".join(command_section("rise-arm", build_parser(), 2)) + "\n"
