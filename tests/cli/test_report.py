"""`rtcli report`: figures against an independent reader (rosbags), the gates' exit codes
and messages, and every kind of file."""

# mypy: disable-error-code="no-untyped-call"
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose

from rtcli.api.reports import Threshold, check_thresholds
from rtcli.cli.report_cmd import finish_checks
from rtcli.core.control.parameters import PARAMETER_NAMES
from rtcli.core.errors import ThresholdError
from rtcli.io.run_summary import load_file, summarize
from tests.cli.report_fixtures import (
    ARM_STROKE,
    SEGMENT,
    TURNTABLE_STROKE,
    WAVE,
    Made,
    invoke,
    made,
)

__all__ = ["made"]  # the session fixture

AXES = ("turntable", "arm", "rotation_motor")


def rosbags_topics(path: Path, *topics: str) -> dict[str, tuple[np.ndarray, list[Any]]]:
    """(log times in s, messages) per topic, read by rosbags from the file's own schemas."""
    from rosbags.highlevel import AnyReader

    got: dict[str, tuple[list[float], list[Any]]] = {t: ([], []) for t in topics}
    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic in topics]
        for connection, timestamp, raw in reader.messages(connections=connections):
            times, messages = got[connection.topic]
            times.append(timestamp / 1e9)
            messages.append(reader.deserialize(raw, connection.msgtype))
    return {k: (np.array(t), m) for k, (t, m) in got.items()}


def report_json(path: Path, *args: str) -> dict[str, Any]:
    result = invoke("report", path, "--json", *args)
    assert result.exit_code == 0, result.output
    document: dict[str, Any] = json.loads(result.stdout)
    return document


@pytest.mark.parametrize("which", ["fixed", "adaptive"])
def test_json_agrees_with_rosbags(made: Made, which: str) -> None:
    path = getattr(made, which)
    doc = report_json(path)
    data = rosbags_topics(path, "/tracking_error", "/motor/voltage", "/control/parameters")
    t, errors = data["/tracking_error"]
    assert doc["samples"] == len(errors) == 1001
    assert doc["spans"] == {"kind": "waves", "times": [list(WAVE)]}
    in_wave = (t >= WAVE[0] - 1e-9) & (t <= WAVE[1] + 1e-9)
    for axis in AXES:
        e = np.array([getattr(m, axis) for m in errors])
        a = doc["axes"][axis]
        assert_allclose(a["rms"], np.sqrt(np.mean(e**2)), rtol=1e-12)
        assert_allclose(a["max_abs"], np.max(np.abs(e)), rtol=1e-15)
        assert a["max_abs_time"] == pytest.approx(t[np.argmax(np.abs(e))], abs=1e-12)
        assert_allclose(a["mean"], np.mean(e), rtol=1e-9, atol=1e-18)
        assert_allclose(a["p95"], np.percentile(np.abs(e), 95), rtol=1e-12)
        wave = np.sqrt(np.mean(e[in_wave] ** 2))
        assert_allclose(a["waves"][0]["rms"], wave, rtol=1e-12)
        assert_allclose(a["last_wave_rms"], wave, rtol=1e-12)
        assert all(isinstance(a[k], float) for k in ("rms", "max_abs", "mean", "p95"))
    _, volts = data["/motor/voltage"]
    for motor, prefix in (("rotation_motor", "rotation"), ("arm_motor", "arm")):
        applied = np.array([getattr(m, f"{prefix}_applied") for m in volts])
        command = np.array([getattr(m, f"{prefix}_command") for m in volts])
        effort = doc["effort"][motor]
        assert_allclose(effort["rms"], np.sqrt(np.mean(applied**2)), rtol=1e-12)
        assert_allclose(effort["peak"], np.max(np.abs(applied)), rtol=1e-15)
        assert effort["saturated_share"] == pytest.approx(np.mean(applied != command))
        assert effort["limit"] == 120.0
    _, params = data["/control/parameters"]
    values = doc["parameters"]["values"]
    assert doc["parameters"]["updates"] == len(params) - 1
    assert doc["parameters"]["adapted"] is (which == "adaptive")
    for name in PARAMETER_NAMES:
        first, last = getattr(params[0], name), getattr(params[-1], name)
        assert values[name]["initial"] == first
        assert values[name]["final"] == last
        assert values[name]["change"] == pytest.approx(last - first, abs=1e-15)
    if which == "adaptive":
        assert doc["parameters"]["largest_relative_change"] > 0.0
        assert doc["settings"]["adaptive"] is True
        assert doc["settings"]["load"] == 50.0
    else:
        assert doc["parameters"]["largest_relative_change"] == 0.0


