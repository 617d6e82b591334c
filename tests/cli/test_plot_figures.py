"""What the plots show: per-file parameter scaling, distinct colours, units, legends off
the curves, wrapped titles, labelled shading, and where a diverged run stopped."""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from rtcli.api.figures import (
    PARAMETER_COLORS,
    TITLE_WIDTH,
    errors_figure,
    parameters_figure,
    path_figure,
    voltages_figure,
)
from rtcli.core.control.parameters import PARAMETER_NAMES
from rtcli.core.errors import InvalidInputError
from rtcli.io.run_summary import FileData, load_file
from tests.cli.report_fixtures import Made, invoke, made

__all__ = ["made"]  # the session fixture


def _legend_labels(ax: object) -> list[str]:
    legend = ax.get_legend()  # type: ignore[attr-defined]
    return [] if legend is None else [t.get_text() for t in legend.get_texts()]


def test_parameters_starting_at_zero_in_one_file_only(made: Made) -> None:
    first = load_file(made.adaptive)
    assert first.parameters is not None
    zero = [i for i in range(17) if first.parameters[0, i] == 0.0]
    moved = [i for i in zero if np.any(first.parameters[:, i] != 0.0)]
    assert moved, "the adaptive run moves a parameter that starts at 0"
    i = moved[0]
    shifted = first.parameters.copy()
    shifted[:, i] += 0.5  # a replay that continues: the parameter starts where it ended
    second = dataclasses.replace(first, path=Path("second.mcap"), parameters=shifted)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no divide by zero
        fig = parameters_figure([first, second])
    model, from_zero = fig.axes[:2]
    name = PARAMETER_NAMES[i]
    assert any(label.startswith(f"{name} (") for label in _legend_labels(from_zero))
    assert any(label.startswith(f"{name} (") for label in _legend_labels(model))
    for line in model.lines:
        assert np.all(np.isfinite(line.get_ydata()))


def test_a_run_without_adaptation_has_no_parameters_to_plot(made: Made, tmp_path: Path) -> None:
    result = invoke("plot", made.fixed, "-o", tmp_path / "p.png", "--what", "parameters")
    assert result.exit_code == 1
    assert result.stderr.splitlines() == [
        f"Error: {made.fixed}: no control parameter changed (no adaptive run): nothing to plot",
        "Hint: replay with --adaptive, or plot --what errors",
    ]
    fig = parameters_figure([load_file(made.adaptive), load_file(made.fixed)])
    assert fig.get_suptitle().endswith(f"not adapted, so not drawn: {made.fixed.name}")


def test_every_parameter_has_its_own_colour() -> None:
    assert len(PARAMETER_COLORS) == len(PARAMETER_NAMES) == 18
    assert len(set(PARAMETER_COLORS)) == 18


def test_errors_in_readable_units_legend_off_the_curves_waves_named(made: Made) -> None:
    fig = errors_figure([load_file(made.fixed), load_file(made.adaptive)])
    axes = fig.axes
    assert [ax.get_ylabel() for ax in axes] == [
        "turntable e_φ (mrad)",
        "arm e_x (mm)",
        "rotation motor e_φm (rad)",
    ]
    assert all(ax.get_legend() is None for ax in axes)  # one legend, below the plots
    assert len(fig.legends) == 1 and len(fig.legends[0].get_texts()) == 2
    assert [t.get_text() for t in axes[0].texts] == ["wave 1"]  # the shading says what it is


def test_four_waves_are_named_and_every_other_one_shaded(made: Made) -> None:
    fig = path_figure([load_file(made.four_waves)])
    top = fig.axes[0]
    assert [t.get_text() for t in top.texts] == [f"wave {k}" for k in range(1, 5)]
    assert len(top.patches) == 2  # waves 1 and 3


def test_long_titles_are_wrapped_not_clipped(made: Made) -> None:
    data = load_file(made.adaptive)
    long = dataclasses.replace(data, description="a path described at great length " * 5)
    for figure in (errors_figure, voltages_figure, parameters_figure):
        title = figure([long]).get_suptitle()
        assert all(len(line) <= TITLE_WIDTH for line in title.splitlines()), figure
        assert "a path described at great length" in title


def _diverged(data: FileData, at: float) -> FileData:
    run = {**data.metadata["run"], "diverged": "true", "diverged_time": repr(at)}
    return dataclasses.replace(data, metadata={**data.metadata, "run": run})


@pytest.mark.parametrize("figure", [errors_figure, voltages_figure])
def test_a_diverged_run_is_marked_where_it_stopped(made: Made, figure: object) -> None:
    fig = figure([load_file(made.fixed), _diverged(load_file(made.loaded), 1.5)])  # type: ignore[operator]
    for ax in fig.axes:
        marks = [line for line in ax.lines if list(line.get_xdata()) == [1.5, 1.5]]
        assert len(marks) == 1 and marks[0].get_color() == "C1"  # the diverged run's colour
    assert "diverged at 1.500 s" in [t.get_text().strip() for t in fig.axes[-1].texts]


def test_path_of_a_file_without_one_is_refused(made: Made) -> None:
    data = dataclasses.replace(load_file(made.fixed), trajectory=None)
    with pytest.raises(InvalidInputError, match="holds no path"):
        path_figure([data])


def _parameter_lines(ax: object) -> list[object]:
    return [line for line in ax.lines if not line.get_label().startswith("_")]  # type: ignore[attr-defined]


def test_every_parameter_is_drawn_the_payload_on_a_kg_axis_of_its_own(made: Made) -> None:
    data = load_file(made.adaptive)
    assert data.parameters is not None
    starts = data.parameters[0]
    fig = parameters_figure([data])
    model, from_zero, gains, payload = fig.axes[:4]
    counts = [len(_parameter_lines(ax)) for ax in (model, from_zero, gains, payload)]
    model_zero = sum(starts[i] == 0.0 for i in range(11))
    assert counts == [11 - model_zero, model_zero, 6, 1]  # all 18
    assert sum(counts) == len(PARAMETER_NAMES)
    drawn = {label.split(" ")[0].rstrip(",") for ax in fig.axes[:4] for label in _legend_labels(ax)}
    assert drawn == set(PARAMETER_NAMES)  # kd_arm included
    assert payload.get_ylabel() == "payload (kg)"
    assert [line.get_label() for line in _parameter_lines(payload)] == ["payload"]
    assert gains.get_ylabel() == "feedback gains\nθ / θ0"
    assert {lab.split(" ")[0].rstrip(",") for lab in _legend_labels(gains)} == {
        n for n in PARAMETER_NAMES if n.startswith(("kp_", "kd_"))
    }
    assert "none moved" not in [t.get_text() for ax in fig.axes for t in ax.texts]
