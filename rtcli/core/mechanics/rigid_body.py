"""The robot as rigid bodies on two joints: what a URDF holds, and its inverse dynamics.

Frames (z up the turntable's axis, as ROS's REP 103 has it):

* base: fixed to the ground, its origin on the turntable's axis at the floor; it carries
  only the pedestal's geometry (the rotational module, "a cylinder ... fixed to a
  groundplate", paper §2.2).
* turntable: the revolute joint φ about z, its frame `turntable_height` above the base on
  the axis (the table's top face); φ = 0 points the arm along the base's x.
* arm: the prismatic joint x along the turntable's x, its origin ON THE TURNTABLE'S AXIS
  (`arm_height` above the table's frame). So the arm frame sits at radius x, and a point
  at offset c along the arm frame's x is at radius x + c: the arm's centre of mass at
  x + moving_com_offset, the tip at x + tip_offset, exactly the radii of rtcli's
  J2(x) (`rtcli.core.mechanics.robot_model.turntable_inertia`). x = 0 is mid-stroke in
  the paper's sense; the joint's limits are the stroke [stroke_min, stroke_max].
* tip: fixed on the arm at x = tip_offset (the force sensor's end); the payload, when
  there is one, is a point mass at the tip (rtcli's J2 counts it as m_load (x + l)², no
  inertia of its own).

The numbers are rtcli's lumped model and nothing else: the turntable's inertia about its
axis is the last gear stage's output inertia (the table with everything fixed on it), the
arm's moving mass has `moving_inertia` about its own centre of mass, the payload is a
point. So J2(x) = J_table + J_arm + m_arm (x + c)² + m_load (x + l)² and the carriage
mass m = m_arm + m_load are what any rigid-body code computes from these links.

What rtcli's lumped model does not fix, and what cannot change the two joints' dynamics,
is chosen for display and stated here: the table's radius and thickness (its mass follows
from its inertia as a uniform disc's), the arm's cross-section (its length follows from
its inertia as a uniform box's), the pedestal's height, the payload sphere's radius (steel).
The table's centre of mass lies on its axis and gravity runs along that axis, so neither
the table's mass nor gravity does work on either joint.

Not here, by design: the drive trains (motors, gear stages, spindle, nut). They sit behind
the joints (ros2_control's transmissions and actuators) and the control model carries
them as reflected inertia beyond J2(x) and m (`rigid_model`'s docstring), along with the
springs and the friction, which a rigid-body model leaves out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from rtcli.core.arrays import Array
from rtcli.core.errors import InvalidInputError
from rtcli.core.mechanics.robot_model import (
    ARM,
    TURNTABLE,
    MechanicalModel,
    ModelMatrices,
    extended_model,
    generalized_forces,
)
from rtcli.core.profile import DCMotor, Profile

TABLE_RADIUS = 0.4
"""m, the turntable disc drawn (display; its mass is 2 J_table / r²)."""
TABLE_THICKNESS = 0.05
"""m, the turntable disc's thickness (display)."""
PEDESTAL_HEIGHT = 0.8
"""m, the table's top face above the floor (display)."""
PEDESTAL_RADIUS = 0.3
"""m, the rotational module's cylinder under the table (display)."""
ARM_SECTION = 0.12
"""m, side of the arm's square cross-section (display; at most √(6 J_arm / m_arm), so that
the arm is a uniform box of its own mass and inertia)."""
PAYLOAD_DENSITY = 7850.0
"""kg/m³, steel: the payload is drawn as a sphere of this density (display)."""
SMALLEST_SIZE = 1e-3
"""m, the smallest extent drawn (a degenerate profile still gets a visible shape)."""
RIGID_COORDINATES: tuple[str, str] = (TURNTABLE, ARM)
"""The rigid model's coordinates [γ (turntable, rad), x (carriage, m)]."""


@dataclass(frozen=True)
class Shape:
    """Visual and collision geometry of a link, centred at its centre of mass, along its axes.

    kind "cylinder": size (radius, length along z); "box": size (x, y, z extents);
    "sphere": size (radius,). All m.
    """

    kind: Literal["cylinder", "box", "sphere"]
    size: tuple[float, ...]


