"""The example that claims every key: examples/panda_tracking.toml, generated from the schema."""

import json
import re
import sys

from helpers import ROOT
from helpers import run_cli as run

from rise_arm.experiment.config import DEFAULTS

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

EXAMPLE = ROOT / "examples" / "panda_tracking.toml"
#: The command that writes the example (docs/getting-started.md gives it too).
COMMAND = ("track", "--robot", "panda", "--lock", "panda_finger_joint1,panda_finger_joint2")
COMMAND += ("--print-config", "template")


def _keys_written(text: str) -> dict[str, set[str]]:
    """The keys of each section the file writes: set, commented out with a value, or said to be unset."""
    keys, section = {}, None
    for line in text.splitlines():
        header = re.match(r"^(?:# )?\[([\w-]+)(?:\.([\w-]+))?\]$", line)
        if header:
            section = header[1] if header[2] is None else section
            if header[2] is not None:
                keys[header[1]].add(header[2])
            else:
                keys.setdefault(section, set())
            continue
        entry = re.match(r"^(?:# )?([\w-]+)(?: = |: )", line)
        if entry and section is not None:
            keys[section].add(entry[1])
    return keys


def _rounded(text: str) -> str:
    """``text`` with every float to 6 significant digits, so that a last-bit difference of a platform passes."""
    return re.sub(r"-?\d+\.\d+(?:e[-+]?\d+)?", lambda m: f"{float(m[0]):.6g}", text)


def test_example_holds_every_key_of_the_schema():
    """Every section and key of DEFAULTS is in the example: with a value, as a comment holding one, or unset."""
    written = _keys_written(EXAMPLE.read_text())
    for section, keys in DEFAULTS.items():
        missing = set(keys) - written.get(section, set())
        assert not missing, (section, missing)
    for name in ("points", "times", "k_s", "beta", "Gamma"):
        assert name in written["trajectory"] | written["controller"]
    assert {"pd", "computed-torque", "slotine-li"} <= written["controller"] and "output" in written


def test_example_is_what_the_schema_generates(capsys):
    """The example is the output of its generating command (numbers to 6 digits), so it follows the schema."""
    code, text, err = run(capsys, *COMMAND)
    assert code == 0, err
    assert _rounded(text) == _rounded(EXAMPLE.read_text()), "regenerate: rise-arm " + " ".join(COMMAND)


def test_example_runs_and_shows_the_derived_values_as_comments(capsys):
    """The example runs, and the keys the model sizes (k_s, the PD table) are comments holding their values."""
    code, out, err = run(capsys, "track", "--config", str(EXAMPLE), "--duration", "0.3", "--json")
    assert code == 0 and json.loads(out)["success"], err
    text = EXAMPLE.read_text()
    assert tomllib.loads(text)["robot"]["name"] == "panda"
    assert re.search(r"^# k_s = \[", text, re.M) and re.search(r"^# \[controller\.pd\]$", text, re.M)
