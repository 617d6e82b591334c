"""The results of rtcli's steps, in memory: a nominal path, its stored voltages, a run, a
teach session. Each writes itself as the MCAP file the command line writes
(`to_mcap`); a run has its statistics, its report and its figure.

Frozen and compared by identity: their arrays are the results, never changed in place.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rtcli.api import arguments
from rtcli.api.controllers import RTCLI, Controller
from rtcli.api.display import Shown, figure, figures
from rtcli.core.arrays import Array
from rtcli.core.control.identification import PayloadIdentification, identify_payload_of_run
from rtcli.core.control.model_error import EXACT, ModelError
from rtcli.core.control.parameters import PARAMETER_NAMES, PARAMETER_UNITS, PAYLOAD
from rtcli.core.control.replay import ReplaySettings
from rtcli.core.control.run_result import Divergence, RunResult
from rtcli.core.control.schedule import Schedule
from rtcli.core.mechanics.plant import Motors
from rtcli.core.paths.trajectory import CONTROL_DOF_NAMES, Trajectory
from rtcli.core.study.statistics import AxisErrorStatistics, error_statistics
from rtcli.core.teach.hand_guiding import TeachRecord
from rtcli.io.mcap import McapOutput
from rtcli.io.profile_yaml import LoadedProfile
from rtcli.io.robot_files import (
    SPEC_ATTACHMENT,
    Provenance,
    RunRecord,
    StoredControl,
    write_provenance,
    write_run,
    write_stored_control,
    write_trajectory,
)
from rtcli.io.run_summary import AXES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rtcli.api.reports import Report

__all__ = [
    "AXES",
    "PARAMETER_NAMES",
    "PARAMETER_UNITS",
    "McapResult",
    "NominalPath",
    "Result",
    "Run",
    "TeachSession",
    "Voltages",
]

_COLUMN = {name: i for i, name in enumerate(CONTROL_DOF_NAMES)}


class McapResult(Shown, ABC):
    """A result that writes itself as the MCAP file the command line writes for it: its
    `compose(out, command, options)` puts the content into an `McapOutput`."""

    @abstractmethod
    def compose(self, out: McapOutput, command: str | None, options: Mapping[str, str] | None
                ) -> None:  # fmt: skip
        """The file's content into `out` (`command` and `options`: the provenance recorded,
        None for the result's own)."""

    def to_mcap(
        self,
        path: str | PathLike[str],
        *,
        force: bool = False,
        command: str | None = None,
        options: Mapping[str, str] | None = None,
    ) -> Path:
        """Write the file `path` (refused if it exists, unless `force`); `command` and
        `options` replace the provenance recorded (the command line's own)."""
        target = arguments.path("path", path)
        force = arguments.flag("force", force)
        with McapOutput(target, force=force) as out:
            self.compose(out, command, options)
        return target

    def to_bytes(self) -> bytes:
        """The file's bytes, not written anywhere."""
        out = McapOutput(Path("memory.mcap"))
        self.compose(out, None, None)
        return out.to_bytes()