@dataclass(frozen=True)
class RigidLink:
    """A rigid body in its link's frame.

    mass: kg (0 for a link that carries no inertia: its URDF link has no `<inertial>`).
    center_of_mass: (3,) m, in the link's frame.
    inertia: (3,) principal moments (Ixx, Iyy, Izz) about the centre of mass along the
    link's axes, kg m² (the products of inertia are zero).
    shape: what is drawn and collides, centred at `shape_origin` (3,) m in the link's frame.
    """

    name: str
    mass: float
    center_of_mass: tuple[float, float, float]
    inertia: tuple[float, float, float]
    shape: Shape
    shape_origin: tuple[float, float, float]


@dataclass(frozen=True)
class JointLimits:
    """A joint's range and limits: lower, upper (rad or m), velocity (rad/s or m/s), effort
    (N m or N), the last the largest the drive delivers (its motor stalled at the
    amplifier's voltage limit, Kt U_max / R, through the transmission's ratio)."""

    lower: float
    upper: float
    velocity: float
    effort: float


@dataclass(frozen=True)
class RigidBodyModel:
    """The robot as rigid links (module docstring for the frames).

    turntable_height: m, the turntable frame above the base frame, on the axis.
    arm_height: m, the arm frame above the turntable frame, on the axis at x = 0.
    tip_offset: m, the tip frame along the arm frame's x (radius x + tip_offset).
    payload: None without a payload (load 0 kg).
    """

    base: RigidLink
    turntable: RigidLink
    arm: RigidLink
    payload: RigidLink | None
    turntable_height: float
    arm_height: float
    tip_offset: float
    turntable_limits: JointLimits
    arm_limits: JointLimits
    load: float


def stall_torque(motor: DCMotor) -> float:
    """Kt U_max / R: the motor's torque at standstill with the amplifier saturated, N m."""
    return motor.torque_constant * motor.voltage_limit / motor.resistance


def check_load(profile: Profile, load: float) -> None:
    """Refuse a payload outside 0 … max_load kg (InvalidInputError)."""
    if not (math.isfinite(load) and 0.0 <= load <= profile.arm.max_load):
        raise InvalidInputError(
            f"load {load:g} kg: expected 0 to {profile.arm.max_load:g} kg (the arm's maximum load)"
        )


def rigid_body_model(profile: Profile, load: float = 0.0) -> RigidBodyModel:
    """The links, frames and joint limits of the robot with a payload of `load` kg at the
    tip, from the profile's lumped model (module docstring)."""
    check_load(profile, load)
    rot, arm = profile.rotation, profile.arm
    j_table = rot.stages[-1].output_inertia
    table_mass = 2.0 * j_table / TABLE_RADIUS**2
    table_transverse = j_table / 2.0 + table_mass * TABLE_THICKNESS**2 / 12.0
    table_center = (0.0, 0.0, -TABLE_THICKNESS / 2.0)
    turntable = RigidLink(
        name="turntable_link",
        mass=table_mass,
        center_of_mass=table_center,
        inertia=(table_transverse, table_transverse, j_table),
        shape=Shape("cylinder", (TABLE_RADIUS, TABLE_THICKNESS)),
        shape_origin=table_center,
    )
    m_arm, j_arm = arm.moving_mass, arm.moving_inertia
    section = min(ARM_SECTION, math.sqrt(6.0 * j_arm / m_arm))
    length = math.sqrt(max(12.0 * j_arm / m_arm - section**2, 0.0))
    arm_center = (arm.moving_com_offset, 0.0, 0.0)
    arm_link = RigidLink(
        name="arm_link",
        mass=m_arm,
        center_of_mass=arm_center,
        inertia=(m_arm * section**2 / 6.0, j_arm, j_arm),
        shape=Shape("box", tuple(max(s, SMALLEST_SIZE) for s in (length, section, section))),
        shape_origin=arm_center,
    )
    payload = None
    if load > 0.0:
        radius = (3.0 * load / (4.0 * math.pi * PAYLOAD_DENSITY)) ** (1.0 / 3.0)
        payload = RigidLink(
            name="payload_link",
            mass=load,
            center_of_mass=(0.0, 0.0, 0.0),
            inertia=(0.0, 0.0, 0.0),  # a point mass, as in J2(x)
            shape=Shape("sphere", (max(radius, SMALLEST_SIZE),)),
            shape_origin=(0.0, 0.0, 0.0),
        )
    pedestal_center = (0.0, 0.0, PEDESTAL_HEIGHT / 2.0)
    base = RigidLink(
        name="base_link",
        mass=0.0,
        center_of_mass=pedestal_center,
        inertia=(0.0, 0.0, 0.0),
        shape=Shape("cylinder", (PEDESTAL_RADIUS, PEDESTAL_HEIGHT)),
        shape_origin=pedestal_center,
    )
    tr = profile.translation
    return RigidBodyModel(
        base=base,
        turntable=turntable,
        arm=arm_link,
        payload=payload,
        turntable_height=PEDESTAL_HEIGHT,
        arm_height=section / 2.0,
        tip_offset=arm.tip_offset,
        turntable_limits=JointLimits(
            lower=rot.angle_min,
            upper=rot.angle_max,
            velocity=rot.velocity_limit,
            effort=stall_torque(rot.motor) * rot.gear_ratio,
        ),
        arm_limits=JointLimits(
            lower=arm.stroke_min,
            upper=arm.stroke_max,
            velocity=arm.velocity_limit,
            effort=stall_torque(tr.motor) * tr.spindle.ratio,
        ),
        load=load,
    )


