"""Rich tables of `rtcli report` and `rtcli compare runs`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from rtcli.api.reports import UNITS as AXIS_UNITS
from rtcli.api.reports import times
from rtcli.api.results import PARAMETER_NAMES, PARAMETER_UNITS
from rtcli.cli.render import console

if TYPE_CHECKING:
    from rtcli.api.sweep_reports import SweepComparison, SweepReport
    from rtcli.io.run_summary import FileSummary, Setting

MAX_WAVE_COLUMNS = 6
"""More waves than this: the table shows only the last wave's RMS (the JSON holds all)."""


def report_console() -> Console:
    """The stdout console; 160 columns when piped, so that tables are not squeezed."""
    out = console()
    if not out.is_terminal:
        out = Console(highlight=False, width=160)
    return out


def fmt(value: float | None, digits: int = 3) -> str:
    """A figure for a table: `digits` significant digits, '-' when undefined."""
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.{digits}g}"


def setting_text(value: Setting) -> str:
    """A setting as the user typed it: true/false, numbers with %g, '-' for none."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _title(s: FileSummary) -> str:
    parts = [f"[bold]{escape(str(s.file))}[/bold]", escape(s.kind)]
    if s.kind == "run":
        parts.append(escape(s.label))
    if s.description:
        parts.append(escape(s.description))
    return " · ".join(parts)


def error_table(s: FileSummary) -> Table | None:
    """Per-axis tracking-error statistics of a run."""
    if s.errors is None:
        return None
    waves = s.spans.shape[0]
    per_wave = 0 < waves <= MAX_WAVE_COLUMNS
    noun = "wave" if s.spans_kind == "waves" else "segment"
    table = Table(
        title=f"Tracking error e = q_d − q as the encoders show it ({s.samples} samples, "
        f"{s.duration:g} s)"
        + ("; the true error's RMS and the encoders' floor beside" if s.true_errors else "")
    )
    columns = ["axis", "RMS", "max |e|", "at (s)", "mean", "p95 |e|"]
    if s.true_errors is not None:
        columns += ["true RMS"]
    if s.floor is not None:
        columns += ["floor"]
    for column in columns:
        table.add_column(column, justify="left" if column == "axis" else "right")
    if per_wave:
        for w in range(waves):
            table.add_column(f"{noun} {w + 1} RMS", justify="right")
    elif waves:
        table.add_column(f"last {noun} RMS", justify="right")
    for axis, st in s.errors.items():
        row = [
            f"{axis} ({AXIS_UNITS[axis]})",
            fmt(st.rms),
            fmt(st.max_abs),
            fmt(st.max_abs_time, 4),
            fmt(st.mean),
            fmt(st.p95),
        ]
        if s.true_errors is not None:
            row.append(fmt(s.true_errors[axis].rms))
        if s.floor is not None:
            row.append(fmt(s.floor[axis]))
        if per_wave:
            row += [fmt(v) for v in st.span_rms]
        elif waves:
            row.append(fmt(st.last_span_rms))
        table.add_row(*row)
    return table


def effort_table(s: FileSummary) -> Table | None:
    """Applied voltage per motor: RMS, peak, limit, share of samples saturated."""
    if s.effort is None:
        return None
    limit = s.voltage_limit or {}
    table = Table(title="Control effort (applied voltage)")
    for column in ("motor", "RMS (V)", "peak (V)", "limit (V)", "saturated"):
        table.add_column(column, justify="left" if column == "motor" else "right")
    for motor, e in s.effort.items():
        share = "-" if math.isnan(e.saturated_share) else f"{e.saturated_share * 100:.1f} %"
        table.add_row(motor, fmt(e.rms), fmt(e.peak), fmt(limit.get(motor)), share)
    return table


def stored_table(s: FileSummary) -> Table | None:
    """Peak stored voltage per motor (what the next replay starts from)."""
    if s.stored_peak is None:
        return None
    limit = s.voltage_limit or {}
    table = Table(title="Stored voltage table")
    for column in ("motor", "peak (V)", "limit (V)"):
        table.add_column(column, justify="left" if column == "motor" else "right")
    for motor, peak in s.stored_peak.items():
        table.add_row(motor, fmt(peak), fmt(limit.get(motor)))
    return table


def path_table(
    stats: Mapping[str, Any] | None, title: str, units: Mapping[str, str]
) -> Table | None:
    """Per-joint stroke, range, peak speed and acceleration."""
    if stats is None:
        return None
    table = Table(title=title)
    for column in ("axis", "min", "max", "stroke", "peak speed (/s)", "peak accel. (/s²)"):
        table.add_column(column, justify="left" if column == "axis" else "right")
    for name, p in stats.items():
        unit = units.get(name, "")
        table.add_row(
            escape(f"{name} ({unit})" if unit else name),
            fmt(p.minimum),
            fmt(p.maximum),
            fmt(p.stroke),
            fmt(p.peak_speed),
            fmt(p.peak_acceleration),
        )
    return table


def parameter_table(s: FileSummary) -> Table | None:
    """Initial and final control parameters of an adaptive run, their units and change."""
    if s.parameters is None or not s.adaptive:
        return None
    p = s.parameters
    structure = s.settings.get("structure")
    how = f"structure {structure}, " if isinstance(structure, str) else ""
    table = Table(title=f"Adapted control parameters ({how}{p.updates} updates)")
    for column in ("parameter", "unit", "initial", "final", "change", "change (%)"):
        table.add_column(column, justify="left" if column in ("parameter", "unit") else "right")
    for i, name in enumerate(PARAMETER_NAMES):
        relative = p.relative[i]
        table.add_row(
            name,
            PARAMETER_UNITS[name],
            fmt(p.initial[i], 4),
            fmt(p.final[i], 4),
            fmt(p.change[i]),
            "-" if math.isnan(relative) else f"{relative * 100:+.1f}",
        )
    return table


def settings_table(s: FileSummary) -> Table:
    """The settings the file was made with."""
    table = Table(title="Settings", show_header=False)
    table.add_column("setting")
    table.add_column("value")
    for key, value in s.settings.items():
        if key.startswith("diverged_") and value is None:
            continue
        text = setting_text(value)
        if key == "profile_digest" and isinstance(value, str):
            text = value[:19] + "…"
        table.add_row(key, escape(text))
    return table


def print_report(s: FileSummary, out: Console) -> None:
    """`rtcli report` on a terminal: every table the file has something for."""
    out.print(_title(s))
    if s.diverged:
        reason = s.settings.get("diverged_reason")
        when, axis = s.settings.get("diverged_time"), s.settings.get("diverged_axis")
        at = f" at t = {when:.3f} s" if isinstance(when, float) else ""
        on = f" on the {escape(str(axis).replace('_', ' '))}" if axis else ""
        why = f": {escape(str(reason))}" if reason else ""
        out.print(
            f"[bold red]diverged{at}{on}{why}[/bold red]; statistics cover the samples before"
        )
    tables = [
        error_table(s),
        effort_table(s),
        stored_table(s),
        parameter_table(s),
        path_table(s.path, "Desired path", AXIS_UNITS),
        path_table(s.measured, "Measured (/measured/joint_states)", AXIS_UNITS),
    ]
    for table in tables:
        if table is not None:
            out.print(table)
    if s.force_peak is not None:
        torque = (
            "a 3-D sensor: no moments measured"
            if s.torque_peak is None
            else f"peak |τ| {fmt(s.torque_peak)} N m"
        )
        out.print(f"force sensor: peak |F| {fmt(s.force_peak)} N, {torque}")
    if s.parameters is not None and s.kind == "run" and not s.adaptive:
        out.print("control parameters: fixed (not adapted)")
    line = payload_line(s)
    if line:
        out.print(escape(line))
    out.print(settings_table(s))


def payload_line(s: FileSummary) -> str | None:
    """'payload: 50.2 ± 1.1 kg, identified from the arm motor's voltage; …' with what the
    adaptation's parameter says beside it, or why the payload is not identified."""
    if s.payload is None:
        return None
    p, agreement = s.payload, s.payload_agreement()
    if not p.identified:
        line = f"payload: not identified on this path ({p.reason})"
        if agreement is not None:
            line += f"; the adaptation's parameter is {agreement[0]:.1f} kg, no measurement"
        return line
    line = (
        f"payload: {p.payload:.1f} ± {p.uncertainty:.1f} kg, identified from the arm motor's "
        "voltage"
    )
    if agreement is None:
        return line
    adapted, agrees = agreement
    line += f"; the adaptation's parameter, {adapted:.1f} kg, "
    if agrees:
        return line + "agrees"
    return line + (
        "does not: it is still settling (replay again), or the control model is off in what "
        "the adaptation takes for payload (the gear train's stiffness, most likely); either "
        "way the parameter is no measurement"
    )


