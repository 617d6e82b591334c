"""`rtcli compare runs`: ratios to the base, the settings that differ, warnings, the gate."""

from __future__ import annotations

import json
from typing import Any

import pytest

from tests.cli.report_fixtures import Made, invoke, made

__all__ = ["made"]  # the session fixture


def compare_json(*args: Any) -> tuple[dict[str, Any], str]:
    result = invoke("compare", "runs", *args, "--json")
    assert result.exit_code == 0, result.output
    document: dict[str, Any] = json.loads(result.stdout)
    return document, result.stderr


def rms(doc: dict[str, Any], run: int, axis: str) -> float:
    value: float = doc["runs"][run]["axes"][axis]["rms"]
    return value


def test_ratios_to_the_base(made: Made) -> None:
    doc, stderr = compare_json(made.loaded, made.adaptive, made.fixed)
    assert doc["schema"] == "rtcli.compare/1"
    assert doc["base"] == str(made.loaded)
    assert [r["file"] for r in doc["runs"]] == [
        str(made.loaded),
        str(made.adaptive),
        str(made.fixed),
    ]
    assert stderr == ""  # same path, same profile: no warning
    for i in range(3):
        for axis in ("turntable", "arm", "rotation_motor"):
            ratio = doc["runs"][i]["ratio_to_base"][axis]
            assert ratio["rms"] == pytest.approx(rms(doc, i, axis) / rms(doc, 0, axis), rel=1e-12)
            max_abs = (
                doc["runs"][i]["axes"][axis]["max_abs"] / doc["runs"][0]["axes"][axis]["max_abs"]
            )
            assert ratio["max_abs"] == pytest.approx(max_abs, rel=1e-12)
            assert set(ratio) == {"rms", "max_abs", "p95", "last_wave_rms"}
    assert doc["runs"][0]["ratio_to_base"]["arm"]["rms"] == 1.0
    # adaptive control is better on the arm under a 50 kg load (the paper's point; its
    # factors are held by tests/core/study/test_paper_study.py)
    factor = rms(doc, 0, "arm") / rms(doc, 1, "arm")
    assert factor > 2.0
    sentence = (
        f"RA.mcap (adaptive, 50 kg, simulation) is {factor:.2g}× better on the arm than "
        f"RL.mcap (RMS {rms(doc, 1, 'arm'):.2e} m vs {rms(doc, 0, 'arm'):.2e} m)"
    )
    assert sentence in doc["sentences"]


def test_differing_settings_listed(made: Made) -> None:
    doc, _ = compare_json(made.loaded, made.adaptive, made.fixed)
    assert doc["differing_settings"] == {
        "load": [50.0, 50.0, 0.0],
        "adaptive": [False, True, False],
    }
    result = invoke("compare", "runs", made.loaded, made.adaptive, made.fixed)
    assert result.exit_code == 0, result.output
    assert "Settings that differ" in result.stdout
    assert "RA.mcap (adaptive, 50 kg, simulation) is" in result.stdout
    assert f"  base  {made.loaded.name}  " in result.stdout


def test_same_run_twice_is_about_the_same(made: Made) -> None:
    doc, _ = compare_json(made.fixed, made.fixed)
    assert doc["differing_settings"] == {}
    assert doc["sentences"][1].startswith(
        "R.mcap (fixed gains, 0 kg, simulation) is about the same on the arm as R.mcap"
    )


def test_fail_if_worse_passes_exit_0(made: Made) -> None:
    result = invoke("compare", "runs", made.fixed, made.fixed, "--fail-if-worse", "0")
    assert result.exit_code == 0, result.output
    lines = result.stderr.splitlines()
    assert len(lines) == 3
    assert all("(+0.0 %) within --fail-if-worse 0 %" in line for line in lines)


def test_fail_if_worse_fails_exit_4(made: Made) -> None:
    doc, _ = compare_json(made.adaptive, made.loaded)
    worse = (rms(doc, 1, "arm") / rms(doc, 0, "arm") - 1) * 100
    result = invoke(
        "compare", "runs", made.adaptive, made.loaded, "--fail-if-worse", "5", "--axis", "arm"
    )
    assert result.exit_code == 4
    assert result.stderr.splitlines() == [
        f"{made.loaded}: arm RMS {rms(doc, 1, 'arm'):.3g} m vs base {rms(doc, 0, 'arm'):.3g} m "
        f"(+{worse:.1f} %) exceeds --fail-if-worse 5 %",
        "Error: 1 of 1 comparisons are more than 5 % worse than the base",
    ]


def test_fail_if_worse_only_on_the_axes_asked(made: Made) -> None:
    # at 50 kg the fixed-gain run is far worse than the adaptive one on turntable and arm
    better = ("compare", "runs", made.loaded, made.adaptive, "--fail-if-worse", "5")
    assert invoke(*better, "--axis", "arm", "--axis", "turntable").exit_code == 0
    worse = ("compare", "runs", made.adaptive, made.loaded, "--fail-if-worse", "5")
    only_arm = invoke(*worse, "--axis", "arm", "--json")
    assert only_arm.exit_code == 4
    checks = json.loads(only_arm.stdout)["checks"]
    assert [c["passed"] for c in checks] == [False]
    assert "arm RMS" in checks[0]["message"]
    assert len(json.loads(invoke(*worse, "--json").stdout)["checks"]) == 3


def test_other_path_and_profile_are_compared_with_warnings(made: Made) -> None:
    doc, stderr = compare_json(made.fixed, made.four_waves, made.other_profile)
    assert stderr.splitlines() == [
        f"Warning: {made.four_waves} follows another path than the base {made.fixed} "
        "(its /trajectory differs); the figures are compared anyway",
        f"Warning: {made.other_profile} was run with another profile ('rt-robot', "
        f"{doc['runs'][2]['settings']['profile_digest'][:19]}…) than the base ('rt-robot', "
        f"{doc['runs'][0]['settings']['profile_digest'][:19]}…); compared anyway",
    ]
    assert doc["warnings"] == [line.removeprefix("Warning: ") for line in stderr.splitlines()]
    assert len(doc["runs"]) == 3


def test_a_file_that_is_not_a_run_exit_1(made: Made) -> None:
    result = invoke("compare", "runs", made.fixed, made.voltages)
    assert result.exit_code == 1
    assert result.stderr.splitlines()[0] == (
        f"Error: {made.voltages}: a voltages file, not a run; compare runs takes run files"
    )


def test_unknown_axis_exit_2(made: Made) -> None:
    result = invoke(
        "compare", "runs", made.fixed, made.fixed, "--fail-if-worse", "1", "--axis", "x"
    )
    assert result.exit_code == 2
    assert result.stderr.splitlines()[0] == (
        "Error: --axis 'x': unknown axis; known axes: turntable, arm, rotation_motor"
    )


def test_needs_two_runs(made: Made) -> None:
    assert invoke("compare", "runs", made.fixed).exit_code == 2
