"""The URDF: valid, deterministic XML that yourdfpy reads as the profile's robot, and whose
rigid-body dynamics Pinocchio computes as rtcli does (RNEA against rtcli's own inverse
dynamics of the control model's rigid part, along the four-wave path)."""

from __future__ import annotations

import dataclasses
import importlib
import importlib.metadata
import io
import math
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.rigid_body import rigid_body_model, rigid_inverse_dynamics
from rtcli.core.mechanics.robot_model import turntable_inertia
from rtcli.io.urdf import robot_description
from tests.physics import default_profile, shipped_path

LOADS = (0.0, 20.0, 50.0)
NUMERIC_ATTRIBUTES = ("xyz", "rpy", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
                      "radius", "length", "size", "lower", "upper", "effort", "velocity",
                      "rgba")  # fmt: skip


def _library(module: str, distribution: str) -> ModuleType:
    """The library, or a skip if its distribution is not installed; an installed library
    that fails to import is a failure (the test extra holds it: CI must run these)."""
    try:
        return importlib.import_module(module)
    except ImportError as error:
        try:
            importlib.metadata.version(distribution)
        except importlib.metadata.PackageNotFoundError:
            pytest.skip(f"{module} (PyPI {distribution!r}, in the test extra) is not installed")
        raise AssertionError(f"{distribution} is installed but `import {module}` fails") from error


@pytest.fixture(scope="module")
def pin() -> Any:
    return _library("pinocchio", "pin")


@pytest.fixture(scope="module")
def yourdfpy() -> Any:
    return _library("yourdfpy", "yourdfpy")


# ---------------------------------------------------------------- the text itself


def test_same_profile_same_bytes() -> None:
    profile = default_profile()
    copy = dataclasses.replace(profile, arm=dataclasses.replace(profile.arm))
    assert robot_description(profile, 50.0) == robot_description(copy, 50.0)
    assert robot_description(profile, 50.0) != robot_description(profile, 49.0)


@pytest.mark.parametrize("load", LOADS)
def test_it_is_xml_whose_numbers_read_back_to_the_same_doubles(load: float) -> None:
    text = robot_description(default_profile(), load)
    assert text.startswith('<?xml version="1.0"?>\n<robot name="rt-robot">')
    root = ET.fromstring(text)
    assert root.tag == "robot"
    seen = 0
    for element in root.iter():
        for key in NUMERIC_ATTRIBUTES:
            if key in element.attrib:
                for word in element.attrib[key].split():
                    assert repr(float(word)) == word
                    assert math.isfinite(float(word))
                    seen += 1
    assert seen > 50


INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _attribute(root: ET.Element, path: str, key: str) -> str:
    element = root.find(path)
    assert element is not None, path
    return element.attrib[key]


def test_masses_and_inertias_are_printed_exactly() -> None:
    bodies = rigid_body_model(default_profile(), 50.0)
    root = ET.fromstring(robot_description(default_profile(), 50.0))
    assert bodies.payload is not None
    for link in (bodies.turntable, bodies.arm, bodies.payload):
        prefix = f"link[@name='{link.name}']/inertial"
        assert float(_attribute(root, f"{prefix}/mass", "value")) == link.mass
        inertia = [float(_attribute(root, f"{prefix}/inertia", k)) for k in INERTIA_KEYS]
        assert inertia == [link.inertia[0], 0.0, 0.0, link.inertia[1], 0.0, link.inertia[2]]
        origin = _attribute(root, f"{prefix}/origin", "xyz").split()
        assert tuple(float(v) for v in origin) == link.center_of_mass


def test_joint_names_can_be_chosen_and_bad_ones_are_refused() -> None:
    text = robot_description(default_profile(), 0.0, joint_names=("joint_1", "joint_2"))
    root = ET.fromstring(text)
    assert [j.attrib["name"] for j in root.iter("joint") if j.attrib["type"] != "fixed"] == [
        "joint_1",
        "joint_2",
    ]
    for names in (("a", "a"), ("a",), ("", "b"), ("a b", "c"), ("tip_joint", "arm")):
        with pytest.raises(InvalidInputError, match="joint names"):
            robot_description(default_profile(), 0.0, joint_names=names)