@dataclass(frozen=True, eq=False, repr=False)
class NominalPath(McapResult):
    """A nominal path (a skew-sine spec's or a teach session's) on a profile.

    trajectory: the sampled path (`t` (N,) s, `q`, `dq`, `ddq` (N, 2) of [turntable rad,
    arm m], its motion segments and waves); spec_text: the YAML it came from; warnings
    for the user (durations between samples); kind, command, options: what made it (the
    file's provenance). `to_mcap` writes a trajectory file.
    """

    trajectory: Trajectory
    profile: LoadedProfile
    spec_text: str | None = None
    warnings: tuple[str, ...] = ()
    kind: str = "trajectory"
    command: str = "rtcli.skew_sine"
    options: Mapping[str, str] = field(default_factory=dict)

    def headline(self) -> str:
        t = self.trajectory
        waves = t.waves.shape[0]
        spans = f", {waves} wave{'s' if waves != 1 else ''}" if waves else ""
        return f"{self.kind}, {t.samples} samples, {t.duration:.2f} s{spans}"

    def summary(self) -> str:
        t = self.trajectory
        lines = [repr(self), f"profile: {self.profile.source}", f"made by: {self.command}"]
        for col, (name, unit) in enumerate((("turntable", "rad"), ("arm", "m"))):
            q = t.q[:, col]
            lines.append(f"{name}: {q.min():.4g} … {q.max():.4g} {unit}, peak velocity "
                         f"{abs(t.dq[:, col]).max():.3g} {unit}/s")  # fmt: skip
        return "\n".join([*lines, *(f"warning: {w}" for w in self.warnings)])

    @property
    def t(self) -> Array:
        """Sample times (N,), s."""
        return self.trajectory.t

    @property
    def q(self) -> Array:
        """Positions (N, 2): turntable (rad), arm (m)."""
        return self.trajectory.q

    @property
    def waves(self) -> Array:
        """(W, 2) start and end of each wave, s."""
        return self.trajectory.waves

    def compose(self, out: McapOutput, command: str | None, options: Mapping[str, str] | None,
                seed: int | None = None) -> None:  # fmt: skip
        """The trajectory file's content into `out`."""
        provenance = Provenance(
            self.kind, command or self.command, self.options if options is None else options,
            seed, self.profile,
        )  # fmt: skip
        write_provenance(out, provenance)
        if self.spec_text is not None:
            out.add_attachment(SPEC_ATTACHMENT, "application/yaml", self.spec_text.encode())
        write_trajectory(out, self.trajectory)

    def plot(self) -> Figure:
        """The desired path's position, velocity and acceleration (the paper's Fig. 6)."""
        from rtcli.api.figures import figure_of

        return figure_of([self], "path")


@dataclass(frozen=True, eq=False, repr=False)
class TeachSession(McapResult):
    """A simulated teach session (`rtcli.teach`): the recording, the nominal path smoothed
    from it (`path`, which `rtcli.feedforward` takes), how close it passes each point
    (passage (P, 2) rad, m, against `tolerance` (2,)) and which points it misses (numbers
    from 1), the operator script's text and the seed."""

    path: NominalPath
    record: TeachRecord
    script_text: str
    passage: Array
    tolerance: Array
    missed: tuple[int, ...]
    seed: int

    def headline(self) -> str:
        return (
            f"{self.path.trajectory.samples} samples, {self.passage.shape[0]} points, "
            f"{len(self.missed)} missed, seed {self.seed}"
        )

    def summary(self) -> str:
        lines = [repr(self)]
        for k, (phi, x) in enumerate(self.passage, 1):
            miss = " (missed)" if k in self.missed else ""
            lines.append(f"point {k}: passes within {phi:.2g} rad, {x:.2g} m{miss}")
        return "\n".join(lines)

    def compose(self, out: McapOutput, command: str | None, options: Mapping[str, str] | None
                ) -> None:  # fmt: skip
        """The teach file's content into `out`."""
        from rtcli.io.operator_script import write_teach

        provenance = Provenance(
            "teach", command or self.path.command,
            self.path.options if options is None else options, self.seed, self.path.profile,
        )  # fmt: skip
        write_teach(
            out, provenance, self.script_text, self.record, self.path.trajectory,
            self.passage, self.tolerance,
        )  # fmt: skip


