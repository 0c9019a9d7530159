"""rise-arm inspect as a user runs it: counts, identity, conditions, and bad input."""

import json

from helpers import run_cli as run


def test_inspect_reports_counts_identity_and_conditions(capsys):
    """inspect --json reports parameter counts, the identity residual and conditions (24)-(25) per joint."""
    code, out, _ = run(capsys, "inspect", "--robot", "kinova", "--json")
    assert code == 0
    data = json.loads(out)
    assert (data["nq"], data["nv"]) == (9, 6)
    assert data["n_base_params"] < data["n_full_params"] == 84
    assert data["identity_residual"] < 1e-9
    assert all(j["condition_24"] for j in data["joints"]) and "condition_25" in data["joints"][0]


def test_inspect_table(capsys):
    """inspect prints the joints, locked joints and gains as text."""
    code, out, _ = run(capsys, "inspect", "--robot", "panda")
    assert code == 0
    assert "locked joints: panda_finger_joint1, panda_finger_joint2" in out and "(25)" in out