def test_a_load_beyond_the_arms_maximum_is_refused() -> None:
    with pytest.raises(InvalidInputError, match="expected 0 to 50 kg"):
        robot_description(default_profile(), 60.0)


def test_a_profile_name_that_xml_cannot_hold_still_gives_valid_xml() -> None:
    profile = dataclasses.replace(default_profile(), name='rt "robot" <&>\x01 -- x')
    root = ET.fromstring(robot_description(profile, 0.0))
    assert root.attrib["name"] == 'rt "robot" <&>\ufffd -- x'


# ---------------------------------------------------------------- a URDF library reads it


@pytest.mark.parametrize("load", LOADS)
def test_yourdfpy_reads_the_profiles_robot(yourdfpy: Any, load: float) -> None:
    profile = default_profile()
    text = robot_description(profile, load)
    robot = yourdfpy.URDF.load(io.BytesIO(text.encode("utf-8")))
    assert robot.validate(), robot.errors
    assert robot.base_link == "base_link"
    assert robot.actuated_joint_names == ["turntable", "arm"]
    table, arm = robot.joint_map["turntable"], robot.joint_map["arm"]
    assert table.type == "revolute" and arm.type == "prismatic"
    assert_allclose(table.axis, [0.0, 0.0, 1.0])
    assert_allclose(arm.axis, [1.0, 0.0, 0.0])
    rot = profile.rotation
    assert (table.limit.lower, table.limit.upper) == (rot.angle_min, rot.angle_max)
    assert table.limit.velocity == rot.velocity_limit
    assert table.limit.effort == pytest.approx(80.0 * rot.gear_ratio)  # 0.3 N m/A x 120 V / 0.45 Ω
    assert (arm.limit.lower, arm.limit.upper) == (profile.arm.stroke_min, profile.arm.stroke_max)
    assert arm.limit.velocity == profile.arm.velocity_limit
    masses = {name: link.inertial.mass for name, link in robot.link_map.items() if link.inertial}
    assert masses["arm_link"] == profile.arm.moving_mass
    assert masses["turntable_link"] > 0.0
    assert masses.get("payload_link", 0.0) == load
    assert robot.link_map["turntable_link"].inertial.inertia[2, 2] == (
        profile.rotation.stages[-1].output_inertia
    )
    assert robot.link_map["arm_link"].inertial.inertia[2, 2] == profile.arm.moving_inertia
    # The tip is at radius x + tip_offset, at angle φ, wherever the joints are.
    phi, x = 0.7, -0.2
    robot.update_cfg(np.array([phi, x]))
    tip = robot.get_transform("tip_link", "base_link")[:3, 3]
    radius = x + profile.arm.tip_offset
    assert_allclose(tip[:2], [radius * math.cos(phi), radius * math.sin(phi)], atol=1e-15)
    arm_com = robot.get_transform("arm_link", "base_link") @ np.array(
        [*robot.link_map["arm_link"].inertial.origin[:3, 3], 1.0]
    )
    radius = x + profile.arm.moving_com_offset  # negative: behind the axis
    assert_allclose(arm_com[:2], [radius * math.cos(phi), radius * math.sin(phi)], atol=1e-15)


def _check_urdf() -> str | None:
    """urdfdom's `check_urdf` (the parser of ROS's robot_state_publisher), which Pinocchio's
    wheel brings along (cmeel-urdfdom), in this environment or on PATH."""
    beside = Path(sys.executable).parent / "check_urdf"
    return str(beside) if beside.is_file() else shutil.which("check_urdf")


