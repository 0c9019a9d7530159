"""Damaged URDFs refused in one line by track and inspect; valid oddities that complete."""

import base64
import gzip
import re

import pytest
from helpers import run_cli as run

#: A three-link arm (base, upper, fore) whose pieces the cases replace, one defect each.
ARM = """<?xml version="1.0"?>
<robot name="arm"{ns}>
  <link name="base"/>
  <link name="upper">
    <inertial><origin xyz="0 0 0.25"/><mass value="1.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="fore">
    <inertial><origin xyz="{fore_com}"/><mass value="{fore_mass}"/>
      <inertia ixx="{ixx}" ixy="{ixy}" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial>
  </link>{extra_links}
  <joint name="shoulder" type="revolute">
    <parent link="{shoulder_parent}"/><child link="upper"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/>
  </joint>
  <joint name="{elbow}" type="{elbow_type}">
    <parent link="upper"/><child link="{elbow_child}"/><origin xyz="{elbow_xyz}"/><axis xyz="{axis}"/>
    <limit lower="{lower}" upper="2" effort="30" velocity="3"/>
  </joint>{extra_joints}
</robot>
"""
GOOD = {
    "ns": "",
    "fore_com": "0 0 0.2",
    "fore_mass": "1.0",
    "ixx": "0.01",
    "ixy": "0",
    "extra_links": "",
    "shoulder_parent": "base",
    "elbow": "elbow",
    "elbow_type": "revolute",
    "elbow_child": "fore",
    "elbow_xyz": "0 0 0.5",
    "axis": "0 1 0",
    "lower": "-2",
    "extra_joints": "",
}
XACRO_NS = ' xmlns:xacro="http://www.ros.org/wiki/xacro"'
INERTIAL = '<inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
TIP = f'\n  <link name="tip">{INERTIAL}</link>'
TIP_JOINT = (
    '\n  <joint name="wrist" type="revolute"><parent link="fore"/><child link="tip"/><origin xyz="0 0 0.4"/>'
    '<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="3"/></joint>'
)

#: One defect each: the pieces replaced, and words the one stderr line must hold.
BAD = {
    "xacro expression as mass": ({"fore_mass": "${m}"}, ["link 'fore'", "${m}", "expand it with xacro first"]),
    "xacro $(find)": ({"fore_com": "$(find arm)"}, ["$(find arm)", "expand it with xacro first"]),
    "xacro tag": ({"ns": XACRO_NS, "extra_links": '\n  <xacro:property name="m" value="1"/>'}, ["xacro tag"]),
    "xacro prefix unbound": ({"extra_links": '\n  <xacro:include filename="x.xacro"/>'}, ["is a xacro file"]),
    "infinite mass": ({"fore_mass": "inf"}, ["link 'fore'", "mass value='inf'", "finite mass"]),
    "negative mass": ({"fore_mass": "-1"}, ["link 'fore'", "mass value='-1'", "≥ 0"]),
    "mass not a number": ({"fore_mass": "heavy"}, ["link 'fore'", "'heavy'", "not a number"]),
    "inertia not a number": ({"ixx": "big"}, ["link 'fore'", "ixx", "not a number"]),
    "inertia infinite": ({"ixx": "nan"}, ["link 'fore'", "ixx", "finite"]),
    "negative principal moment": ({"ixx": "-0.01"}, ["link 'fore'", "not positive semi-definite", "-0.01"]),
    "triangle inequality": (
        {"ixx": "0.001", "ixy": "0"},
        ["link 'fore'", "triangle inequality", "balanceinertia", "--balance-inertia"],
    ),
    "zero axis": ({"axis": "0 0 0"}, ["joint 'elbow'", "axis", "is zero"]),
    "non-finite axis": ({"axis": "nan 1 0"}, ["joint 'elbow'", "axis", "finite"]),
    "two-number axis": ({"axis": "0 1"}, ["joint 'elbow'", "axis", "three finite numbers"]),
    "malformed origin": ({"elbow_xyz": "0 0"}, ["joint 'elbow'", "origin xyz='0 0'", "three finite numbers"]),
    "missing parent link": ({"shoulder_parent": "chassis"}, ["joint 'shoulder'", "parent link 'chassis'"]),
    "missing child link": ({"elbow_child": "forearm"}, ["joint 'elbow'", "child link 'forearm'"]),
    "second root": ({"extra_links": TIP}, ["2 root links", "'tip'"]),
    "link with two parents": (
        {"extra_joints": TIP_JOINT.replace('"tip"', '"upper"')},
        ["link 'upper'", "joints 'shoulder' and 'wrist'", "loop"],
    ),
    "loop without a root": ({"shoulder_parent": "fore"}, ["loop"]),
    "duplicate link": ({"extra_links": '\n  <link name="fore"/>'}, ["two <link> elements", "'fore'"]),
    "duplicate joint": ({"elbow": "shoulder"}, ["two <joint> elements", "'shoulder'"]),
    "unknown joint type": ({"elbow_type": "hinge"}, ["could not be parsed", "hinge"]),
    "limit not a number": ({"lower": "low"}, ["could not be parsed", "low"]),
}


