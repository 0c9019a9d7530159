"""The experiment file's reference: every section and key, its default, unit and meaning, read from the schema."""

import json

from cli_page import code, literal


def toml_value(value) -> str:
    """A default as it would be written in a TOML file; "unset" for None (derived from the model or absent)."""
    if value is None:
        return "unset"
    return code(json.dumps(value, ensure_ascii=False))


def config_reference() -> str:
    """One table per section of ``rise_arm.experiment.config.DEFAULTS``, with its ``DESCRIPTIONS``."""
    from rise_arm.experiment.config import DEFAULTS, DESCRIPTIONS

    lines = []
    for section, keys in DEFAULTS.items():
        lines += [f"## `[{section}]`", "", "| Key | Default | Unit | Meaning |", "| --- | --- | --- | --- |"]
        for key, default in keys.items():
            unit, meaning = DESCRIPTIONS[section][key]
            lines.append(f"| `{key}` | {toml_value(default)} | {literal(unit)} | {literal(meaning)} |")
        lines.append("")
    return "\n".join(lines)