@pytest.mark.parametrize("load", [0.0, 50.0])
def test_urdfdom_parses_the_tree(tmp_path: Path, load: float) -> None:
    program = _check_urdf()
    if program is None:
        pytest.skip("urdfdom's check_urdf is not installed (it comes with Pinocchio's wheel)")
    path = tmp_path / "rt-robot.urdf"
    path.write_text(robot_description(default_profile(), load), encoding="utf-8")
    result = subprocess.run(
        [program, str(path)], capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Successfully Parsed XML" in result.stdout
    assert "root Link: base_link" in result.stdout
    chain = ["turntable_link", "arm_link", "tip_link"] + (["payload_link"] if load else [])
    assert [line.split()[-1] for line in result.stdout.splitlines() if "child(1):" in line] == chain


# ---------------------------------------------------------------- Pinocchio's dynamics


def _pinocchio_model(pin: Any, load: float) -> Any:
    model = pin.buildModelFromXML(robot_description(default_profile(), load))
    assert [model.names[i] for i in range(1, model.njoints)] == ["turntable", "arm"]
    assert model.nq == model.nv == 2  # a revolute joint with limits: one angle, not cos/sin
    return model


def _relative_difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """max |a − b| / max |b| per joint (column) over the samples."""
    return np.asarray(np.abs(a - b).max(axis=0) / np.abs(b).max(axis=0))


@pytest.mark.parametrize("load", LOADS)
def test_pinocchios_rnea_equals_rtclis_rigid_inverse_dynamics_along_four_waves(
    pin: Any, load: float
) -> None:
    """RNEA of the URDF (gravity −9.81 m/s² along the turntable's axis, as Pinocchio's
    default has it) against τ_φ = J2 φ̈ + ∂J2/∂x ẋ φ̇, f_x = m ẍ − ½ ∂J2/∂x φ̇² of
    rtcli's lumped model, at every sample of the four-wave path: 1e-9 relative."""
    model = _pinocchio_model(pin, load)
    data = model.createData()
    assert_allclose(model.gravity.linear, [0.0, 0.0, -9.81])
    path = shipped_path("four-waves.yaml")
    ours = rigid_inverse_dynamics(default_profile(), load, path.q, path.dq, path.ddq)
    theirs = np.array(
        [
            np.array(pin.rnea(model, data, q, dq, ddq))
            for q, dq, ddq in zip(path.q, path.dq, path.ddq, strict=True)
        ]
    )
    assert np.all(_relative_difference(theirs, ours) < 1e-9)
    assert np.abs(ours).max(axis=0).min() > 10.0  # a path that moves both joints hard


@pytest.mark.parametrize("load", LOADS)
def test_pinocchios_mass_matrix_is_diag_j2_and_carriage_mass(pin: Any, load: float) -> None:
    profile = default_profile()
    model = _pinocchio_model(pin, load)
    data = model.createData()
    for x in np.linspace(profile.arm.stroke_min, profile.arm.stroke_max, 5):
        mass = np.array(pin.crba(model, data, np.array([0.4, x])))
        mass = np.triu(mass) + np.triu(mass, 1).T  # crba fills the upper triangle
        expected = np.diag([turntable_inertia(profile, x, load), profile.arm.moving_mass + load])
        assert_allclose(mass, expected, rtol=1e-13, atol=1e-13 * expected.max())
        gravity = np.array(pin.computeGeneralizedGravity(model, data, np.array([0.4, x])))
        assert_allclose(gravity, 0.0, atol=1e-12)  # along the axis: no work on either joint


def test_pinocchios_rnea_equals_rtclis_at_random_states_over_the_stroke(pin: Any) -> None:
    """Beyond the path: 300 states with the arm anywhere on its stroke, speeds and
    accelerations up to twice the design limits, each with a random payload."""
    profile = default_profile()
    rng = np.random.default_rng(21)
    arm, rot = profile.arm, profile.rotation
    worst = 0.0
    for load in rng.uniform(0.0, arm.max_load, 6):
        model = pin.buildModelFromXML(robot_description(profile, float(load)))
        data = model.createData()
        n = 50
        q = np.column_stack(
            [rng.uniform(rot.angle_min, rot.angle_max, n),
             rng.uniform(arm.stroke_min, arm.stroke_max, n)]
        )  # fmt: skip
        dq = rng.uniform(-2.0, 2.0, (n, 2)) * [rot.velocity_limit, arm.velocity_limit]
        ddq = rng.uniform(-2.0, 2.0, (n, 2)) * [rot.acceleration_limit, arm.acceleration_limit]
        ours = rigid_inverse_dynamics(profile, float(load), q, dq, ddq)
        theirs = np.array(
            [np.array(pin.rnea(model, data, *s)) for s in zip(q, dq, ddq, strict=True)]
        )
        worst = max(worst, float(_relative_difference(theirs, ours).max()))
    assert worst < 1e-9