def write(tmp_path, **pieces):
    """A URDF of :data:`ARM` with ``pieces`` replaced, written into ``tmp_path``."""
    path = tmp_path / "arm.urdf"
    path.write_text(ARM.format(**(GOOD | pieces)), encoding="utf-8")
    return path


@pytest.mark.parametrize("command", ["track", "inspect"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_damaged_urdf_is_refused_in_one_line(capfd, tmp_path, case, command):
    """One stderr line naming the defect (urdfdom's own output captured), exit 1, no traceback, nothing written."""
    pieces, words = BAD[case]
    urdf = write(tmp_path, **pieces)
    out_dir = tmp_path / "out"
    argv = ["track", "--urdf", str(urdf), "--duration", "0.2", "--out", str(out_dir)]
    code, out, err = run(capfd, *(argv if command == "track" else ["inspect", "--urdf", str(urdf)]))
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rise-arm: error: "), err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert "Traceback" not in err and out == ""
    assert not out_dir.exists()


VALID = {
    "massless intermediate link": {
        "extra_links": '\n  <link name="flange"><inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>',
        "elbow_child": "flange",
        "extra_joints": '\n  <joint name="mount" type="fixed"><parent link="flange"/><child link="fore"/></joint>',
    },
    "fixed joint chain": {
        "extra_links": TIP + '\n  <link name="tool"/>',
        "extra_joints": '\n  <joint name="wrist" type="fixed"><parent link="fore"/><child link="tip"/>'
        '<origin xyz="0 0 0.4"/></joint>\n  <joint name="tool_mount" type="fixed"><parent link="tip"/>'
        '<child link="tool"/><origin xyz="0 0 0.05" rpy="0 0 1.57"/></joint>',
    },
    "unused xacro namespace of an expanded file": {"ns": XACRO_NS},
}


@pytest.mark.parametrize("case", sorted(VALID))
def test_valid_oddities_complete(capfd, tmp_path, case):
    """An arm with a massless link, fixed joints or a leftover namespace tracks both joints, quietly."""
    urdf = write(tmp_path, **VALID[case])
    code, out, err = run(capfd, "track", "--urdf", str(urdf), "--duration", "0.2")
    assert code == 0, err
    assert "(2 joints)" in out.splitlines()[0] and out.rstrip().endswith("success: yes")
    assert "Error" not in err and "Traceback" not in err


def test_meshless_arm_is_recorded_with_html(capfd, tmp_path):
    """A URDF without any geometry is recorded: the page holds the kinematic skeleton."""
    urdf = write(tmp_path)
    page = tmp_path / "arm.html"
    code, _, err = run(capfd, "track", "--urdf", str(urdf), "--duration", "0.2", "--html", str(page))
    assert code == 0, err
    html = page.read_text(encoding="utf-8")
    payload = re.search(r'<script id="rise-arm-scene" type="application/octet-stream">(.*?)</script>', html, re.S)
    scene = gzip.decompress(base64.b64decode(payload.group(1)))
    for part in (b"skeleton_link_elbow", b"skeleton_joint_shoulder", b"skeleton_tool_z"):
        assert part in scene


#: A shell on the fore link whose mesh is in a package no folder given holds.
MISSING_MESH = {
    "extra_links": '\n  <link name="shell"><visual><geometry><mesh filename="package://arm_description/shell.stl"/>'
    "</geometry></visual></link>",
    "extra_joints": '\n  <joint name="shell_mount" type="fixed"><parent link="fore"/><child link="shell"/></joint>',
}


def test_missing_meshes_are_noted_only_when_drawn(capfd, tmp_path):
    """A run without a view reads no mesh and notes nothing; --html notes the missing mesh and draws the skeleton."""
    urdf = write(tmp_path, **MISSING_MESH)
    code, out, err = run(capfd, "track", "--urdf", str(urdf), "--duration", "0.2")
    assert code == 0 and out.rstrip().endswith("success: yes"), err
    assert "mesh" not in err
    page = tmp_path / "arm.html"
    code, _, err = run(capfd, "track", "--urdf", str(urdf), "--duration", "0.2", "--html", str(page))
    assert code == 0, err
    (line,) = [line for line in err.splitlines() if "meshes not loaded" in line]
    assert line.startswith("note: meshes not loaded") and "package arm_description" in line
    assert b"skeleton_link_elbow" in gzip.decompress(
        base64.b64decode(re.search(r'octet-stream">(.*?)</script>', page.read_text(), re.S).group(1))
    )


def test_balance_inertia_on_request_tracks_the_balanced_arm(capfd, tmp_path):
    """--balance-inertia (robot.balance_inertia) tracks a triangle-breaking arm, saying what it changed."""
    urdf = write(tmp_path, ixx="0.001")
    code, out, err = run(capfd, "track", "--urdf", str(urdf), "--duration", "0.2", "--balance-inertia")
    assert code == 0, err
    assert "inertia of link 'fore' balanced" in err and out.rstrip().endswith("success: yes")
    config = tmp_path / "balanced.toml"
    config.write_text(f'[robot]\nurdf = "{urdf}"\nbalance_inertia = "yes"\n')
    code, _, err = run(capfd, "track", "--config", str(config), "--duration", "0.2")
    assert code == 1 and err.strip() == "rise-arm: error: robot.balance_inertia = 'yes'; expected true or false"
