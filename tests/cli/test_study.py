"""`rtcli study paper`: the claims beside the paper's words, its figures and its runs, and
`--check` failing on exactly the claims that do not reproduce (see README, "The paper's
claims")."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from rtcli.cli.app import app

NOT_REPRODUCED = ["2.fig6.first", "2.fig6.settled", "2.four_waves.first", "7.fig6", "7.four_waves"]
"""The arm's 6× of claim 2 on a first run, and the 3e-6 m of claim 7: measured, not met."""


def test_the_study_writes_everything_and_check_names_what_does_not_hold(tmp_path: Path) -> None:
    folder = tmp_path / "study"
    result = CliRunner().invoke(app, ["study", "paper", "-o", str(folder), "--check", "-q"])
    assert result.exit_code == 4, result.output
    assert result.stderr.splitlines() == [
        f"Error: 5 of 23 claims do not hold: {', '.join(NOT_REPRODUCED)}",
        f"Hint: {folder / 'claims.md'} has the figures",
    ]
    assert result.stdout.splitlines()[-1] == (
        f"{folder}: 18 of 23 claims hold; claims.md, claims.json, 6 figures, 7 runs"
    )
    document = json.loads((folder / "claims.json").read_text())
    assert document["schema"] == "rtcli.study/1" and document["holds"] is False
    assert [c["key"] for c in document["claims"] if not c["holds"]] == NOT_REPRODUCED
    markdown = (folder / "claims.md").read_text()
    assert (
        "18 of 23 hold." in markdown
        and "| 2 | 50 kg, four-wave path, first run | **no** |" in markdown
    )
    for stem in ("fig6", "fig7", "fig8", "fig9", "fig10", "fig11"):
        assert (folder / f"{stem}.png").read_bytes().startswith(b"\x89PNG")
    runs = sorted(p.name for p in (folder / "runs").iterdir())
    assert len(runs) == 7 and "four-waves-adaptive.mcap" in runs
    again = CliRunner().invoke(app, ["study", "paper", "-o", str(folder), "-q"])
    assert again.exit_code == 1 and "exists" in again.stderr.splitlines()[0]