def test_settings_of_a_run(made: Made) -> None:
    doc = report_json(made.adaptive)
    assert doc["schema"] == "rtcli.report/2"
    assert doc["kind"] == "run"
    assert doc["label"] == "adaptive, 50 kg, simulation"
    assert doc["checks"] == []
    settings = doc["settings"]
    assert settings["profile"] == "rt-robot"
    assert settings["profile_digest"].startswith("sha256:")
    expected = {
        "model_error": 0.0,
        "model_load": 0.0,
        "load": 50.0,
        "plant": "simulation",
        "feedforward": True,
        "adaptive": True,
        "update_every": 1,
        "adaptation_scale": 1.0,
        "seed": 0,
        "generation": 1,
        "diverged": False,
        "diverged_time": None,
        "diverged_axis": None,
        "diverged_reason": None,
    }
    assert {k: settings[k] for k in expected} == expected


def test_four_waves_have_four_wave_figures(made: Made) -> None:
    doc = report_json(made.four_waves)
    assert doc["spans"]["kind"] == "waves"
    waves = doc["axes"]["arm"]["waves"]
    assert len(waves) == 4
    assert doc["axes"]["arm"]["last_wave_rms"] == waves[-1]["rms"]
    assert all(w["rms"] > 0.0 for w in waves)


def _figure(made: Made, axis: str, key: str) -> float:
    value: float = report_json(made.fixed)["axes"][axis][key]
    return value


def test_gate_holds_exit_0(made: Made) -> None:
    rms = _figure(made, "arm", "rms")
    result = invoke("report", made.fixed, "--json", "--max-rms", f"arm={rms * 2}")
    assert result.exit_code == 0, result.output
    assert result.stderr == f"arm: RMS {rms:.2e} m within --max-rms {rms * 2:.2e} m\n"
    check = json.loads(result.stdout)["checks"][0]
    assert check["passed"] is True
    assert (check["axis"], check["figure"], check["limit"]) == ("arm", "rms", rms * 2)


def test_gate_fails_exit_4_with_the_figures(made: Made) -> None:
    rms = _figure(made, "arm", "rms")
    peak = _figure(made, "turntable", "max_abs")
    result = invoke(
        "report", made.fixed, "--max-rms", "arm=1e-9", "--max-abs", f"turntable={peak * 2}"
    )
    assert result.exit_code == 4
    assert result.stderr.splitlines() == [
        f"arm: RMS {rms:.2e} m exceeds --max-rms 1.00e-09 m",
        f"turntable: max |e| {peak:.2e} rad within --max-abs {peak * 2:.2e} rad",
        "Error: 1 of 2 thresholds failed",
    ]
    assert "Tracking error" in result.stdout  # the report is printed all the same


def test_gate_max_abs_fails(made: Made) -> None:
    peak = _figure(made, "rotation_motor", "max_abs")
    result = invoke("report", made.fixed, "--json", "--max-abs", "rotation_motor=1e-6")
    assert result.exit_code == 4
    assert result.stderr.splitlines() == [
        f"rotation_motor: max |e| {peak:.2e} rad exceeds --max-abs 1.00e-06 rad",
        "Error: 1 of 1 thresholds failed",
    ]
    assert json.loads(result.stdout)["checks"][0]["passed"] is False


def test_figures_close_to_the_limit_get_more_digits(made: Made) -> None:
    rms = _figure(made, "arm", "rms")
    limit = rms * (1 - 1e-5)  # a hair below: the same to 3 digits
    result = invoke("report", made.fixed, "--json", "--max-rms", f"arm={limit!r}")
    assert result.exit_code == 4
    first = result.stderr.splitlines()[0]
    shown, allowed = first.split(" ")[2], first.split(" ")[6]
    assert shown != allowed and float(shown) > float(allowed)


@pytest.mark.parametrize(
    ("option", "code", "message"),
    [
        (
            "elbow=1e-4",
            2,
            "Error: --max-rms 'elbow=1e-4': unknown axis 'elbow'; "
            "known axes: turntable, arm, rotation_motor",
        ),
        ("arm", 2, "Error: --max-rms 'arm': expected AXIS=VALUE, e.g. --max-rms arm=2e-4"),
        ("arm=", 2, "Error: --max-rms 'arm=': expected AXIS=VALUE, e.g. --max-rms arm=2e-4"),
        ("arm=small", 2, "Error: --max-rms 'arm=small': 'small' is not a number"),
        ("arm=nan", 2, "Error: --max-rms 'arm=nan': 'nan' is not a finite number"),
        ("arm=-1", 1, "Error: --max-rms 'arm=-1': expected a limit >= 0 m"),  # read, unusable
    ],
)
def test_bad_gate_is_a_usage_error(made: Made, option: str, code: int, message: str) -> None:
    result = invoke("report", made.fixed, "--max-rms", option)
    assert result.exit_code == code
    assert result.stderr.splitlines()[0] == message
    assert result.stdout == ""


