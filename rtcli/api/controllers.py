"""Which controller a replay runs under: rtcli's own board, or ros2_control's
joint_trajectory_controller (JTC) with a goal exported as `rtcli export` writes it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rtcli.api import arguments
from rtcli.core.errors import ArgumentError
from rtcli.core.profile import Profile
from rtcli.core.ros2_control.joint_mapping import EffortUnit, JointMapping, TurntableState
from rtcli.core.ros2_control.jtc_loop import MAX_UPDATE_RATE, JtcSettings, default_update_rate

CONTROLLERS = ("rtcli", "jtc")
"""rtcli: the paper's board (PD on [φm, φ, x] plus the stored voltages, adaptive on-line
if asked); jtc: a joint_trajectory_controller replaying the exported goal, its table
learnt off-line from each run (`rtcli.core.ros2_control.learning`)."""


@dataclass(frozen=True)
class Controller:
    """A replay's controller: its name (`CONTROLLERS`) and, for a JTC, the
    controller_manager's update rate (Hz; None: the board's rate rounded up), the effort's
    unit and the coordinate the turntable joint's state carries
    (`rtcli.core.ros2_control.joint_mapping`)."""

    name: str = "rtcli"
    update_rate: int | None = None
    effort: str = EffortUnit.VOLTAGE.value
    turntable_state: str = TurntableState.MOTOR.value

    @property
    def is_jtc(self) -> bool:
        """Whether it is a joint_trajectory_controller."""
        return self.name == "jtc"

    def jtc(self, profile: Profile) -> JtcSettings | None:
        """The JTC of a profile's robot, or None for rtcli's controller."""
        if not self.is_jtc:
            return None
        mapping = JointMapping.of(
            profile, EffortUnit(self.effort), TurntableState(self.turntable_state)
        )
        return JtcSettings(mapping, self.update_rate)

    def record(self, profile: Profile) -> dict[str, str]:
        """The run file's record of it: controller, and for a JTC update_rate (Hz), effort,
        turntable_state."""
        if not self.is_jtc:
            return {"controller": self.name}
        rate = self.update_rate or default_update_rate(profile)
        return {
            "controller": self.name,
            "update_rate": str(rate),
            "effort": self.effort,
            "turntable_state": self.turntable_state,
        }


RTCLI = Controller()


def controller_of(
    controller: Any = "rtcli", update_rate: Any = None, effort: Any = None,
    turntable_state: Any = None,
) -> Controller:  # fmt: skip
    """A replay's controller from `replay`'s arguments, each checked: the JTC's options
    refused with rtcli's controller."""
    name = arguments.choice("controller", controller, CONTROLLERS)
    rate = arguments.optional(arguments.integer, "update_rate", update_rate)
    unit = arguments.optional(arguments.choice_of([u.value for u in EffortUnit]), "effort", effort)
    state = arguments.optional(
        arguments.choice_of([s.value for s in TurntableState]), "turntable_state", turntable_state
    )
    if name != "jtc":
        for option, value in (("update_rate", rate), ("effort", unit),
                              ("turntable_state", state)):  # fmt: skip
            if value is not None:
                raise ArgumentError(option, value, "applies to the jtc controller only")
        return RTCLI
    if rate is not None and not 1 <= rate <= MAX_UPDATE_RATE:
        raise ArgumentError("update_rate", rate, f"expected 1 to {MAX_UPDATE_RATE:,} Hz", unit="Hz")
    return Controller(
        "jtc", rate, unit or EffortUnit.VOLTAGE.value, state or TurntableState.MOTOR.value
    )
