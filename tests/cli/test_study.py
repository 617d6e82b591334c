"""`rtcli study paper`: the claims beside the paper's words, its figures and its runs, and
`--check` failing on exactly the claims that do not reproduce (see README, "The paper's
claims")."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import rtcli
from rtcli.api import study as study_module
from rtcli.api.study_figures import study_figures
from rtcli.api.study_outputs import FIGURES, RUN_NAMES, study_folder
from rtcli.cli.app import app
from rtcli.core.study.paper_study import FIG6, FOUR_WAVES

ROOT = Path(__file__).resolve().parents[2]

NOT_REPRODUCED = [
    "2.fig6.first", "2.four_waves.first", "5.kp_rotation_motor", "5.kp_turntable", "5.kp_arm",
    "5.kd_turntable", "5.kd_arm", "7.fig6", "7.four_waves",
]  # fmt: skip
"""The arm's 6× of claim 2 on a first run, claim 5 but for kd_rotation_motor, and the
2e-5 rad / 3e-6 m of claim 7: measured on the robot as built, not met."""


def test_the_study_writes_everything_and_check_names_what_does_not_hold(tmp_path: Path) -> None:
    folder = tmp_path / "study"
    result = CliRunner().invoke(app, ["study", "paper", "-o", str(folder), "--check", "-q"])
    assert result.exit_code == 4, result.output
    assert result.stderr.splitlines() == [
        f"Error: 9 of 29 claims do not hold: {', '.join(NOT_REPRODUCED)}",
        f"Hint: {folder / 'claims.md'} has the figures",
    ]
    assert result.stdout.splitlines()[-1] == (
        f"{folder}: 20 of 29 claims hold; claims.md, claims.json, 7 figures, 7 runs"
    )
    document = json.loads((folder / "claims.json").read_text())
    assert document["schema"] == "rtcli.study/2" and document["holds"] is False
    assert len(document["gain_cases"]) == 48
    assert [c["key"] for c in document["claims"] if not c["holds"]] == NOT_REPRODUCED
    markdown = (folder / "claims.md").read_text()
    assert (
        "20 of 29 hold." in markdown
        and "| 2 | 50 kg, four-wave path, first run | **no** |" in markdown
        and "## Claim 5: each feedback gain beyond its margin" in markdown
    )
    for stem in ("fig6", "fig7", "fig8", "fig9", "fig10", "fig11", "parameters"):
        assert (folder / f"{stem}.png").read_bytes().startswith(b"\x89PNG")
    runs = sorted(p.name for p in (folder / "runs").iterdir())
    assert len(runs) == 7 and "four-waves-adaptive.mcap" in runs
    again = CliRunner().invoke(app, ["study", "paper", "-o", str(folder), "-q"])
    assert again.exit_code == 1 and "exists" in again.stderr.splitlines()[0]
    assert again.stdout == ""  # refused before any replay


def _study(*args: str) -> tuple[int, str, float]:
    """(exit code, stderr, seconds) of `rtcli study paper ARGS` in its own process."""
    start = time.perf_counter()
    done = subprocess.run([RTCLI, "study", "paper", *args], capture_output=True, text=True,
                          timeout=120, check=False)  # fmt: skip
    return done.returncode, done.stderr, time.perf_counter() - start


RTCLI = str(Path(sys.executable).with_name("rtcli"))


@pytest.mark.parametrize(
    ("setup", "expected"),
    [
        (lambda d: (d / "st").symlink_to(d / "nowhere"),
         "Error: {d}/st: is a symbolic link to {d}/nowhere, which does not exist"),
        (lambda d: (d / "st").write_text("a file"), "Error: {d}/st: exists and is not a folder"),
        (lambda d: ((d / "st").mkdir(), (d / "st" / "runs").write_text("")),
         "Error: {d}/st/runs: exists and is not a folder; the study writes its runs into it"),
        (lambda d: ((d / "st").mkdir(), (d / "st" / "fig7.png").write_text("")),
         "Error: {d}/st/fig7.png: exists; use --force to overwrite"),
        (lambda d: ((d / "st").mkdir(), (d / "st" / "runs").mkdir(),
                    (d / "st" / "runs" / "fixed-0kg.mcap").write_text("")),
         "Error: {d}/st/runs/fixed-0kg.mcap: exists; use --force to overwrite"),
    ],
    ids=["dangling-symlink", "file-in-the-way", "runs-is-a-file", "a-figure", "a-run"],
)  # fmt: skip
def test_the_output_folder_is_checked_before_the_first_replay(
    tmp_path: Path, setup: Callable[[Path], object], expected: str
) -> None:
    setup(tmp_path)
    code, err, seconds = _study("-o", str(tmp_path / "st"))
    assert code == 1 and err.splitlines()[0] == expected.format(d=tmp_path), err
    assert "Traceback" not in err and "measuring" not in err
    assert len(err.splitlines()) <= 2 and seconds < 1.5  # one line (and a hint), at once


def test_a_parent_that_is_a_file_and_an_empty_name_are_refused(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("")
    code, err, _ = _study("-o", str(tmp_path / "f" / "st"))
    assert (
        code == 1
        and err == f"Error: {tmp_path}/f/st: cannot make the folder: {tmp_path}/f is not a folder\n"
    )
    code, err, _ = _study("-o", "")
    assert code == 1
    assert err.splitlines() == [
        "Error: -o '': an empty name names no folder",
        "Hint: give the folder to write into, e.g. -o study",
    ]
    with pytest.raises(rtcli.ArgumentError, match="folder='': an empty name") as raised:
        study_folder("")
    assert raised.value.argument == "folder"
    expected = "study=None: expected the Study of rtcli.study_paper(), got NoneType"
    with pytest.raises(rtcli.ArgumentTypeError, match=re.escape(expected)):
        rtcli.write_study(None, "st")  # type: ignore[arg-type]


def test_force_says_output_folder() -> None:
    result = CliRunner().invoke(app, ["study", "paper", "--help"])
    force = next(line for line in result.stdout.splitlines() if "--force" in line)
    assert "output folder" in force and "output file" not in result.stdout


def test_the_study_runs_on_the_papers_paths_whatever_the_current_folder_holds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "four-waves.yaml").write_text(
        (ROOT / "trajectories" / "skew-sine.yaml").read_text()
    )
    (tmp_path / "skew-sine.yaml").write_text(
        (ROOT / "trajectories" / "four-waves.yaml").read_text()
    )
    monkeypatch.chdir(tmp_path)
    seen: dict[str, object] = {}

    def measured(profile: object, paths: dict[str, object], progress: object) -> None:
        seen.update(paths)
        raise RuntimeError("stop: the paths are what this test looks at")

    monkeypatch.setattr(study_module, "run_study", measured)
    with pytest.raises(RuntimeError, match="stop"):
        rtcli.study_paper()
    assert seen[FOUR_WAVES].waves.shape[0] == 4  # type: ignore[attr-defined]
    assert seen[FIG6].waves.shape[0] == 1  # type: ignore[attr-defined]
    shipped = rtcli.skew_sine(ROOT / "trajectories" / "four-waves.yaml").trajectory
    assert np.array_equal(seen[FOUR_WAVES].q, shipped.q)  # type: ignore[attr-defined]


@pytest.fixture(scope="module")
def figure_runs() -> dict[str, rtcli.Run]:
    """The study's runs (as `study_paper` makes them, without the claims)."""
    fig6 = rtcli.feedforward("skew-sine.yaml")
    low = rtcli.feedforward("four-waves.yaml", model_error=-0.3)
    settings = [
        (fig6, {}), (fig6, {"no_feedforward": True}), (fig6, {"load": 50}),
        (fig6, {"adaptive": True}), (fig6, {"load": 50, "adaptive": True}),
        (low, {"load": 20, "plant": "extended"}),
        (low, {"load": 20, "plant": "extended", "adaptive": True}),
    ]  # fmt: skip
    return {name: rtcli.replay(v, **kw) for name, (v, kw) in zip(RUN_NAMES, settings, strict=True)}


def _lines(ax: object) -> list[object]:
    return [ln for ln in ax.lines if not ln.get_label().startswith("_")]  # type: ignore[attr-defined]


def test_the_studys_figures_show_what_their_claims_need(figure_runs: dict[str, rtcli.Run]) -> None:
    figures = study_figures(figure_runs)
    assert set(figures) == {stem for stem, _, _ in FIGURES} >= {"fig7", "parameters"}
    fig7 = figures["fig7"]
    assert all(ax.get_yscale() == "log" for ax in fig7.axes[:3])  # the PD alone is ~100× worse
    fig8, fig10 = figures["fig8"], figures["fig10"]
    labels = [ln.get_label() for ln in _lines(fig10.axes[0])]
    assert len(labels) == 3 and any(lab.startswith("fixed gains, 50 kg") for lab in labels)
    for a8, a10 in zip(fig8.axes[:3], fig10.axes[:3], strict=True):
        assert a8.get_ylim() == a10.get_ylim()  # one y-scale to compare them by
    parameters = figures["parameters"]
    assert sum(len(_lines(ax)) for ax in parameters.axes[:4]) == len(rtcli.PARAMETER_NAMES)
    assert parameters.axes[3].get_ylabel() == "payload (kg)"