def test_gate_on_a_file_without_errors_exit_1(made: Made) -> None:
    result = invoke("report", made.trajectory, "--max-rms", "arm=1")
    assert result.exit_code == 1
    assert result.stderr.splitlines()[0] == (
        f"Error: {made.trajectory}: a trajectory file holds no tracking error; "
        "--max-rms and --max-abs need a run file"
    )


def test_a_diverged_run_fails_every_gate(made: Made, capsys: pytest.CaptureFixture[str]) -> None:
    summary = summarize(load_file(made.fixed))
    diverged = replace(
        summary, settings={**summary.settings, "diverged": True, "diverged_time": 1.5}
    )
    checks = check_thresholds(diverged, [Threshold("--max-rms", "arm", 1.0)])
    assert [c.passed for c in checks] == [False]
    # the figure is within the limit, but the gate fails, and the line says so
    assert checks[0].message.startswith("arm: RMS ")
    assert checks[0].message.endswith(" within --max-rms 1.00e+00 m but fails: the run diverged")
    with pytest.raises(ThresholdError, match=r"^1 of 1 thresholds failed \(the run diverged\)$"):
        finish_checks(diverged, checks)
    assert "the run diverged at t = 1.500 s; no gate holds on it" in capsys.readouterr().err


def test_trajectory_file_reports_its_path(made: Made) -> None:
    doc = report_json(made.trajectory)
    assert doc["kind"] == "trajectory"
    assert doc["axes"] == {} and doc["effort"] is None and doc["parameters"] is None
    assert doc["measured"] is None and doc["force_sensor"] is None
    for joint, stroke in (("turntable", TURNTABLE_STROKE), ("arm", ARM_STROKE)):
        p = doc["path"][joint]
        assert p["stroke"] == pytest.approx(stroke, abs=1e-12)
        assert p["max"] - p["min"] == pytest.approx(stroke, abs=1e-12)
        assert p["peak_speed"] == pytest.approx(2 * stroke / SEGMENT, rel=1e-9)
        assert p["peak_acceleration"] == pytest.approx(2 * math.pi * stroke / SEGMENT**2, rel=1e-3)
    table = invoke("report", made.trajectory)
    assert table.exit_code == 0
    assert "Desired path" in table.stdout and "stroke" in table.stdout


def test_voltages_file_reports_its_peak_stored_voltage(made: Made) -> None:
    doc = report_json(made.voltages)
    assert doc["kind"] == "voltages"
    (_, stored) = rosbags_topics(made.voltages, "/stored_voltage")["/stored_voltage"]
    for motor, prefix in (("rotation_motor", "rotation"), ("arm_motor", "arm")):
        peak = max(abs(getattr(m, f"{prefix}_feedforward")) for m in stored)
        assert doc["stored_voltage"][motor] == {"peak": peak, "limit": 120.0}
    assert doc["parameters"]["updates"] == 0
    assert doc["settings"]["model_error"] == 0.0
    assert doc["path"]["arm"]["stroke"] == pytest.approx(ARM_STROKE)


def test_teach_file_reports_path_and_measured(made: Made) -> None:
    doc = report_json(made.teach)
    assert doc["kind"] == "teach"
    assert doc["path"]["arm"]["stroke"] == pytest.approx(ARM_STROKE)
    assert doc["measured"]["arm"]["stroke"] == pytest.approx(ARM_STROKE * 0.5)
    assert doc["measured"]["turntable"]["stroke"] == pytest.approx(TURNTABLE_STROKE)
    assert doc["settings"]["seed"] == 3
    # the default profile's sensor is 3-D: it measures no moments (see test_first_hour)
    assert doc["force_sensor"] == {"peak_force": 5.0, "peak_torque": None}
    out = invoke("report", made.teach).stdout
    assert "force sensor: peak |F| 5 N, a 3-D sensor: no moments measured" in out