def _comparison_tables(
    summaries: Sequence[FileSummary],
    ratios: Sequence[Mapping[str, Mapping[str, float]]],
    differing: Mapping[str, Sequence[Setting]],
    names: Sequence[str],
) -> list[Table]:
    """The tracking-error, effort and differing-settings tables, one column per run."""

    def table(title: str, first: str) -> Table:
        t = Table(title=title, box=box.SIMPLE_HEAD, pad_edge=False)
        t.add_column(first, no_wrap=True)
        return t

    errors = table("Tracking error (turntable and rotation_motor in rad, arm in m)", "axis")
    errors.add_column("figure", no_wrap=True)
    metrics = (("rms", "RMS"), ("max_abs", "max |e|"), ("p95", "p95 |e|"), ("last", "last wave"))
    effort = table("Control effort: RMS applied voltage (V), saturated share", "motor")
    diff = table("Settings that differ", "setting")
    for name in names:
        errors.add_column(escape(name), justify="right", no_wrap=True)
        effort.add_column(escape(name), justify="right", no_wrap=True)
        diff.add_column(escape(name), no_wrap=True)
    for axis in AXIS_UNITS:
        for key, label in metrics:
            cells = []
            for i, (s, r) in enumerate(zip(summaries, ratios, strict=True)):
                st = s.errors[axis] if s.errors is not None else None
                value = None
                if st is not None:
                    value = st.last_span_rms if key == "last" else getattr(st, key)
                cells.append(fmt(value) + (f" ×{times(r[axis][key])}" if i else ""))
            errors.add_row(axis if key == "rms" else "", label, *cells)
        errors.add_section()
    for motor in ("rotation_motor", "arm_motor"):
        cells = []
        for s in summaries:
            e = s.effort[motor] if s.effort is not None else None
            cells.append("-" if e is None else f"{fmt(e.rms)} ({e.saturated_share * 100:.1f} %)")
        effort.add_row(motor, *cells)
    for key, values in differing.items():
        diff.add_row(key, *(escape(setting_text(v)) for v in values))
    return [errors, effort, diff] if differing else [errors, effort]


