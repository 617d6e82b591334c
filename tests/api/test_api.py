"""`import rtcli`: the same numbers, files and errors as the command line."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import rtcli
from rtcli.cli.app import app
from rtcli.core.control.model_error import ModelError

ROOT = Path(__file__).resolve().parents[2]


def cli(*args: str | Path) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of one command."""
    result = CliRunner().invoke(app, [str(a) for a in args])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout, result.stderr


@pytest.fixture(scope="module")
def adaptive_50() -> rtcli.Run:
    return rtcli.replay(load=50, adaptive=True)


def test_replay_rms_is_the_command_lines_to_the_last_bit(
    adaptive_50: rtcli.Run, tmp_path: Path
) -> None:
    code, _, _ = cli("replay", "--load", "50", "--adaptive", "-o", tmp_path / "run.mcap")
    assert code == 0
    code, out, _ = cli("report", "--json", tmp_path / "run.mcap")
    axes = json.loads(out)["axes"]
    assert adaptive_50.rms == {axis: axes[axis]["rms"] for axis in rtcli.AXES}
    assert adaptive_50.max_abs == {axis: axes[axis]["max_abs"] for axis in rtcli.AXES}
    assert adaptive_50.per_wave == {
        axis: tuple(w["rms"] for w in axes[axis]["waves"]) for axis in rtcli.AXES
    }


def test_the_issues_one_liner_prints_the_same_rms(adaptive_50: rtcli.Run) -> None:
    code = "import rtcli; r = rtcli.replay(load=50, adaptive=True); print(r.rms)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == str(adaptive_50.rms)


def test_a_run_in_memory_is_the_file_the_command_writes(
    adaptive_50: rtcli.Run, tmp_path: Path
) -> None:
    run = adaptive_50
    k = run.samples
    assert run.t.shape == (k,) and run.e.shape == (k, 3) and not run.diverged
    assert set(run.parameters) == set(rtcli.PARAMETER_NAMES)
    assert 40.0 < run.payload < 55.0  # identified from an empty model's start, kg
    written = run.to_mcap(tmp_path / "run.mcap")
    assert written.read_bytes() == run.to_bytes()
    again = rtcli.read(written)  # the run, its next voltages those the next replay takes
    assert isinstance(again, rtcli.Run)
    assert again.rms == run.rms and again.parameters == run.parameters
    assert again.generation == 1 and again.settings.adaptive and again.settings.load == 50.0
    np.testing.assert_array_equal(again.next.voltage, run.next.voltage)
    assert again.next.parameters == run.next.parameters
    assert again.to_bytes() == run.to_bytes()  # what the file holds, written back the same
    assert rtcli.report(written).document["axes"] == rtcli.report(run).document["axes"]
    with pytest.raises(rtcli.InvalidInputError, match="exists; use force=True"):
        run.to_mcap(written)


def test_generations_continue_where_the_last_replay_ended(tmp_path: Path) -> None:
    runs = rtcli.replays("skew-sine.yaml", generations=3, load=50, adaptive=True)
    assert [r.generation for r in runs] == [1, 2, 3]
    code, _, _ = cli(
        "replay", "skew-sine.yaml", "-o", tmp_path / "gen.mcap", "--load", "50",
        "--adaptive", "--generations", "3",
    )  # fmt: skip
    assert code == 0
    for k, run in enumerate(runs, 1):
        _, report, _ = cli("report", "--json", tmp_path / f"gen-{k}.mcap")
        assert run.rms["turntable"] == json.loads(report)["axes"]["turntable"]["rms"]
    # continuing from a run in memory is continuing from its file
    from_memory = rtcli.replay(runs[0], load=50, adaptive=True)
    from_file = rtcli.replay(tmp_path / "gen-1.mcap", load=50, adaptive=True)
    assert from_memory.rms == from_file.rms == runs[1].rms


def test_errors_are_the_command_lines(tmp_path: Path) -> None:
    with pytest.raises(rtcli.InvalidInputError) as raised:
        rtcli.replay(load=-1)
    assert raised.value.message == "load=-1 kg: expected 0 to 50 kg (the arm's maximum load)"
    code, _, err = cli("replay", "--load", "-1", "-o", tmp_path / "run.mcap")
    assert code == 1
    expected = "Error: --load -1 kg: expected 0 to 50 kg (the arm's maximum load)"
    assert err.splitlines()[0] == expected
    expected = "model_error=2: expected -0.9 to 1.0"
    with pytest.raises(rtcli.InvalidInputError, match=re.escape(expected)):
        rtcli.feedforward(rtcli.skew_sine(), model_error=2.0)
    with pytest.raises(rtcli.InvalidInputError, match=re.escape("missing.mcap: no such file")):
        rtcli.read(tmp_path / "missing.mcap")


