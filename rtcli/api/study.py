"""`rtcli study paper`: the paper's §4 as one command: every claim measured
(`rtcli.core.study.paper_study`) beside the paper's words, the runs of its Figs. 7-11 and the
figures drawn from them, written into one folder.

The figures are first runs, as the paper's are (Figs. 7-10 on the Fig. 6 path, Fig. 11 on
the four-wave path with the control model 30 % low, 20 kg, on the extended plant), and the
adaptation of the 50 kg run of Fig. 10 (`rtcli.api.study_figures`); the claims also
measure the settled runs (see the module `rtcli.core.study.paper_study`). The paths are
the shipped specs, whatever the current folder holds.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

from rtcli.api import arguments
from rtcli.api.display import Shown
from rtcli.api.figures import render
from rtcli.api.inputs import ProfileLike, profile_of, skew_sine
from rtcli.api.replaying import feedforward, replay
from rtcli.api.results import Run
from rtcli.api.study_figures import study_figures
from rtcli.api.study_outputs import (
    FIGURE_RUNS,
    FIGURES,
    RUN_NAMES,
    check_study_targets,
    study_folder,
)
from rtcli.core.errors import InvalidInputError
from rtcli.core.study.gain_robustness import GainCase
from rtcli.core.study.paper_study import FIG6, FOUR_WAVES, ClaimResult, finite, run_study
from rtcli.io.atomic import write_atomically
from rtcli.io.shipped import shipped_file

__all__ = [
    "FIGURES",
    "RUN_NAMES",
    "Study",
    "check_study_targets",
    "study_folder",
    "study_paper",
    "write_study",
]

PATHS = {FIG6: "skew-sine.yaml", FOUR_WAVES: "four-waves.yaml"}
"""The paper's two paths: the shipped specs, never a same-named file of the current folder."""

Progress = Callable[[str], None]
"""Called with what the study is doing."""


@dataclass(frozen=True, eq=False, repr=False)
class Study(Shown):
    """The paper study's result: the claims, claim 5's cases one by one, the runs behind
    the figures (by name), the figures' runs by figure."""

    claims: tuple[ClaimResult, ...]
    gain_cases: tuple[GainCase, ...]
    runs: dict[str, Run]
    figures: dict[str, tuple[str, ...]]

    @property
    def holds(self) -> bool:
        """Whether every claim holds."""
        return all(c.holds for c in self.claims)

    def headline(self) -> str:
        held = sum(c.holds for c in self.claims)
        return (
            f"paper §4: {held} of {len(self.claims)} claims hold, {len(self.runs)} runs, "
            f"{len(self.figures)} figures"
        )

    def summary(self) -> str:
        lines = [repr(self)]
        for c in self.claims:
            lines.append(f"claim {c.number} ({'holds' if c.holds else 'does not hold'}): "
                         f"{c.title}: {c.measured}")  # fmt: skip
        return "\n".join(lines)

    @property
    def document(self) -> dict[str, Any]:
        """The claims as JSON (schema rtcli.study/2): each claim, and claim 5's cases
        (gain, factor, how it was chosen, load kg, path, the last wave's RMS error of the
        gain's axis under the profile's PD, fixed and adaptive, the fixed run's saturated
        time s, the outcome)."""
        return {
            "schema": "rtcli.study/2",
            "study": "paper",
            "holds": self.holds,
            "claims": [
                {
                    "number": c.number, "key": c.key, "title": c.title, "paper": c.paper,
                    "measured": c.measured, "holds": c.holds,
                    "figures": {k: finite(v) for k, v in c.figures.items()},
                }
                for c in self.claims
            ],
            "gain_cases": [
                {
                    "gain": c.gain, "factor": c.factor, "chosen": c.chosen, "load": c.load,
                    "path": c.path, "nominal": finite(c.nominal), "fixed": finite(c.fixed),
                    "adaptive": finite(c.adaptive), "saturated": c.saturated,
                    "outcome": c.outcome, "reason": c.reason,
                }
                for c in self.gain_cases
            ],
            "figures": {name: list(runs) for name, runs in self.figures.items()},
        }  # fmt: skip

    def markdown(self) -> str:
        """The claims table side by side with the paper's words."""
        lines = [
            "# The paper's §4, measured",
            "",
            "Each claim of *Adaptive control of a modular robot system* §4 (and three of "
            "rtcli's own, marked), measured by `rtcli study paper` on the paper's robot "
            "(profiles/rt-robot.yaml), against the profile's fixed-gain PD. First run: one "
            "adaptive replay from the control model's parameters; settled: replayed in "
            "succession until the errors change by less than 0.5 %.",
            "",
            f"{sum(c.holds for c in self.claims)} of {len(self.claims)} hold.",
            "",
            "| # | case | holds | measured |",
            "|---|---|---|---|",
        ]
        for c in self.claims:
            mark = "yes" if c.holds else "**no**"
            lines.append(f"| {c.number} | {_cell(c.title)} | {mark} | {_cell(c.measured)} |")
        lines += ["", *gain_table(self.gain_cases)]
        lines += ["", "## The paper's words", ""]
        for number, text in sorted({c.number: c.paper for c in self.claims}.items()):
            lines.append(f"{number}. {text}")
        lines += ["", "## Figures", ""]
        for stem, _, caption in FIGURES:
            lines.append(f"- `{stem}.png`: {caption}")
        return "\n".join(lines) + "\n"