@dataclass(frozen=True, eq=False, repr=False)
class Voltages(McapResult):
    """The stored motor voltages of a path: what a replay starts from.

    path: the nominal path; stored: the desired control states (N, 3) of [φm, φ, x], the
    stored voltages (N, 2) V and the parameters θ (18,) they hold; model_error, model_load
    (kg): the control model they were computed with; generation: how many replays made
    them (0: the computed torque itself; a run's are the next replay's); command, options:
    what made them. `to_mcap` writes a voltages file.
    """

    path: NominalPath
    stored: StoredControl
    model_error: ModelError = EXACT
    model_load: float = 0.0
    generation: int = 0
    command: str = "rtcli.feedforward"
    options: Mapping[str, str] = field(default_factory=dict)

    def headline(self) -> str:
        return (
            f"generation {self.generation}, {self.stored.t.shape[0]} samples, "
            f"model error {self.model_error.text()}, model load {self.model_load:g} kg"
        )

    def summary(self) -> str:
        u = self.voltage
        return "\n".join([
            repr(self),
            f"path: {self.path!r}",
            f"peak voltage: rotation motor {abs(u[:, 0]).max():.1f} V, "
            f"arm motor {abs(u[:, 1]).max():.1f} V",
            f"payload the table holds: {self.parameters['payload']:.3g} kg",
        ])  # fmt: skip

    @property
    def profile(self) -> LoadedProfile:
        """The profile the voltages were computed on."""
        return self.path.profile

    @property
    def voltage(self) -> Array:
        """(N, 2) stored voltages of [rotation motor, arm motor], V."""
        return self.stored.u_stored

    @property
    def parameters(self) -> dict[str, float]:
        """The control parameters the table holds, by name (`PARAMETER_NAMES`)."""
        return dict(zip(PARAMETER_NAMES, map(float, self.stored.parameters), strict=True))

    def schedule(self) -> Schedule:
        """The controller's replay table (one object per voltages: what the replay caches
        its regressors and adaptation law by)."""
        return self._schedule

    @cached_property
    def _schedule(self) -> Schedule:
        s = self.stored
        return Schedule(s.t, s.q_d, s.dq_d, s.ddq_d, s.u_stored, s.parameters, self.model_error)

    def feedforward_record(self) -> dict[str, str]:
        """The ``feedforward`` metadata record: what the control model assumed."""
        return {"model_error": self.model_error.text(), "model_load": repr(self.model_load)}

    def compose(self, out: McapOutput, command: str | None, options: Mapping[str, str] | None
                ) -> None:  # fmt: skip
        """The voltages file's content into `out`."""
        _compose_path(out, self.path, "voltages", command or self.command,
                      self.options if options is None else options, None,
                      self.model_load)  # fmt: skip
        out.add_metadata("feedforward", self.feedforward_record())
        if self.generation:
            out.add_metadata("lineage", {"generation": str(self.generation)})
        limit = Motors.of(self.profile.profile).voltage_limit
        write_stored_control(out, self.stored, limit)


