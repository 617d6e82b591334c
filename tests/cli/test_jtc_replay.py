"""`rtcli replay --controller jtc`: the exported goal under a joint_trajectory_controller,
learnt between runs; the messages of its misuse."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.cli.test_commands import rtcli


def test_a_jtc_run_is_reported_as_one(tmp_path: Path) -> None:
    out = tmp_path / "jtc.mcap"
    code, stdout, err = rtcli("replay", "skew-sine.yaml", "--controller", "jtc", "-o", out, "-q")
    assert (code, err) == (0, "")
    assert stdout.startswith(f"{out}: 1002 samples, RMS error turntable ")
    assert "the adaptation's parameter" in stdout
    code, text, _ = rtcli("report", out, "--json")
    doc = json.loads(text)
    assert doc["label"] == "jtc, learnt off-line, 0 kg, simulation"
    assert doc["parameters"]["learnt"] == "off-line"
    assert (doc["settings"]["controller"], doc["settings"]["update_rate"]) == ("jtc", 143)
    assert (doc["settings"]["effort"], doc["settings"]["turntable_state"]) == ("voltage", "motor")


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--controller", "jtc", "--adaptive"], 1,
         "Error: --adaptive: a joint_trajectory_controller's gains are fixed within a run "
         "(under the jtc controller each run's table is learnt off-line from it)"),
        (["--update-rate", "100"], 1,
         "Error: --update-rate 100: applies to the jtc controller only"),
        (["--effort", "current"], 1, "Error: --effort current: applies to the jtc controller only"),
        (["--controller", "jtc", "--update-rate", "0"], 1,
         "Error: --update-rate 0 Hz: expected 1 to 10,000 Hz"),
        (["--controller", "jtc", "--effort", "amps"], 2,
         "Error: Invalid value for '--effort': 'amps' is not one of voltage, current, torque"),
    ],
)  # fmt: skip
def test_misuse_is_one_line(tmp_path: Path, args: list[str], code: int, message: str) -> None:
    result = rtcli("replay", "-o", tmp_path / "x.mcap", *args)
    assert result[0] == code
    assert result[2].splitlines()[0] == message
    assert not (tmp_path / "x.mcap").exists()
