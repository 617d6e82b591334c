"""The Python API speaks Python (issue 20, rule 7): arguments checked at its boundary (a
bool is a bool, a number a real number and not a bool, a path a str or an os.PathLike),
each refusal an `RtcliError` naming the argument, in the caller's words."""

from __future__ import annotations

import inspect
import re
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import rtcli
from rtcli.cli.app import app


class Bogus:
    """An argument of no type any function takes."""


OTHER_OWNERS = {"sweep", "write"}
"""Public functions whose arguments another change checks (the sweep's executors and the
output contract)."""


@pytest.fixture(scope="module")
def run_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("arguments") / "run.mcap"
    rtcli.replay("skew-sine.yaml", load=50, adaptive=True).to_mcap(path)
    return path


def _required(f: Any, skip: str, run_file: Path) -> tuple[list[Any], dict[str, Any]]:
    """Valid values for `f`'s required arguments other than `skip`."""
    from matplotlib.figure import Figure

    from rtcli.api.study import Study

    valid = {"study": Study((), (), {}, {}), "figure": Figure(), "result": None, "generations": 1,
             "output": run_file.with_suffix(".png"), "folder": run_file.parent / "st"}  # fmt: skip
    args, kwargs = [], {}
    for p in inspect.signature(f).parameters.values():
        if p.name == skip or p.default is not p.empty or p.kind is p.VAR_POSITIONAL:
            continue
        value = valid.get(p.name, run_file)
        if p.kind is p.KEYWORD_ONLY:
            kwargs[p.name] = value
        else:
            args.append(value)
    return args, kwargs


def _cases() -> list[tuple[str, str]]:
    out = []
    for name in sorted(rtcli.__all__):
        f = getattr(rtcli, name)
        if inspect.isfunction(f) and name not in OTHER_OWNERS:
            out += [(name, p) for p in inspect.signature(f).parameters]
    return out


@pytest.mark.parametrize(("function", "argument"), _cases())
def test_every_argument_of_a_wrong_type_is_refused_by_name(
    function: str, argument: str, run_file: Path
) -> None:
    f = getattr(rtcli, function)
    parameter = inspect.signature(f).parameters[argument]
    args, kwargs = _required(f, argument, run_file)
    if parameter.kind is parameter.VAR_POSITIONAL:
        args += [Bogus()]
    elif parameter.kind is parameter.KEYWORD_ONLY or parameter.default is not parameter.empty:
        kwargs[argument] = Bogus()
    else:
        position = list(inspect.signature(f).parameters).index(argument)
        args.insert(position, Bogus())
    with pytest.raises(rtcli.ArgumentTypeError) as raised:
        f(*args, **kwargs)
    assert raised.value.argument == argument, raised.value.message
    assert isinstance(raised.value, TypeError) and raised.value.message.startswith(argument)


def test_a_string_is_not_a_yes() -> None:
    with pytest.raises(rtcli.RtcliError) as raised:
        rtcli.replay(adaptive="no")  # type: ignore[arg-type]
    assert raised.value.argument == "adaptive"
    assert raised.value.message == "adaptive='no': expected True or False, got str"
    for value in (1, 0, None, "yes"):
        with pytest.raises(rtcli.ArgumentTypeError, match=r"^adaptive="):
            rtcli.replay(adaptive=value)  # type: ignore[arg-type]


def test_a_bool_is_no_number() -> None:
    with pytest.raises(rtcli.ArgumentTypeError, match=re.escape("load=True: expected a number")):
        rtcli.replay(load=True)
    with pytest.raises(rtcli.ArgumentTypeError, match=re.escape("generations=True: expected an")):
        rtcli.replay(generations=True)
    with pytest.raises(rtcli.ArgumentTypeError, match=r"^seed=False"):
        rtcli.replays(generations=1, seed=False)
    with pytest.raises(rtcli.ArgumentTypeError, match=r"^load='5'"):
        rtcli.replay(load="5")  # type: ignore[arg-type]
    with pytest.raises(rtcli.ArgumentError, match=r"^load=nan kg: expected a finite number"):
        rtcli.replay(load=float("nan"))
    with pytest.raises(rtcli.ArgumentTypeError, match=r"^update_every=2.0: expected an integer"):
        rtcli.replay(update_every=2.0)  # type: ignore[arg-type]


def test_real_numbers_of_any_kind_are_numbers() -> None:
    base = rtcli.replay("skew-sine.yaml", load=20)
    for load in (np.float64(20.0), np.int64(20), Fraction(20), 20):
        assert rtcli.replay("skew-sine.yaml", load=load).rms == base.rms  # type: ignore[arg-type]
    assert (
        rtcli.replay("skew-sine.yaml", adaptive=np.bool_(False)).rms
        == rtcli.replay("skew-sine.yaml").rms
    )