def print_comparison(
    summaries: Sequence[FileSummary],
    ratios: Sequence[Mapping[str, Mapping[str, float]]],
    differing: Mapping[str, Sequence[Setting]],
    sentences: Sequence[str],
    out: Console,
) -> None:
    """`rtcli compare runs` on a terminal: statistics side by side with ratios to the base.

    The runs are listed first with their labels; the tables' columns go by file name when
    the widest table fits the terminal, by number (base, #1, #2, …) otherwise, so that no
    name is ever cut.
    """
    files = [s.file.name for s in summaries]
    tables = _comparison_tables(summaries, ratios, differing, files)
    unbounded = out.options.update(max_width=10_000)
    fits = max(out.measure(t, options=unbounded).maximum for t in tables) <= out.width
    if not fits:
        numbers = ["base", *(f"#{i}" for i in range(1, len(files)))]
        tables = _comparison_tables(summaries, ratios, differing, numbers)
    width = max(len(n) for n in files)
    out.print("Runs (each figure with its ratio to the base: below 1 is better):")
    for i, (s, name) in enumerate(zip(summaries, files, strict=True)):
        role = "base" if i == 0 else ("    " if fits else f"#{i:<3}")
        out.print(f"  {role}  {escape(name):<{width}}  {escape(s.label)}")
    for t in tables:
        out.print(t)
    if not differing:
        out.print("All settings are the same.")
    for sentence in sentences:
        out.print(escape(sentence))


MAX_SWEEP_ROWS = 20
"""Rows of a sweep's table a terminal report shows (the worst first); --json has all."""


def _run_settings(row: dict[str, Any], varied: Mapping[str, Any]) -> str:
    """The settings of a run that vary in its sweep, as 'load 50 kg, adaptive'."""
    parts = []
    for name in varied:
        value = row[name]
        if name == "model_error":
            parts.append(f"model error {float(value) * 100:+g} %")
        elif name in ("load", "model_load"):
            parts.append(f"{name.replace('_', ' ')} {float(value):g} kg")
        elif name == "adaptive":
            parts.append("adaptive" if value else "fixed gains")
        elif name == "feedforward":
            parts.append("feedforward" if value else "PD alone")
        else:
            parts.append(f"{name.replace('_', ' ')} {setting_text(value)}")
    return ", ".join(parts) or "-"


