"""`rtcli study paper`: the paper's §4 as one command: every claim measured
(`rtcli.core.study.paper_study`) beside the paper's words, the runs of its Figs. 7-11 and the
figures drawn from them, written into one folder.

The figures are first runs, as the paper's are (Figs. 7-10 on the Fig. 6 path, Fig. 11 on
the four-wave path with the control model 30 % low, 20 kg, on the extended plant); the
claims also measure the settled runs (see the module `rtcli.core.study.paper_study`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtcli.api.figures import figure_of, render
from rtcli.api.inputs import ProfileLike, load_profile, skew_sine
from rtcli.api.replaying import feedforward, replay
from rtcli.api.results import Run
from rtcli.core.errors import InvalidInputError
from rtcli.core.study.paper_study import FIG6, FOUR_WAVES, ClaimResult, finite, run_study
from rtcli.io.atomic import check_target, write_atomically

RUN_NAMES = (
    "fixed-0kg", "fixed-0kg-pd-alone", "fixed-50kg", "adaptive-0kg", "adaptive-50kg",
    "four-waves-fixed", "four-waves-adaptive",
)  # fmt: skip
"""The runs the study writes (runs/NAME.mcap)."""

Progress = Callable[[str], None]
"""Called with what the study is doing."""

FIGURES: tuple[tuple[str, str, str], ...] = (
    ("fig6", "path", "the desired trajectory (Fig. 6 path)"),
    ("fig7", "errors", "fixed gains with and without the feedforward, 0 kg"),
    ("fig8", "errors", "fixed gains, 0 and 50 kg"),
    ("fig9", "errors", "adaptive against fixed gains, 0 kg"),
    ("fig10", "errors", "adaptive, 0 and 50 kg"),
    ("fig11", "errors", "four-wave path, model 30 % low, 20 kg, extended plant"),
)
"""The paper's figures the study draws: file stem, what, caption."""


@dataclass(frozen=True, eq=False)
class Study:
    """The paper study's result: the claims, the runs behind the figures (by name), the
    figures' runs by figure."""

    claims: tuple[ClaimResult, ...]
    runs: dict[str, Run]
    figures: dict[str, tuple[str, ...]]

    @property
    def holds(self) -> bool:
        """Whether every claim holds."""
        return all(c.holds for c in self.claims)

    @property
    def document(self) -> dict[str, Any]:
        """The claims as JSON (schema rtcli.study/1)."""
        return {
            "schema": "rtcli.study/1",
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
        lines += ["", "## The paper's words", ""]
        for number, text in sorted({c.number: c.paper for c in self.claims}.items()):
            lines.append(f"{number}. {text}")
        lines += ["", "## Figures", ""]
        for stem, _, caption in FIGURES:
            lines.append(f"- `{stem}.png`: {caption}")
        return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def study_paper(*, profile: ProfileLike = None, progress: Progress | None = None) -> Study:
    """The paper's §4: every claim measured on both of its paths, and the runs of its
    Figs. 7-11 (first runs). About two seconds.

    Example: ``[c.key for c in rtcli.study_paper().claims if not c.holds]``
    """
    loaded = load_profile(profile)
    fig6 = skew_sine("skew-sine.yaml", profile=loaded)
    four = skew_sine("four-waves.yaml", profile=loaded)
    claims = run_study(loaded.profile, {FIG6: fig6.trajectory, FOUR_WAVES: four.trajectory},
                       progress)  # fmt: skip
    if progress is not None:
        progress("the runs of Figs. 7-11")
    voltages = feedforward(fig6)
    low = feedforward(four, model_error=-0.3)
    runs = dict(zip(RUN_NAMES, (
        replay(voltages),
        replay(voltages, no_feedforward=True),
        replay(voltages, load=50.0),
        replay(voltages, adaptive=True),
        replay(voltages, load=50.0, adaptive=True),
        replay(low, load=20.0, plant="extended"),
        replay(low, load=20.0, plant="extended", adaptive=True),
    ), strict=True))  # fmt: skip
    figures = {
        "fig6": ("fixed-0kg",),
        "fig7": ("fixed-0kg", "fixed-0kg-pd-alone"),
        "fig8": ("fixed-0kg", "fixed-50kg"),
        "fig9": ("fixed-0kg", "adaptive-0kg"),
        "fig10": ("adaptive-0kg", "adaptive-50kg"),
        "fig11": ("four-waves-fixed", "four-waves-adaptive"),
    }
    return Study(claims, runs, figures)


def write_study(study: Study, folder: str | Path, *, force: bool = False) -> list[Path]:
    """Write the study into `folder` (made if missing): claims.md, claims.json, the figures
    (PNG) and the runs (runs/NAME.mcap); existing files refused unless `force`, all
    checked before any is written. The files written, in order.

    Example: ``rtcli.write_study(rtcli.study_paper(), "study")``
    """
    root = Path(folder)
    check_study_targets(root, study.runs, force)
    (root / "runs").mkdir(parents=True, exist_ok=True)
    written = []
    for name, run in study.runs.items():
        written.append(run.to_mcap(root / "runs" / f"{name}.mcap", force=force,
                                   command="rtcli study paper"))  # fmt: skip
    for stem, what, _ in FIGURES:
        items: Sequence[Any] = [study.runs[name] for name in study.figures[stem]]
        figure = figure_of(items[:1] if what == "path" else items, what)
        target = root / f"{stem}.png"
        write_atomically(target, render(figure, "png"), force)
        written.append(target)
    text = json.dumps(study.document, indent=2, allow_nan=False) + "\n"
    for target, data in ((root / "claims.json", text), (root / "claims.md", study.markdown())):
        write_atomically(target, data.encode("utf-8"), force)
        written.append(target)
    return written


def check_study_targets(
    root: Path, runs: dict[str, Run] | Sequence[str] = RUN_NAMES, force: bool = False
) -> None:
    """Refuse a study folder that is a file, or any file `write_study` would write that
    exists (unless `force`): before any work, not after it."""
    if root.exists() and not root.is_dir():
        raise InvalidInputError(f"-o {root}: exists and is not a folder")
    for target in study_targets(root, runs):
        if target.parent.is_dir():
            check_target(target, force)


def study_targets(root: Path, runs: dict[str, Run] | Sequence[str]) -> list[Path]:
    """Every file `write_study` writes into `root`."""
    names = list(runs)
    return (
        [root / "runs" / f"{name}.mcap" for name in names]
        + [root / f"{stem}.png" for stem, _, _ in FIGURES]
        + [root / "claims.json", root / "claims.md"]
    )
