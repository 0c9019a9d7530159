"""Test inputs shared by several test modules."""

from pathlib import Path

from rise_arm import Friction


def friction_with_guessed_slopes(nv, guess, rng):
    """Random γ1, γ4, γ6 per joint and γ2, γ3, γ5 equal to the regressor's guesses (columns then exact)."""
    return Friction(
        rng.uniform(0.5, 5.0, nv),
        guess.gamma_2,
        guess.gamma_3,
        rng.uniform(0.5, 5.0, nv),
        guess.gamma_5,
        rng.uniform(0.5, 5.0, nv),
        nv=nv,
    )


def run_cli(capsys, *argv):
    """``rise-arm ARGV`` in this process: exit status, stdout and stderr."""
    from rise_arm.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


#: The repository's root folder.
ROOT = Path(__file__).resolve().parents[1]
#: Test data: URDFs, meshes, packages.
DATA = ROOT / "tests" / "data"

#: The robots every model-level identity is tested on: the paper's disc and example-robot-data arms
#: with continuous joints (kinova), armature (talos_arm), URDF friction and damping (z1, xarm7).
MATRIX_ROBOTS = ("disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7")