def test_paths_are_str_or_pathlike(run_file: Path) -> None:
    class Named:  # an os.PathLike of the standard's protocol
        def __fspath__(self) -> str:
            return str(run_file)

    assert rtcli.read(str(run_file)).rms == rtcli.read(Named()).rms  # type: ignore[union-attr]
    with pytest.raises(rtcli.ArgumentTypeError, match=r"^file=b'run.mcap': expected a path"):
        rtcli.read(b"run.mcap")  # type: ignore[arg-type]
    with pytest.raises(rtcli.ArgumentError, match=r"^file='': an empty path names no file"):
        rtcli.read("")


def test_errors_speak_python_and_the_command_line_its_own_words(
    run_file: Path, tmp_path: Path
) -> None:
    run = rtcli.read(run_file)
    assert isinstance(run, rtcli.Run)
    with pytest.raises(rtcli.InvalidInputError) as raised:
        run.to_mcap(run_file)
    assert raised.value.message == f"{run_file}: exists; use force=True to overwrite"
    assert "--" not in f"{raised.value.message} {raised.value.hint}"
    with pytest.raises(rtcli.ArgumentError) as raised:
        rtcli.replay(load=60)
    assert raised.value.message == "load=60 kg: expected 0 to 50 kg (the arm's maximum load)"
    result = CliRunner().invoke(app, ["replay", "--load", "60", "-o", str(tmp_path / "r.mcap")])
    assert result.exit_code == 1
    assert result.stderr == "Error: --load 60 kg: expected 0 to 50 kg (the arm's maximum load)\n"
    result = CliRunner().invoke(app, ["replay", "skew-sine.yaml", "-o", str(run_file)])
    assert result.stderr.splitlines()[0] == f"Error: {run_file}: exists; use --force to overwrite"


def test_names_as_the_command_lines(run_file: Path) -> None:
    fifth = rtcli.replay("skew-sine.yaml", generations=5, load=50, adaptive=True)
    series = rtcli.replays("skew-sine.yaml", generations=5, load=50, adaptive=True)
    assert fifth.generation == 5 and fifth.rms == series[-1].rms
    fixed = rtcli.replay("skew-sine.yaml", load=50)
    by_axis = rtcli.compare(fixed, run_file, fail_if_worse=0.0, axis="arm")
    by_axes = rtcli.compare(fixed, run_file, fail_if_worse=0.0, axes=["arm"])
    assert by_axis.checks == by_axes.checks and by_axis.axes == ("arm",)
    with pytest.raises(rtcli.ArgumentError, match=r"^axis='arm': give either this or axes"):
        rtcli.compare(fixed, run_file, axis="arm", axes=["arm"])
    with pytest.raises(rtcli.ArgumentError, match=r"^axis='elbow': unknown axis"):
        rtcli.compare(fixed, run_file, axis="elbow")


COMMAND_NAMES = {
    "compare runs": (rtcli.compare, {"json_output", "base", "others", "files"}),
    "report": (rtcli.report, {"json_output", "file"}),
    "replay": (rtcli.replay, {"output", "force", "quiet"}),
    "feedforward": (rtcli.feedforward, {"output", "force", "trajectory"}),
    "teach": (rtcli.teach, {"output", "force"}),
    "model modes": (rtcli.modes, {"as_json"}),
    "model margins": (rtcli.margins, {"as_json"}),
    "plot": (rtcli.plot, {"output", "force", "files"}),
}
"""Command → its API function and the options it has that the function has not (files,
output, printing): every other option is one of the function's keywords, by its name."""


@pytest.mark.parametrize("command", sorted(COMMAND_NAMES))
def test_every_option_of_a_command_is_a_keyword_of_its_function(command: str) -> None:
    import typer.main

    function, extra = COMMAND_NAMES[command]
    group = typer.main.get_command(app)
    click = group
    for word in command.split():
        click = click.commands[word]  # type: ignore[attr-defined]
    options = {p.name for p in click.params} - extra
    keywords = set(inspect.signature(function).parameters)
    assert options <= keywords, sorted(options - keywords)


def test_shipped_names_resolve_as_on_the_command_line() -> None:
    voltages = rtcli.feedforward("four-waves.yaml")
    assert voltages.path.trajectory.waves.shape[0] == 4
    assert rtcli.feedforward("skew-sine").path.trajectory.waves.shape[0] == 1
    with pytest.raises(rtcli.InvalidInputError, match="this is a shipped sweep spec, not a traj"):
        rtcli.feedforward("load-model-error.yaml")


def test_reading_a_run_file_gives_the_run(run_file: Path) -> None:
    run = rtcli.read(run_file)
    assert isinstance(run, rtcli.Run)
    assert run.settings.load == 50.0 and run.settings.adaptive and run.generation == 1
    assert np.isnan(run.result.q_true).all()  # a file holds what the encoders saw, not this
    report = rtcli.report(run_file)
    assert report.rms == run.rms and report.max_abs == run.max_abs
    assert report.per_wave == run.per_wave
    again = rtcli.replay(run, load=50, adaptive=True)
    assert again.generation == 2
