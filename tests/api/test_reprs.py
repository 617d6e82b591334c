"""Results show themselves in one short line (`repr`), in full (`summary()`) and in a
notebook (`_repr_html_`); runs in memory are named by what they are."""

from __future__ import annotations

from pathlib import Path

import pytest

import rtcli
from rtcli.api.display import MAX_REPR


@pytest.fixture(scope="module")
def runs() -> tuple[rtcli.Run, rtcli.Run]:
    fixed = rtcli.replay(load=50)
    adaptive = rtcli.replays(load=50, adaptive=True, generations=5)[-1]
    return fixed, adaptive


def _one_short_line(value: object) -> str:
    text = repr(value)
    assert "\n" not in text and len(text) < MAX_REPR, text
    assert text.startswith(type(value).__name__ + "("), text
    summary = value.summary()  # type: ignore[attr-defined]
    assert summary.splitlines()[0] == text
    html = value._repr_html_()  # type: ignore[attr-defined]
    assert html.startswith("<pre>") and html.endswith("</pre>")
    return text


def test_a_sweep_is_one_line() -> None:
    sweep = rtcli.sweep("load-model-error.yaml")
    text = _one_short_line(sweep)
    assert len(repr(rtcli.sweep("load-model-error.yaml"))) < 200
    assert text.startswith("Sweep(154 runs, 0 diverged, 0 failed, worst turntable ")
    assert "worst arm" in text
    assert "worst rotation_motor" in sweep.summary()
    _one_short_line(rtcli.report_sweep(sweep))
    _one_short_line(rtcli.compare_sweeps(sweep, sweep))


def test_runs_reports_and_comparisons_are_one_line(
    runs: tuple[rtcli.Run, rtcli.Run], tmp_path: Path
) -> None:
    fixed, adaptive = runs
    text = _one_short_line(adaptive)
    assert text.startswith("Run(adaptive, 50 kg, simulation, replay 5: 3401 samples, RMS ")
    report = rtcli.report(adaptive, max_rms={"arm": 1e-3})
    assert _one_short_line(report).endswith("1 of 1 gates held)")
    assert report.rms == adaptive.rms
    comparison = rtcli.compare(fixed, adaptive)
    assert "<Run" not in _one_short_line(comparison)
    for value in (adaptive.next, adaptive.source.path, rtcli.teach("operator-four-points.yaml")):
        _one_short_line(value)
    adaptive.to_mcap(tmp_path / "run.mcap")
    _one_short_line(rtcli.inspect(tmp_path / "run.mcap"))


def test_models_are_one_line() -> None:
    modes = rtcli.modes()
    assert _one_short_line(modes) == (
        "Modes(extended, 11 DOF, 0 kg, x = -0.27, 0, 0.365 m: lowest rotation 16.3–18.2 Hz, "
        "translation 110–134 Hz)"
    )
    margins = _one_short_line(rtcli.margins())
    assert "delay 7 ms" in margins and "turntable mode 5.99–14.5 Hz" in margins
    assert "smallest gain margin ×2.55 (kd_turntable)" in margins
    profile = repr(rtcli.load_profile())
    assert profile.startswith("LoadedProfile('rt-robot' from ") and len(profile) < MAX_REPR


def test_a_study_is_one_line(runs: tuple[rtcli.Run, rtcli.Run]) -> None:
    from rtcli.api.study import Study

    study = Study((), (), {"fixed-50kg": runs[0]}, {"fig8": ("fixed-50kg",)})
    assert _one_short_line(study) == "Study(paper §4: 0 of 0 claims hold, 1 runs, 1 figures)"


def test_runs_in_memory_are_named_by_what_they_are(runs: tuple[rtcli.Run, rtcli.Run]) -> None:
    fixed, adaptive = runs
    sentence = rtcli.compare(fixed, adaptive).sentences[0]
    assert sentence.startswith("the run (adaptive, 50 kg, simulation, replay 5) is ")
    assert "than the run (fixed gains, 50 kg, simulation)" in sentence
    title = rtcli.plot(adaptive).get_suptitle()
    assert title.startswith("Tracking error e = q_d − q: adaptive, 50 kg, simulation, replay 5")
    assert "<Run" not in title
    legend = [t.get_text() for t in rtcli.plot(fixed, adaptive).legends[0].get_texts()]
    assert legend == ["fixed gains, 50 kg, simulation", "adaptive, 50 kg, simulation, replay 5"]
    twins = rtcli.compare(fixed, fixed).sentences[0]
    assert twins.startswith("the run (fixed gains, 50 kg, simulation #2) is about the same")