def test_feedforward_and_teach_write_what_the_commands_write(tmp_path: Path) -> None:
    path = rtcli.skew_sine("skew-sine.yaml")
    assert path.t[-1] == pytest.approx(7.0) and path.q.shape == (path.t.size, 2)
    voltages = rtcli.feedforward(path, model_error=-0.3)
    cli("trajectory", "skew-sine", "skew-sine.yaml", "-o", tmp_path / "path.mcap")
    cli("feedforward", tmp_path / "path.mcap", "-o", tmp_path / "v.mcap", "--model-error", "-0.3")
    from_file = rtcli.read(tmp_path / "v.mcap")
    assert isinstance(from_file, rtcli.Voltages)
    np.testing.assert_array_equal(voltages.voltage, from_file.voltage)
    assert from_file.model_error == ModelError.uniform(-0.3)

    session = rtcli.teach("operator-four-points.yaml", seed=1)
    assert not session.missed and session.path.kind == "teach"
    cli("teach", "operator-four-points.yaml", "-o", tmp_path / "teach.mcap", "--seed", "1")
    taught = rtcli.read(tmp_path / "teach.mcap")
    assert isinstance(taught, rtcli.NominalPath)
    np.testing.assert_array_equal(taught.q, session.path.q)


def test_plot_is_the_command_lines_figure(adaptive_50: rtcli.Run, tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    fixed = rtcli.replay(load=50)
    figure = rtcli.plot(fixed, adaptive_50)
    assert isinstance(figure, Figure) and len(figure.axes) == 3
    assert isinstance(adaptive_50.plot("parameters"), Figure)
    fixed.to_mcap(tmp_path / "fixed.mcap", command="rtcli replay")
    adaptive_50.to_mcap(tmp_path / "adaptive.mcap")
    cli("plot", tmp_path / "fixed.mcap", tmp_path / "adaptive.mcap", "-o", tmp_path / "cli.svg")
    files = rtcli.plot(tmp_path / "fixed.mcap", tmp_path / "adaptive.mcap")
    rtcli.save_figure(files, tmp_path / "api.svg")
    assert (tmp_path / "api.svg").read_bytes() == (tmp_path / "cli.svg").read_bytes()


def test_compare_in_memory_names_the_runs(adaptive_50: rtcli.Run) -> None:
    fixed = rtcli.replay(load=50)
    comparison = rtcli.compare(fixed, adaptive_50, fail_if_worse=0.0, axes=["turntable"])
    first = comparison.sentences[0]
    assert first.startswith("the run (adaptive, 50 kg, simulation) is "), first
    assert "better on the turntable than the run (fixed gains, 50 kg, simulation)" in first
    assert comparison.passed  # the adaptive run is better on the turntable
    assert not rtcli.compare(adaptive_50, fixed, fail_if_worse=0.0).passed


def test_modes_and_margins_are_the_commands_documents() -> None:
    _, out, _ = cli("model", "modes", "--model", "simulation", "--load", "50", "--json")
    assert rtcli.modes("simulation", load=50).document == json.loads(out)
    _, out, _ = cli("model", "margins", "--load", "50", "--json")
    assert rtcli.margins(load=[50]).document == json.loads(out)


def test_the_example_runs(tmp_path: Path) -> None:
    script = ROOT / "examples" / "adaptive_generations.py"
    figure = tmp_path / "generations.png"
    out = subprocess.run(
        [sys.executable, str(script), str(figure)],
        capture_output=True, text=True, check=True, cwd=tmp_path,
    )  # fmt: skip
    lines = out.stdout.splitlines()
    assert len(lines) == 1 + 2 * 5 + 2  # header, 5 generations at 0 and 50 kg, two sentences
    assert figure.read_bytes().startswith(b"\x89PNG")
    assert "better than the first" in lines[-2]


def test_a_drifting_series_says_so_and_a_growing_run_too() -> None:
    """A law 10× too fast on the Fig. 6 path at 50 kg: its second replay's errors are 18× /
    26× the first's (measured), a drift the series names; the computation delay can be
    set per replay, and is checked against the sample time."""
    runs = rtcli.replays(
        "skew-sine.yaml", generations=2, load=50, adaptive=True, adaptation_scale=10
    )
    assert runs[0].warnings == ()
    (warning,) = runs[1].warnings
    assert (
        warning.startswith("replay 2: the turntable's RMS ") and "the adaptation drifts" in warning
    )
    with pytest.raises(rtcli.ArgumentError) as raised:
        rtcli.replay(computation_delay=0.01)
    assert raised.value.message == (
        "computation_delay=0.01 s: expected 0 to the sample time, 0.007 s"
    )
    assert rtcli.replay(computation_delay=0.0).result.e.shape == (3401, 3)
