"""`rtcli compare runs BASE.mcap OTHER.mcap...`: run statistics side by side, each as a
ratio to the base run, the settings that differ, and the CI gate `--fail-if-worse PCT`.

Ratios are other / base (below 1: the other run is better). Runs of different paths
(/trajectory differs) or profiles (digest differs) are compared with a warning on stderr.
Exit codes: 0; 4 when `--fail-if-worse` finds an RMS more than PCT % above the base's (or a
diverged run); 1 a bad file, a file that is not a run, a negative PCT; 2 an unknown `--axis`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from rtcli.cli.command_line import RtcliCommand, RtcliGroup, number
from rtcli.cli.errors import user_errors
from rtcli.core.errors import InvalidInputError, ThresholdError, UsageError

if TYPE_CHECKING:
    from rtcli.io.run_summary import FileSummary, Setting

app = typer.Typer(cls=RtcliGroup, help="Compare runs against a base run.", no_args_is_help=True)

AXES = ("turntable", "arm", "rotation_motor")
UNITS = {"turntable": "rad", "arm": "m", "rotation_motor": "rad"}
METRICS = ("rms", "max_abs", "p95", "last")
"""Figures compared: RMS, max |e|, 95th percentile of |e|, RMS of the last wave."""
SAME = 0.01
"""Ratios within 1 ± SAME read 'about the same'."""
IGNORED_SETTINGS = ("profile_digest",)
"""Settings not listed as differing (the profile's name says it; a digest gets a warning)."""


def _figure(s: FileSummary, axis: str, metric: str) -> float:
    if s.errors is None:
        return math.nan
    st = s.errors[axis]
    return st.last_span_rms if metric == "last" else float(getattr(st, metric))


def ratios_to_base(summaries: Sequence[FileSummary]) -> list[dict[str, dict[str, float]]]:
    """Per run, per axis, per metric: figure / the base's figure."""
    from rtcli.core.statistics import ratio

    base = summaries[0]
    return [
        {
            axis: {m: ratio(_figure(s, axis, m), _figure(base, axis, m)) for m in METRICS}
            for axis in AXES
        }
        for s in summaries
    ]


def differing_settings(summaries: Sequence[FileSummary]) -> dict[str, list[Setting]]:
    """The settings whose values are not the same in every run, in first-seen order."""
    keys: list[str] = []
    for s in summaries:
        keys += [k for k in s.settings if k not in keys and k not in IGNORED_SETTINGS]
    out: dict[str, list[Setting]] = {}
    for key in keys:
        values = [s.settings.get(key) for s in summaries]
        if any(v != values[0] for v in values[1:]):
            out[key] = values
    return out


def _axis_words(axis: str) -> str:
    return "the " + axis.replace("_", " ")


def sentence(s: FileSummary, base: FileSummary, axis: str, r: float) -> str:
    """'run.mcap (adaptive, 50 kg, simulation) is 6.3× better on the arm than base.mcap
    (RMS 6.57e-06 m vs 4.12e-05 m)'."""
    who = f"{s.file.name} ({s.label})"
    figures = (
        f"(RMS {_figure(s, axis, 'rms'):.2e} {UNITS[axis]} vs "
        f"{_figure(base, axis, 'rms'):.2e} {UNITS[axis]})"
    )
    where = f"on {_axis_words(axis)} than {base.file.name}"
    if math.isnan(r):
        return f"{who} cannot be compared {where}: no figure"
    if math.isinf(r):
        return f"{who} is worse {where}, whose error is zero {figures}"
    if abs(r - 1.0) <= SAME:
        return f"{who} is about the same on {_axis_words(axis)} as {base.file.name} {figures}"
    from rtcli.cli.report_render import times

    if r < 1.0:
        factor = 1.0 / r if r > 0.0 else math.inf
        amount = f"{(1.0 - r) * 100:.0f} %" if factor < 1.1 else f"{times(factor, 2)}×"
        return f"{who} is {amount} better {where} {figures}"
    amount = f"{(r - 1.0) * 100:.0f} %" if r < 1.1 else f"{times(r, 2)}×"
    return f"{who} is {amount} worse {where} {figures}"


def warnings_for(summaries: Sequence[FileSummary], same_paths: Sequence[bool]) -> list[str]:
    """Warnings for runs of another path or profile than the base's."""
    base = summaries[0]
    out = []
    for s, same in zip(summaries[1:], same_paths[1:], strict=True):
        if not same:
            out.append(
                f"{s.file} follows another path than the base {base.file} "
                "(its /trajectory differs); the figures are compared anyway"
            )
        if s.settings.get("profile_digest") != base.settings.get("profile_digest"):
            out.append(
                f"{s.file} was run with another profile ('{s.settings.get('profile')}', "
                f"{str(s.settings.get('profile_digest'))[:19]}…) than the base "
                f"('{base.settings.get('profile')}', "
                f"{str(base.settings.get('profile_digest'))[:19]}…); compared anyway"
            )
    return out


def worse_checks(
    summaries: Sequence[FileSummary], percent: float, axes: Sequence[str]
) -> list[tuple[bool, str]]:
    """`--fail-if-worse`: (failed, message) for every run after the base and every axis."""
    from rtcli.core.statistics import percent_worse

    base = summaries[0]
    out = []
    if base.diverged:
        out.append((True, f"{base.file}: the base run diverged; it is no base to gate on"))
    for s in summaries[1:]:
        if s.diverged:
            out.append((True, f"{s.file}: the run diverged; it fails --fail-if-worse"))
            continue
        for axis in axes:
            value, ref = _figure(s, axis, "rms"), _figure(base, axis, "rms")
            worse = percent_worse(value, ref)
            unit = UNITS[axis]
            failed = not worse <= percent  # NaN fails
            change = "n/a" if math.isnan(worse) else f"{worse:+.1f} %"
            message = (
                f"{s.file}: {axis} RMS {value:.3g} {unit} vs base {ref:.3g} {unit} "
                f"({change}) {'exceeds' if failed else 'within'} --fail-if-worse {percent:g} %"
            )
            out.append((failed, message))
    return out


def comparison_document(
    summaries: Sequence[FileSummary],
    ratios: Sequence[Mapping[str, Mapping[str, float]]],
    differing: Mapping[str, Sequence[Setting]],
    sentences: Sequence[str],
    warnings: Sequence[str],
    checks: Sequence[tuple[bool, str]],
    percent: float | None,
) -> dict[str, Any]:
    """The JSON document of `compare runs --json` (schema rtcli.compare/1)."""
    from rtcli.io.run_summary import number, summary_document

    runs = []
    for s, r in zip(summaries, ratios, strict=True):
        doc = summary_document(s)
        runs.append(
            {
                "file": doc["file"],
                "label": doc["label"],
                "settings": doc["settings"],
                "axes": doc["axes"],
                "effort": doc["effort"],
                "parameters": doc["parameters"],
                "ratio_to_base": {
                    axis: {
                        ("last_wave_rms" if m == "last" else m): number(v) for m, v in per.items()
                    }
                    for axis, per in r.items()
                },
            }
        )
    return {
        "schema": "rtcli.compare/1",
        "base": str(summaries[0].file),
        "runs": runs,
        "differing_settings": {k: list(v) for k, v in differing.items()},
        "sentences": list(sentences),
        "warnings": list(warnings),
        "fail_if_worse": percent,
        "checks": [{"passed": not failed, "message": m} for failed, m in checks],
    }


@app.command("runs", cls=RtcliCommand)
def runs(
    base: Annotated[
        Path,
        typer.Argument(metavar="BASE.mcap", help="The run to compare against.", show_default=False),
    ],
    others: Annotated[
        list[Path],
        typer.Argument(
            metavar="OTHER.mcap...", help="The runs to compare with BASE.", show_default=False
        ),
    ],
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON document (schema rtcli.compare/1).")
    ] = False,
    fail_if_worse: Annotated[
        float | None,
        typer.Option(
            "--fail-if-worse",
            metavar="PCT",
            parser=number,
            help="Exit 4 if any run's RMS error on an axis is more than PCT % above BASE's "
            "(PCT >= 0).",
            show_default=False,
        ),
    ] = None,
    axis: Annotated[
        list[str] | None,
        typer.Option(
            "--axis",
            metavar="AXIS",
            help="An axis that --fail-if-worse checks: turntable, arm or rotation_motor; "
            "repeatable. Default: all three.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Compare runs with a base run, side by side.

    The tracking-error statistics of each run as ratios to the base's ("... is 6.3x
    better on the arm"), the control effort and the settings that differ. Runs of
    another path or profile than the base are compared with a warning.

    \b
    Examples:
      rtcli compare runs base.mcap adaptive.mcap
      rtcli compare runs base.mcap new.mcap --fail-if-worse 5 --axis arm
    """
    with user_errors():
        if fail_if_worse is not None and fail_if_worse < 0.0:
            raise InvalidInputError(f"--fail-if-worse {fail_if_worse:g}: expected a PCT >= 0")
        axes = list(dict.fromkeys(axis)) if axis else list(AXES)
        unknown = [a for a in axes if a not in AXES]
        if unknown:
            raise UsageError(f"--axis {unknown[0]!r}: unknown axis; known axes: {', '.join(AXES)}")
        from rtcli.io.run_summary import load_file, same_path, summarize

        files = [load_file(p) for p in [base, *others]]
        for data in files:
            if data.run is None:
                raise InvalidInputError(
                    f"{data.path}: a {data.info.kind} file, not a run; "
                    "compare runs takes run files",
                    hint="make one with `rtcli replay VOLTAGES.mcap -o RUN.mcap`",
                )
        summaries = [summarize(d) for d in files]
        reference = files[0].trajectory
        same_paths = [
            d.trajectory is not None
            and reference is not None
            and same_path(reference, d.trajectory)
            for d in files
        ]
        ratios = ratios_to_base(summaries)
        differing = differing_settings(summaries)
        sentences = [
            sentence(s, summaries[0], a, r[a]["rms"])
            for s, r in zip(summaries[1:], ratios[1:], strict=True)
            for a in AXES
        ]
        warnings = warnings_for(summaries, same_paths)
        checks = worse_checks(summaries, fail_if_worse, axes) if fail_if_worse is not None else []
        for w in warnings:
            typer.echo(f"Warning: {w}", err=True)
        if json_output:
            import json

            document = comparison_document(
                summaries, ratios, differing, sentences, warnings, checks, fail_if_worse
            )
            typer.echo(json.dumps(document, indent=2, allow_nan=False))
        else:
            from rtcli.cli.report_render import print_comparison, report_console

            print_comparison(summaries, ratios, differing, sentences, report_console())
        for _, message in checks:
            typer.echo(message, err=True)
        failed = sum(f for f, _ in checks)
        if failed:
            raise ThresholdError(
                f"{failed} of {len(checks)} comparisons are more than {fail_if_worse:g} % "
                "worse than the base"
            )