def print_sweep_report(report: SweepReport, out: Console) -> None:
    """`rtcli report` of a sweep: outcomes, the settings that vary, the worst, median and
    best RMS per axis with their runs, then the worst runs of the table."""
    from rtcli.api.results import AXES

    sweep = report.sweep
    document = report.document
    counts = document["outcomes"]
    varied = document["varied"]
    head = f"[bold]{escape(report.file)}[/bold] · sweep · {document['runs']} runs"
    if sweep.description:
        head += f" · {escape(sweep.description)}"
    out.print(head)
    outcome = ", ".join(f"{v} {k}" for k, v in counts.items())
    out.print(f"outcomes: {outcome}")
    if varied:
        out.print("varied: " + "; ".join(
            f"{k} {', '.join(setting_text(v) for v in values[:8])}"
            + (f", … ({len(values)} values)" if len(values) > 8 else "")
            for k, values in varied.items()))  # fmt: skip
    table = Table(title="RMS tracking error over the runs that replayed", box=box.SIMPLE_HEAD)
    for column in ("axis", "worst", "run", "median", "best", "run"):
        table.add_column(column, justify="left" if column == "axis" else "right")
    for axis in AXES:
        entry = document["axes"][axis]
        worst, best = entry["worst"], entry["best"]
        unit = AXIS_UNITS[axis]
        table.add_row(
            axis,
            "-" if worst is None else f"{fmt(worst[f'rms_{axis}'])} {unit}",
            "-" if worst is None else str(worst["index"]),
            f"{fmt(entry['median_rms'])} {unit}",
            "-" if best is None else f"{fmt(best[f'rms_{axis}'])} {unit}",
            "-" if best is None else str(best["index"]),
        )
    out.print(table)
    for axis in ("turntable", "arm"):
        worst = document["axes"][axis]["worst"]
        if worst is not None:
            out.print(
                f"worst {axis}: run {worst['index']} ({escape(_run_settings(worst, varied))})"
            )
    rows = sorted(document["rows"], key=lambda r: (r["outcome"] == "ok",
                  -(r["rms_turntable"] or 0.0)))  # fmt: skip
    shown = Table(
        title=f"Runs, the worst first ({min(len(rows), MAX_SWEEP_ROWS)} of {len(rows)}; "
        "--json has every row)",
        box=box.SIMPLE_HEAD,
    )
    for column in ("run", "settings", "outcome", "turntable RMS", "arm RMS", "payload"):
        shown.add_column(column, justify="left" if column in ("settings", "outcome") else "right")
    for row in rows[:MAX_SWEEP_ROWS]:
        outcome = row["outcome"] + (f": {row['reason']}" if row["reason"] else "")
        shown.add_row(
            str(row["index"]), escape(_run_settings(row, varied)), escape(outcome),
            f"{fmt(row['rms_turntable'])} rad", f"{fmt(row['rms_arm'])} m",
            f"{fmt(row['payload'])} kg",
        )  # fmt: skip
    out.print(shown)


def print_sweep_comparison(result: SweepComparison, out: Console) -> None:
    """`rtcli compare sweeps` on a terminal: per axis the worst, median and best RMS of
    each sweep, its worst as a ratio to the base's, then the sentences."""
    from rtcli.api.results import AXES

    table = Table(title=f"Sweeps against {escape(result.names[0])}", box=box.SIMPLE_HEAD)
    for column in ("sweep", "axis", "worst RMS", "× base", "median", "best", "broken"):
        table.add_column(column, justify="left" if column in ("sweep", "axis") else "right")
    base = result.figures[0]
    for name, figures in zip(result.names, result.figures, strict=True):
        for axis in AXES:
            f = figures[axis]
            ratio = f.worst / base[axis].worst if base[axis].worst > 0 else math.nan
            unit = AXIS_UNITS[axis]
            table.add_row(
                escape(name), axis, f"{fmt(f.worst)} {unit}", times(ratio),
                f"{fmt(f.median)} {unit}", f"{fmt(f.best)} {unit}", str(f.broken),
            )  # fmt: skip
    out.print(table)
    for line in result.sentences:
        out.print(escape(line))
