"""The rigid-body model behind the URDF: its links add up to rtcli's J2(x) and carriage
mass, its inverse dynamics is the paper's eqs. 3-4, and the control model's coupling terms
are its own (the drive trains' reflected inertia is all that the control model adds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rtcli.core.control.computed_torque import control_model
from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.rigid_body import (
    RigidBodyModel,
    RigidLink,
    rigid_body_model,
    rigid_inverse_dynamics,
    rigid_model,
)
from rtcli.core.mechanics.robot_model import turntable_inertia, turntable_inertia_dx
from tests.physics import default_profile, shipped_path

STROKE = np.linspace(-0.270, 0.365, 7)
LOADS = (0.0, 20.0, 50.0)


def _inertia_about_axis(link: RigidLink, radius_of_frame: float) -> float:
    """A link's inertia about the turntable's axis, its frame at that radius along x:
    its own Izz plus m r² of its centre of mass (parallel axes)."""
    cx, cy, _ = link.center_of_mass
    return link.inertia[2] + link.mass * ((radius_of_frame + cx) ** 2 + cy**2)


def _j2_of_links(bodies: RigidBodyModel, x: float) -> float:
    total = _inertia_about_axis(bodies.turntable, 0.0) + _inertia_about_axis(bodies.arm, x)
    if bodies.payload is not None:
        total += _inertia_about_axis(bodies.payload, x + bodies.tip_offset)
    return total


@pytest.mark.parametrize("load", LOADS)
def test_the_links_add_up_to_rtclis_turntable_inertia_and_carriage_mass(load: float) -> None:
    profile = default_profile()
    bodies = rigid_body_model(profile, load)
    for x in STROKE:
        assert _j2_of_links(bodies, x) == pytest.approx(
            turntable_inertia(profile, x, load), rel=1e-14
        )
    moving = bodies.arm.mass + (bodies.payload.mass if bodies.payload else 0.0)
    assert moving == profile.arm.moving_mass + load
    assert bodies.turntable.center_of_mass[:2] == (0.0, 0.0)  # on the axis: gravity does no work


def test_the_links_are_physical_bodies() -> None:
    """Positive mass, inertias that satisfy the triangle inequality (a body could have them),
    the arm a uniform box of its own mass and inertia, the payload a point."""
    profile = default_profile()
    bodies = rigid_body_model(profile, 50.0)
    assert bodies.payload is not None
    for link in (bodies.turntable, bodies.arm, bodies.payload):
        assert link.mass > 0.0
        a, b, c = link.inertia
        assert min(a, b, c) >= 0.0
        assert a + b >= c and b + c >= a and a + c >= b
    length, width, height = bodies.arm.shape.size
    m = bodies.arm.mass
    assert_allclose(
        bodies.arm.inertia,
        [m * (width**2 + height**2) / 12, m * (length**2 + height**2) / 12,
         m * (length**2 + width**2) / 12],
        rtol=1e-12,
    )  # fmt: skip
    assert bodies.payload.inertia == (0.0, 0.0, 0.0)
    assert rigid_body_model(profile, 0.0).payload is None


def test_joint_limits_are_the_profiles() -> None:
    profile = default_profile()
    bodies = rigid_body_model(profile, 10.0)
    rot, arm = profile.rotation, profile.arm
    table, carriage = bodies.turntable_limits, bodies.arm_limits
    assert (table.lower, table.upper, table.velocity) == (
        rot.angle_min,
        rot.angle_max,
        rot.velocity_limit,
    )
    assert (carriage.lower, carriage.upper, carriage.velocity) == (
        arm.stroke_min,
        arm.stroke_max,
        arm.velocity_limit,
    )
    motor = rot.motor
    stall = motor.torque_constant * motor.voltage_limit / motor.resistance
    assert table.effort == pytest.approx(stall * rot.gear_ratio, rel=1e-15)
    screw = profile.translation.spindle
    assert carriage.effort == pytest.approx(stall * 2 * math.pi / screw.lead, rel=1e-15)
    assert bodies.tip_offset == arm.tip_offset


@pytest.mark.parametrize("load", [-1.0, 50.5, math.nan, math.inf])
def test_a_load_outside_zero_to_max_is_refused(load: float) -> None:
    with pytest.raises(InvalidInputError, match="expected 0 to 50 kg"):
        rigid_body_model(default_profile(), load)
    with pytest.raises(InvalidInputError):
        rigid_model(default_profile(), load)


@pytest.mark.parametrize("load", [0.0, 50.0])
def test_inverse_dynamics_is_the_papers_eqs_3_and_4(load: float) -> None:
    """τ_φ = J2 φ̈ + ∂J2/∂x ẋ φ̇, f_x = m ẍ − ½ ∂J2/∂x φ̇², written out by hand."""
    profile = default_profile()
    path = shipped_path("four-waves.yaml")
    tau = rigid_inverse_dynamics(profile, load, path.q, path.dq, path.ddq)
    x, dphi, dx = path.q[:, 1], path.dq[:, 0], path.dq[:, 1]
    j2, j2_dx = turntable_inertia(profile, x, load), turntable_inertia_dx(profile, x, load)
    mass = profile.arm.moving_mass + load
    expected = np.column_stack(
        [j2 * path.ddq[:, 0] + j2_dx * dx * dphi, mass * path.ddq[:, 1] - 0.5 * j2_dx * dphi**2]
    )
    assert tau.shape == (path.samples, 2)
    assert_allclose(tau, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    # the path exercises every term: both axes move at once
    assert np.abs(j2_dx * dx * dphi).max() > 1.0
    assert np.abs(0.5 * j2_dx * dphi**2).max() > 1.0


def test_inverse_dynamics_refuses_mismatched_shapes() -> None:
    q = np.zeros((4, 2))
    with pytest.raises(ValueError, match="share a shape"):
        rigid_inverse_dynamics(default_profile(), 0.0, q, q, np.zeros((4, 3)))


@pytest.mark.parametrize("load", LOADS)
def test_the_control_models_coupling_is_the_rigid_models_and_its_extra_inertia_the_drives(
    load: float,
) -> None:
    """On [φ, x], the Guyan-reduced control model has the rigid model's ∂M/∂x (the same
    Coriolis and centrifugal terms) and its inertia plus a constant: the gear train's on φ,
    the spindle's, motors' and nut's on x, independent of the arm's position and the load."""
    profile = default_profile()
    control, rigid = control_model(profile, load), rigid_model(profile, load)
    rows = [control.index(c) for c in ("gamma", "x")]
    extra = []
    for x in STROKE:
        c, r = control.matrices(x), rigid.matrices(x)
        mass_dx = c.mass_dx[np.ix_(rows, rows)]
        assert_allclose(mass_dx, r.mass_dx, rtol=0.0, atol=1e-9 * np.abs(r.mass_dx).max())
        difference = c.mass[np.ix_(rows, rows)] - r.mass
        assert difference[0, 1] == difference[1, 0] == 0.0
        extra.append(np.diag(difference))
    extra_0 = [
        np.diag(
            control_model(profile, 0.0).matrices(0.0).mass[np.ix_(rows, rows)]
            - rigid_model(profile, 0.0).matrices(0.0).mass
        )
    ]
    assert_allclose(extra, np.broadcast_to(extra_0, (len(STROKE), 2)), rtol=1e-9)
    assert np.all(np.asarray(extra) > 0.0)
