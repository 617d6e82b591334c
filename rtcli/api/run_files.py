"""A run file read back as the `Run` that wrote it (`rtcli.read("run.mcap")`).

A run file holds what the run measured and did (the encoders' positions, the errors, the
voltages, the parameter history) and the table the next replay starts from; it does not
hold the simulation's true state (only its true error, /tracking_error/true), nor the
table the run started from, nor the loop's stop code. So a `Run` read from a file has
`result.q_true` all NaN (and e_true NaN where the file holds no true error), its
`result.stop` says only how many samples ran, and its `source` is the path and the control
model it ran on with the table it ended with (generation one before its own); `next`,
the statistics, `report`, `plot` and `to_mcap` are those of the run.
"""

from __future__ import annotations

import numpy as np

from rtcli.api.results import Run, Voltages
from rtcli.core.control.parameters import PARAMETER_NAMES
from rtcli.core.control.replay import ReplaySettings
from rtcli.core.control.run_result import Divergence, RunResult, Stop
from rtcli.io.mcap import McapContents
from rtcli.io.robot_files import (
    PARAMETERS,
    metadata_flag,
    metadata_number,
    read_provenance,
    read_run,
    read_run_state,
)
from rtcli.io.ros2_types import CONTROL_PARAMETERS

__all__ = ["run_of_file"]


def run_of_file(contents: McapContents, voltages: Voltages) -> Run:
    """The `Run` of a run file whose stored voltages (those it ended with) are `voltages`."""
    record = read_run(contents)
    state = read_run_state(contents)
    final = voltages.schedule()
    times, history = _history(contents, final.parameters)
    divergence = None
    if state.diverged:
        assert state.diverged_time is not None and state.diverged_axis is not None
        divergence = Divergence(state.diverged_time, state.diverged_axis,
                                state.diverged_reason or "")  # fmt: skip
    result = RunResult(
        t=record.t,
        q_true=np.full(record.q_measured.shape, np.nan),
        q_measured=record.q_measured,
        dq_measured=record.dq_measured,
        e=record.e,
        de=record.de,
        e_true=record.e_true if record.e_true is not None else np.full(record.e.shape, np.nan),
        de_true=record.de_true if record.de_true is not None else np.full(record.e.shape, np.nan),
        u_feedforward=record.u_feedforward,
        u_feedback=record.u_feedback,
        u_command=record.u_command,
        u_applied=record.u_applied,
        saturated=record.u_applied != record.u_command,
        update_times=times,
        parameter_history=history,
        final_parameters=final.parameters,
        schedule=final,
        regressors=None,
        stop=Stop(int(record.t.shape[0])),
        divergence=divergence,
    )
    generation = max(state.generation, 1)
    source = Voltages(
        voltages.path, voltages.stored, voltages.model_error, voltages.model_load,
        generation - 1, voltages.command, voltages.options,
    )  # fmt: skip
    info = read_provenance(contents)
    return Run(source, _settings(contents), generation, result, info.command,
               dict(info.options))  # fmt: skip


def _history(contents: McapContents, final: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(U,) s and (U, P): the parameter sets of /control/parameters and when each took
    effect (the final set alone where the file has none)."""
    if contents.has_topic(PARAMETERS):
        series = contents.flat(PARAMETERS, CONTROL_PARAMETERS)
        if series.t_ns.shape[0]:
            values = np.column_stack([series.values[n] for n in PARAMETER_NAMES])
            return np.asarray(series.t, dtype=np.float64), values.astype(np.float64)
    return np.zeros(1), final[None, :].copy()


def _settings(contents: McapContents) -> ReplaySettings:
    """What the run's ``run`` record says it ran with."""
    meta, path = contents.metadata, contents.path
    record = meta.get("run", {})

    def number(key: str, kind: type[float] | type[int]) -> float | int | None:
        return metadata_number(meta, path, "run", key, kind)

    load, every = number("load", float), number("update_every", int)
    scale, seed = number("adaptation_scale", float), number("seed", int)
    return ReplaySettings(
        load=float(load or 0.0),
        plant=record.get("plant") or "simulation",
        feedforward=metadata_flag(meta, path, "run", "feedforward") is not False,
        adaptive=metadata_flag(meta, path, "run", "adaptive") is True,
        structure=record.get("structure") or None,
        update_every=None if every is None else int(every),
        adaptation_scale=None if scale is None else float(scale),
        seed=int(seed or 0),
    )
