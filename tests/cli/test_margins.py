"""`rtcli model margins`: the JSON document, the tables, the messages and exit codes."""

from __future__ import annotations

import json

import pytest

from rtcli.core.control.parameters import GAIN_NAMES
from tests.cli.test_commands import rtcli
from tests.physics import default_profile


def margins_json(*args: str) -> dict:  # type: ignore[type-arg]
    code, out, err = rtcli("model", "margins", "--json", *args)
    assert code == 0 and err == ""
    return json.loads(out)  # type: ignore[no-any-return]


def test_json_holds_every_point_and_every_loop() -> None:
    """By default both stroke ends, 0 and 50 kg; per point each of the six gains with its
    margins, the poles (Hz, damping, axis, |z|) and the turntable's mode."""
    doc = margins_json()
    assert doc["schema"] == "rtcli.margins/2"
    assert (doc["profile"], doc["model"], doc["sample_time"], doc["computation_delay"]) == (
        "rt-robot",
        "simulation",
        0.007,
        0.007,
    )
    pd = default_profile().controller.pd
    assert doc["gains"] == dict(zip(GAIN_NAMES, pd.as_array().tolist(), strict=True))
    assert doc["units"]["kp_arm"] == "V/m" and doc["units"]["kd_turntable"] == "V s/rad"
    assert [(p["x"], p["load"]) for p in doc["points"]] == [
        (-0.27, 0.0),
        (0.365, 0.0),
        (-0.27, 50.0),
        (0.365, 50.0),
    ]
    for point in doc["points"]:
        assert point["stable"] is True and 0.0 < point["spectral_radius"] < 1.0
        assert set(point["loops"]) == set(GAIN_NAMES)
        for loop in point["loops"].values():
            assert set(loop) == {"gain_margin", "lower_gain_margin"}
            assert 2.5 <= loop["gain_margin"] <= 30.0  # measured 2.55 to 23.8
            assert loop["lower_gain_margin"] is None  # none unstable ÷ 100 either
        assert {"rotation", "translation"} == {p["axis"] for p in point["poles"]}
        frequencies = [p["frequency"] for p in point["poles"]]
        assert frequencies == sorted(frequencies)
        assert all(p["magnitude"] < 1.0 and 0.0 < p["damping"] <= 1.0 for p in point["poles"])
        mode = point["turntable_mode"]
        assert mode["axis"] == "rotation" and 0.0 < mode["damping"] < 0.2


def test_points_and_delays_as_asked() -> None:
    """The delay costs margin: at mid-stroke, 20 kg, every gain's margin at the profile's
    one-sample delay is below the one without it (printed beside); half a sample's lies
    between for the proportional gains (not for every derivative gain: kd_rotation_motor
    may grow 7.1× at half a sample against 2.9× without a delay, where the hold's phase lag
    limits it)."""
    late = margins_json("--x", "0", "--load", "20")
    half = margins_json("--x", "0", "--load", "20", "--computation-delay", "0.0035")
    assert [(p["x"], p["load"]) for p in late["points"]] == [(0.0, 20.0)]
    assert half["computation_delay"] == 0.0035
    assert late["without_delay"]["computation_delay"] == 0.0
    (a,), (b,) = late["without_delay"]["points"], late["points"]
    (c,) = half["points"]
    assert half["without_delay"]["points"] == late["without_delay"]["points"]
    for gain in GAIN_NAMES:
        margin = [p["loops"][gain]["gain_margin"] for p in (a, c, b)]
        assert margin[0] > margin[2] and margin[1] > margin[2], (gain, margin)
        if gain.startswith("kp_"):
            assert margin[0] > margin[1], (gain, margin)


def test_without_a_delay_there_is_nothing_beside() -> None:
    doc = margins_json("--x", "0", "--computation-delay", "0")
    assert doc["computation_delay"] == 0.0 and doc["without_delay"] is None


def test_the_json_is_the_analysis_of_the_core() -> None:
    """The command's figures are `rtcli.core.control.margins.analyse`'s at each point."""
    from rtcli.core.control.margins import analyse

    doc = margins_json("--x", "0.1", "--load", "30")
    (point,) = doc["points"]
    analysis = analyse(default_profile(), 0.1, 30.0)
    assert point["spectral_radius"] == analysis.spectral_radius
    for margin in analysis.margins:
        assert point["loops"][margin.gain]["gain_margin"] == margin.upper


def test_tables_name_every_gain_and_point() -> None:
    code, out, err = rtcli("model", "margins", "--load", "50")
    assert code == 0 and err == ""
    assert "Gain margins" in out and "Closed-loop poles" in out
    for gain in GAIN_NAMES:
        assert gain in out
    assert "-0.270 m" in out and "+0.365 m" in out and "50 kg" in out
    assert " 0 kg" not in out
    assert "×" in out and "turntable mode" in out


def test_help_has_an_example() -> None:
    code, out, _ = rtcli("model", "margins", "--help")
    assert code == 0 and "Example:" in out and "rtcli model margins --load 50" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--x", "0.4"), "--x 0.4 m: outside the stroke [-0.27, 0.365] m"),
        (("--load", "51"), "--load 51 kg: expected 0 to 50 kg (the arm's maximum load)"),
        (("--load", "-1"), "--load -1 kg: expected 0 to 50 kg (the arm's maximum load)"),
        (
            ("--computation-delay", "0.01"),
            "--computation-delay 0.01 s: expected 0 to the sample time, 0.007 s",
        ),
    ],
)
def test_bad_values_exit_1_with_one_error_line(args: tuple[str, ...], message: str) -> None:
    code, out, err = rtcli("model", "margins", *args)
    assert code == 1 and out == ""
    assert err == f"Error: {message}\n"


def test_a_malformed_number_is_a_usage_error() -> None:
    for text in ("far", "nan"):  # not a number, not a finite one: the command line's
        code, _, err = rtcli("model", "margins", "--x", text)
        assert code == 2 and "--x" in err
