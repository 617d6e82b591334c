"""Real files for the report / compare / plot tests, made once per session by the CLI.

Import the fixture into a test module: ``from tests.cli.report_fixtures import made  # noqa``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner, Result

from rtcli.cli import compare_cmd, plot_cmd, report_cmd
from rtcli.io.profile_yaml import shipped_file

SPEC = shipped_file("trajectories", "skew-sine.yaml")
FOUR_WAVES = shipped_file("trajectories", "four-waves.yaml")
PROFILE = shipped_file("profiles", "rt-robot.yaml")

# The skew-sine spec: rest 0.35 s, out 2.8 s, dwell 0.7 s, back 2.8 s, rest 0.35 s.
WAVE = (0.35, 6.65)
TURNTABLE_STROKE, ARM_STROKE, SEGMENT = 1.0, 0.5, 2.8


def report_app() -> typer.Typer:
    """The commands registered as in rtcli/cli/app.py."""
    app = typer.Typer(pretty_exceptions_enable=False)

    @app.callback()
    def _root() -> None:
        """Test app."""

    app.command("report")(report_cmd.report)
    app.add_typer(compare_cmd.app, name="compare")
    app.command("plot")(plot_cmd.plot)
    return app


def invoke(*args: str | Path) -> Result:
    """Run one of the report commands; stdout and stderr apart."""
    return CliRunner().invoke(report_app(), [str(a) for a in args])


@dataclass(frozen=True)
class Made:
    """The files: a trajectory, its voltages, runs of it and a few others."""

    folder: Path
    trajectory: Path
    voltages: Path
    fixed: Path  # fixed gains, no load
    loaded: Path  # fixed gains, 50 kg
    adaptive: Path  # adaptive, 50 kg
    four_waves: Path  # another path (four waves), fixed gains, no load
    other_profile: Path  # the skew-sine path on a copy of the profile (another digest)
    teach: Path  # a teach-kind file: /trajectory and /measured/joint_states


def _rtcli(*args: str | Path) -> None:
    from rtcli.cli.app import app

    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output


def _teach_file(trajectory: Path, out: Path) -> None:
    import numpy as np

    from rtcli.io.mcap import McapOutput, read_mcap
    from rtcli.io.profile_yaml import load_profile
    from rtcli.io.robot_files import (
        MEASURED,
        Provenance,
        read_trajectory,
        seconds_to_ns,
        write_provenance,
        write_trajectory,
    )

    tr = read_trajectory(read_mcap(trajectory))
    with McapOutput(out) as mcap:
        write_provenance(mcap, Provenance("teach", "rtcli teach", {}, 3, load_profile(None)))
        write_trajectory(mcap, tr)
        mcap.write_joint_states(
            MEASURED,
            seconds_to_ns(tr.t),
            ("turntable", "arm"),
            position=tr.q * np.array([1.0, 0.5]),
            velocity=tr.dq * np.array([1.0, 0.5]),
        )
        force = np.zeros((tr.samples, 3))
        force[10] = [3.0, 4.0, 0.0]  # |F| = 5 N
        torque = np.zeros((tr.samples, 3))
        torque[20] = [0.0, -1.0, 0.0]
        mcap.write_wrench("/force_sensor/wrench", seconds_to_ns(tr.t), "sensor", force, torque)


_MADE: list[Made] = []  # each importing module gets its own fixture: make the files once


@pytest.fixture(scope="session")
def made(tmp_path_factory: pytest.TempPathFactory) -> Made:
    if not _MADE:
        _MADE.append(_make(tmp_path_factory.mktemp("report")))
    return _MADE[0]


def _make(folder: Path) -> Made:
    m = Made(
        folder=folder,
        trajectory=folder / "T.mcap",
        voltages=folder / "V.mcap",
        fixed=folder / "R.mcap",
        loaded=folder / "RL.mcap",
        adaptive=folder / "RA.mcap",
        four_waves=folder / "F.mcap",
        other_profile=folder / "RP.mcap",
        teach=folder / "teach.mcap",
    )
    _rtcli("trajectory", "skew-sine", SPEC, "-o", m.trajectory)
    _rtcli("feedforward", m.trajectory, "-o", m.voltages)
    _rtcli("replay", m.voltages, "-o", m.fixed, "--quiet")
    _rtcli("replay", m.voltages, "-o", m.loaded, "--load", "50", "--quiet")
    _rtcli("replay", m.voltages, "-o", m.adaptive, "--load", "50", "--adaptive", "--quiet")
    _rtcli("replay", FOUR_WAVES, "-o", m.four_waves, "--quiet")
    copy = folder / "copy.yaml"
    copy.write_text(PROFILE.read_text(encoding="utf-8") + "\n# a copy\n", encoding="utf-8")
    _rtcli("replay", SPEC, "-o", m.other_profile, "--profile", copy, "--quiet")
    _teach_file(m.trajectory, m.teach)
    return m