def test_terminal_tables(made: Made) -> None:
    result = invoke("report", made.adaptive)
    assert result.exit_code == 0, result.output
    out = result.stdout
    for text in (
        "adaptive, 50 kg, simulation",
        "Tracking error",
        "turntable (rad)",
        "arm (m)",
        "rotation_motor (rad)",
        "wave 1 RMS",
        "Control effort",
        "Adapted control parameters",
        "kp_arm",
        "Settings",
    ):
        assert text in out
    fixed = invoke("report", made.fixed).stdout
    assert "control parameters: fixed (not adapted)" in fixed
    assert "Adapted control parameters" not in fixed


def test_not_an_mcap_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    result = invoke("report", bad)
    assert result.exit_code == 1
    assert result.stderr.startswith(f"Error: {bad}")


def test_the_report_holds_the_true_error_beside_the_encoders_and_their_floor(made: Made) -> None:
    """Per axis what the encoders show, the simulation's true error and the floor a perfect
    tracker would show (the encoders' quantization of q_d: ≈ resolution / √12, the arm's
    1e-5 m steps → 2.9e-6 m on a path that moves many steps; measured 2.47e-6 m)."""
    doc = report_json(made.fixed)
    for axis in ("turntable", "arm", "rotation_motor"):
        entry = doc["axes"][axis]
        assert set(entry["true"]) >= {"rms", "max_abs", "mean", "p95", "waves"}
        assert entry["floor"] > 0.0
        # far from the floor the two errors agree to a few per cent
        assert entry["true"]["rms"] == pytest.approx(entry["rms"], rel=0.05)
    assert doc["axes"]["arm"]["floor"] == pytest.approx(2.47e-6, rel=0.25)
    assert doc["error"] == "measured"


def test_a_gate_on_the_true_error_says_so(made: Made) -> None:
    true_rms = report_json(made.fixed)["axes"]["arm"]["true"]["rms"]
    result = invoke(
        "report", made.fixed, "--json", "--error", "true", "--max-rms", f"arm={true_rms / 2!r}"
    )
    assert result.exit_code == 4
    doc = json.loads(result.stdout)
    assert doc["error"] == "true" and doc["checks"][0]["value"] == true_rms
    assert result.stderr.splitlines()[0].startswith("arm: true RMS ")


def test_a_recording_without_the_true_error_cannot_be_judged_on_it(made: Made) -> None:
    import dataclasses

    from rtcli.core.errors import InvalidInputError
    from rtcli.io.run_summary import load_file, summarize

    summary = dataclasses.replace(summarize(load_file(made.fixed)), true_errors=None)
    with pytest.raises(InvalidInputError) as raised:
        summary.judged_on("true")
    assert raised.value.message.endswith("holds no true tracking error (it is not a simulated "
                                          "run, or was written before rtcli 0.4); only what the "
                                          "encoders showed")  # fmt: skip
    assert summary.judged_on("measured") is summary


def test_the_payload_is_identified_from_the_arm_motor_beside_the_adaptations_parameter(
    made: Made,
) -> None:
    """The fixture's adaptive run at 50 kg, the skew-sine path, exact model: identified
    48.7 ± 2.4 kg (measured), while the adaptation's parameter, one replay from zero, is at
    31.5 kg and says so."""
    doc = report_json(made.adaptive)["payload"]
    assert doc["identified"] == pytest.approx(48.7, rel=0.25 * 2.4 / 48.7)
    assert doc["uncertainty"] == pytest.approx(2.4, rel=0.25)
    assert doc["identified_from"] == "the arm motor's voltage along the path"
    assert (doc["reason"], doc["agrees"]) == (None, False)
    assert doc["adapted"] == pytest.approx(31.5, rel=0.25)
    text = " ".join(invoke("report", made.adaptive).stdout.split())
    assert (
        f"payload: {doc['identified']:.1f} ± {doc['uncertainty']:.1f} kg, identified from the "
        f"arm motor's voltage; the adaptation's parameter, {doc['adapted']:.1f} kg, does not: "
        "it is still settling (replay again), or the control model is off in what the "
        "adaptation takes for payload (the gear train's stiffness, most likely); either way "
        "the parameter is no measurement"
    ) in text


def test_a_fixed_gain_run_identifies_its_payload_too(made: Made) -> None:
    loaded, empty = report_json(made.loaded)["payload"], report_json(made.fixed)["payload"]
    assert abs(loaded["identified"] - 50.0) <= 2.5 * loaded["uncertainty"]
    assert abs(empty["identified"]) <= 2.5 * empty["uncertainty"]
    assert loaded["adapted"] is None and loaded["agrees"] is None