def gain_table(cases: tuple[GainCase, ...]) -> list[str]:
    """Claim 5's cases as a Markdown table, one row per gain, factor and load: the last
    wave's RMS error of the gain's axis (rad, m) fixed → adaptive and the outcome, on each
    path."""
    lines = [
        "## Claim 5: each feedback gain beyond its margin",
        "",
        "The last wave's RMS error of the gain's axis (turntable rad, arm m), fixed gains → "
        "adaptive, and what the adaptation did (stabilised: back within 3× of the profile's "
        "PD; calmer: at least 2× below the fixed run; worse: 2× above it; diverged); "
        '"sat.": how long the fixed run\'s amplifiers saturated.',
        "",
        "| gain | factor | load | Fig. 6 path | four-wave path |",
        "|---|---|---|---|---|",
    ]
    rows: dict[tuple[str, str, float], dict[str, GainCase]] = {}
    for c in cases:
        rows.setdefault((c.gain, c.chosen, c.load), {})[c.path] = c
    for (gain, chosen, load), by_path in rows.items():
        factor = next(iter(by_path.values())).factor
        cells = [_case_cell(by_path[key]) if key in by_path else "" for key in (FIG6, FOUR_WAVES)]
        lines.append(
            f"| {gain} | {chosen} (×{factor:.3g}) | {load:g} kg | " + " | ".join(cells) + " |"
        )
    return lines


def _case_cell(c: GainCase) -> str:
    after = "" if c.outcome == "diverged" else f" {c.adaptive:.1e}"
    return f"{c.fixed:.1e} ({c.saturated:.1f} s sat.) → {c.outcome}{after}"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def study_paper(*, profile: ProfileLike = None, progress: Progress | None = None) -> Study:
    """The paper's §4: every claim measured on both of its paths (the shipped specs,
    whatever the current folder holds), and the runs of its Figs. 7-11 (first runs).
    About two seconds.

    Example: ``[c.key for c in rtcli.study_paper().claims if not c.holds]``
    """
    progress = arguments.progress("progress", progress)
    loaded = profile_of(profile)
    paths = {key: skew_sine(shipped_file("trajectories", name), profile=loaded)
             for key, name in PATHS.items()}  # fmt: skip
    measured = run_study(loaded.profile, {k: p.trajectory for k, p in paths.items()}, progress)
    if progress is not None:
        progress("the runs of Figs. 7-11")
    voltages = feedforward(paths[FIG6])
    low = feedforward(paths[FOUR_WAVES], model_error=-0.3)
    runs = dict(zip(RUN_NAMES, (
        replay(voltages),
        replay(voltages, no_feedforward=True),
        replay(voltages, load=50.0),
        replay(voltages, adaptive=True),
        replay(voltages, load=50.0, adaptive=True),
        replay(low, load=20.0, plant="extended"),
        replay(low, load=20.0, plant="extended", adaptive=True),
    ), strict=True))  # fmt: skip
    return Study(measured.claims, measured.gain_cases, runs, dict(FIGURE_RUNS))


def write_study(study: Study, folder: str | PathLike[str], *, force: bool = False) -> list[Path]:
    """Write the study into `folder` (made if missing): claims.md, claims.json, the figures
    (PNG) and the runs (runs/NAME.mcap); the folder and every file checked before any is
    written (`check_study_targets`), existing files refused unless `force`. The files
    written, in order.

    Example: ``rtcli.write_study(rtcli.study_paper(), "study")``
    """
    if not isinstance(study, Study):
        raise arguments.wrong_type("study", study, "the Study of rtcli.study_paper()")  # fmt: skip
    root, force = study_folder(folder), arguments.flag("force", force)
    check_study_targets(root, study.runs, force)
    _make_folder(root / "runs")
    written = []
    for name, run in study.runs.items():
        written.append(run.to_mcap(root / "runs" / f"{name}.mcap", force=force,
                                   command="rtcli study paper"))  # fmt: skip
    for stem, figure in study_figures(study.runs).items():
        target = root / f"{stem}.png"
        write_atomically(target, render(figure, "png"), force)
        written.append(target)
    text = json.dumps(study.document, indent=2, allow_nan=False) + "\n"
    for target, data in ((root / "claims.json", text), (root / "claims.md", study.markdown())):
        write_atomically(target, data.encode("utf-8"), force)
        written.append(target)
    return written


def _make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InvalidInputError(f"{folder}: cannot make the folder: {error.strerror or error}"
                                ) from None  # fmt: skip