def _block(matrix: Array, keep: list[int]) -> Array:
    return np.asarray(matrix[..., keep, :][..., :, keep], dtype=np.float64)


def rigid_model(profile: Profile, load: float = 0.0) -> MechanicalModel:
    """The 2-DOF rigid model [γ, x] (RIGID_COORDINATES) of rtcli's lumped model: the
    turntable's and the carriage's bodies of the extended model, M = diag(J2(x), m) with
    ∂M/∂x = diag(∂J2/∂x, 0), no springs, no dampers, no friction; its inputs are the joint
    torque (N m) and force (N) themselves.

    These are the bodies that the Guyan reduction condenses the control model from, and
    its coupling terms: the control model's ∂M/∂x is this one's on [φ, x], its inertia is
    this one's plus the drive trains' reflected inertia (constant: the gear train's on φ,
    the spindle's, motor's and nut's on x), which a URDF leaves to the actuators.
    """
    check_load(profile, load)
    extended = extended_model(profile, load)
    keep = [extended.index(c) for c in RIGID_COORDINATES]

    def matrices(x: float | Array) -> ModelMatrices:
        m = extended.matrices(x)
        zero = np.zeros_like(_block(m.mass, keep))
        return ModelMatrices(
            mass=_block(m.mass, keep),
            mass_dx=_block(m.mass_dx, keep),
            damping=zero,
            stiffness=zero,
            stiffness_dx=zero,
        )

    return MechanicalModel(
        name="rigid",
        coordinates=RIGID_COORDINATES,
        input_matrix=np.eye(2),
        friction_directions=np.zeros((0, 2)),
        friction_levels=np.zeros(0),
        friction_velocities=np.zeros(0),
        matrices=matrices,
    )


def rigid_inverse_dynamics(profile: Profile, load: float, q: Array, dq: Array, ddq: Array) -> Array:
    """The joint torque and force (N, 2) [turntable N m, arm N] that move the rigid robot
    along q, q̇, q̈ (N, 2) of [φ (rad), x (m)]:

        τ_φ = J2(x) φ̈ + ∂J2/∂x ẋ φ̇        (the Coriolis term ∂J2/∂t φ̇, paper eq. 3)
        f_x = m ẍ − ½ ∂J2/∂x φ̇²            (the centrifugal force, eq. 4)

    with the payload `load` (kg) at the tip; computed as rtcli's plant and feedforward do,
    M q̈ minus `generalized_forces` of `rigid_model` (flexibility and friction left out).
    """
    q, dq, ddq = (np.asarray(a, dtype=np.float64) for a in (q, dq, ddq))
    if not (q.shape == dq.shape == ddq.shape and q.shape[-1:] == (2,)):
        raise ValueError(
            f"q, dq, ddq must share a shape (N, 2): {q.shape}, {dq.shape}, {ddq.shape}"
        )
    model = rigid_model(profile, load)
    m = model.matrices(q[..., 1])
    zero_input = np.zeros(q.shape)
    inertial = np.einsum("...ij,...j->...i", m.mass, ddq)
    return np.asarray(inertial - generalized_forces(model, m, q, dq, zero_input), dtype=np.float64)