@dataclass(frozen=True, eq=False, repr=False)
class Run(McapResult):
    """A replay: the voltages it started from, what it ran with, and what happened.

    source: the voltages replayed; settings: load (kg), plant, adaptive, … (`ReplaySettings`);
    generation: its place in a lineage of replays (1: replayed from the computed torque);
    result: the closed loop's record (`rtcli.core.control.closed_loop.RunResult`: per sample
    k < `samples` the true and measured states, e, ė (K, 3) of [φm, φ, x], the voltages
    (K, 2); the parameter history; the table the next replay starts from). The
    statistics follow `rtcli report`: `rms`, `max_abs` and `per_wave` per axis of `AXES`
    (rad, m, rad). `to_mcap` writes the run file; `next` is the table to continue from.
    """

    source: Voltages
    settings: ReplaySettings
    generation: int
    result: RunResult
    command: str = "rtcli.replay"
    options: Mapping[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    """What went wrong short of a divergence: an adaptive run whose error grows wave over
    wave, a series of replays whose error drifts above its best (`rtcli.api.replaying`)."""
    controller: Controller = RTCLI
    """The controller it ran under (`rtcli.api.controllers`): rtcli's board, or a
    joint_trajectory_controller whose run's table was learnt off-line."""

    def headline(self) -> str:
        d = self.divergence
        outcome = (
            f"diverged at {d.time:.3f} s on the {d.axis.replace('_', ' ')}"
            if d is not None
            else "RMS " + figures(self.rms)
        )
        return f"{self.label}: {self.samples} samples, {outcome}"

    @property
    def label(self) -> str:
        """What the run is, as comparisons and figures name it: 'adaptive, 50 kg,
        simulation, replay 5' (the settings that differ from the defaults)."""
        from rtcli.io.run_summary import label_of

        s = self.settings
        settings: dict[str, Any] = {
            "adaptive": s.adaptive, "load": s.load, "plant": s.plant,
            "model_error": self.source.model_error, "model_load": self.source.model_load,
            "feedforward": s.feedforward, "update_every": s.update_every,
            "adaptation_scale": s.adaptation_scale, "generation": self.generation,
            "diverged": self.diverged,
        }  # fmt: skip
        return label_of(settings)

    def summary(self) -> str:
        lines = [repr(self)]
        for axis, st in self.statistics.items():
            unit = "m" if axis == "arm" else "rad"
            waves = ", ".join(figure(w) for w in st.span_rms)
            lines.append(f"{axis}: RMS {figure(st.rms, unit)}, max |e| "
                         f"{figure(st.max_abs, unit)}; per wave {waves}")  # fmt: skip
        if self.settings.adaptive:
            lines.append(f"payload identified: {self.payload:.3g} kg")
        if self.divergence is not None:
            lines.append(f"diverged: {self.divergence.reason}")
        return "\n".join(lines)

    @property
    def t(self) -> Array:
        """Sample times (K,), s (K < N if the run diverged)."""
        return self.result.t

    @property
    def e(self) -> Array:
        """Tracking errors e = q_d − q (K, 3) of [rotation motor rad, turntable rad, arm m]."""
        return self.result.e

    @property
    def samples(self) -> int:
        """Samples run."""
        return self.result.samples

    @property
    def divergence(self) -> Divergence | None:
        """Where and why the run stopped, None if it did not."""
        return self.result.divergence

    @property
    def diverged(self) -> bool:
        """Whether the run left its physical bounds (it then stopped early)."""
        return self.result.divergence is not None

    @cached_property
    def statistics(self) -> dict[str, AxisErrorStatistics]:
        """`rtcli report`'s error statistics per axis (over the path's waves, or else its
        segments)."""
        trajectory = self.source.path.trajectory
        spans = trajectory.waves if trajectory.waves.shape[0] else trajectory.segments
        per_axis = error_statistics(self.result.t, self.result.e, spans)
        return {axis: per_axis[_COLUMN[axis]] for axis in AXES}

    @property
    def rms(self) -> dict[str, float]:
        """RMS tracking error per axis (rad, m, rad), as `rtcli report --json` gives it."""
        return {axis: s.rms for axis, s in self.statistics.items()}

    @property
    def max_abs(self) -> dict[str, float]:
        """Largest |e| per axis."""
        return {axis: s.max_abs for axis, s in self.statistics.items()}

    @property
    def per_wave(self) -> dict[str, tuple[float, ...]]:
        """RMS error of each wave per axis (NaN for a wave the run did not reach)."""
        return {axis: s.span_rms for axis, s in self.statistics.items()}

    @property
    def parameters(self) -> dict[str, float]:
        """The control parameters the run ended with, by name (`PARAMETER_NAMES`)."""
        values = self.result.final_parameters
        return dict(zip(PARAMETER_NAMES, map(float, values), strict=True))

    @property
    def payload(self) -> float:
        """The adaptation's payload parameter the run ended with, kg (the model's unless
        the structure is payload): a parameter of the law, which a model error moves; the
        payload measured from the run is `identified_payload`."""
        return float(self.result.final_parameters[PAYLOAD])

    @property
    def identified_payload(self) -> PayloadIdentification:
        """The payload identified from the run's arm motor with its uncertainty, whatever
        the control model (`rtcli.core.control.identification`)."""
        from rtcli.io.run_summary import arm_constants, delay_lag

        profile = self.source.profile.profile
        path = self.source.path.trajectory
        return identify_payload_of_run(
            path.t, path.q, path.dq, path.ddq, self.result.t, self.result.u_applied[:, 1],
            delay_lag(profile), arm_constants(profile),
        )  # fmt: skip

    @property
    def next(self) -> Voltages:
        """The voltages the next replay starts from: this run's table and parameters."""
        schedule = self.result.next_schedule
        stored = StoredControl(
            schedule.t, schedule.q_d, schedule.dq_d, schedule.ddq_d, schedule.u_stored,
            schedule.parameters,
        )  # fmt: skip
        source = self.source
        return Voltages(
            source.path, stored, source.model_error, source.model_load, self.generation,
            self.command, self.options,
        )  # fmt: skip

    def run_record(self) -> dict[str, str]:
        """The ``run`` metadata record."""
        adaptation = self.source.profile.profile.controller.adaptation
        settings, d = self.settings, self.result.divergence
        return {
            "load": repr(settings.load),
            "plant": settings.plant,
            "feedforward": str(settings.feedforward).lower(),
            "adaptive": str(settings.adaptive).lower(),
            "structure": settings.structure or adaptation.structure,
            "update_every": str(settings.update_every or adaptation.update_every),
            "adaptation_scale": repr(settings.adaptation_scale or adaptation.scale),
            "seed": str(settings.seed),
            "generation": str(self.generation),
            "samples": str(self.samples),
            "diverged": "true" if d is not None else "false",
            "diverged_time": "" if d is None else repr(d.time),
            "diverged_axis": "" if d is None else d.axis,
            "diverged_reason": "" if d is None else d.reason,
            **self.controller.record(self.source.profile.profile),
        }

    def compose(self, out: McapOutput, command: str | None, options: Mapping[str, str] | None
                ) -> None:  # fmt: skip
        """The run file's content into `out`: everything a voltages file holds (the table
        the next replay starts from, the parameter history) and the run's signals."""
        source, result = self.source, self.result
        _compose_path(out, source.path, "run", command or self.command,
                      self.options if options is None else options, self.settings.seed,
                      self.settings.load)  # fmt: skip
        out.add_metadata("feedforward", source.feedforward_record())
        out.add_metadata("run", self.run_record())
        limit = Motors.of(source.profile.profile).voltage_limit
        write_stored_control(
            out, self.next.stored, limit, result.update_times, result.parameter_history
        )
        k = result.samples
        write_run(
            out,
            RunRecord(
                t=result.t,
                q_desired=source.stored.q_d[:k] if result.q_desired is None else result.q_desired,
                q_measured=result.q_measured,
                dq_measured=result.dq_measured,
                e=result.e,
                de=result.de,
                u_feedforward=result.u_feedforward,
                u_feedback=result.u_feedback,
                u_command=result.u_command,
                u_applied=result.u_applied,
                e_true=result.e_true,
                de_true=result.de_true,
            ),
        )

    def report(self) -> Report:
        """`rtcli report` of this run (read back from its file's bytes, as the CLI would)."""
        from rtcli.api.reports import report

        return report(self)

    def plot(self, what: str = "errors") -> Figure:
        """A matplotlib figure of the run: errors (the paper's Figs. 7-11), path, voltages
        or parameters."""
        from rtcli.api.figures import figure_of

        return figure_of([self], what)


def _compose_path(out: McapOutput, path: NominalPath, kind: str, command: str,
                  options: Mapping[str, str], seed: int | None, load: float) -> None:  # fmt: skip
    """What every voltages and run file begins with: provenance (its robot with `load` kg:
    the model's of voltages, the run's), the spec, the path."""
    write_provenance(out, Provenance(kind, command, options, seed, path.profile, load))
    if path.spec_text is not None:
        out.add_attachment(SPEC_ATTACHMENT, "application/yaml", path.spec_text.encode())
    write_trajectory(out, path.trajectory)


Result = NominalPath | TeachSession | Voltages | Run
"""Anything `rtcli.write` writes."""
