"""Tables on an 80-column terminal: names whole, ratios readable, keys unbroken, the
figures a user asked for first."""

from __future__ import annotations

import io
import re
from pathlib import Path

from rich.console import Console
from typer.testing import CliRunner

from rtcli.api.reports import differing_settings, ratios_to_base, sentence, times
from rtcli.cli.app import app
from rtcli.cli.render import parameter_rows
from rtcli.cli.report_render import print_comparison
from rtcli.io.profile_yaml import load_profile
from rtcli.io.run_summary import load_file, summarize
from tests.cli.report_fixtures import Made, made

__all__ = ["made"]  # the session fixture


def test_ratios_read_as_numbers() -> None:
    assert [times(r) for r in (0.386, 1.0, 6.3, 150.0, 1234.5)] == [
        "0.386",
        "1",
        "6.3",
        "150",
        "1234",
    ]
    assert times(157.0, 2) == "157" and times(6.34, 2) == "6.3"
    assert times(float("nan")) == "-" and times(float("inf")) == "∞"


def test_compare_keeps_every_file_name_whole_at_80_columns(made: Made, tmp_path: Path) -> None:
    long_name = tmp_path / "adaptive-run-replayed-twice.mcap"
    long_name.write_bytes(made.adaptive.read_bytes())
    files = [load_file(p) for p in (made.fixed, made.loaded, long_name)]
    summaries = [summarize(d) for d in files]
    ratios = ratios_to_base(summaries)
    buffer = io.StringIO()
    print_comparison(
        summaries, ratios, differing_settings(summaries), [], Console(file=buffer, width=80)
    )
    text = buffer.getvalue()
    assert "…" not in text
    header = next(line for line in text.splitlines() if line.lstrip().startswith("axis"))
    assert header.split() == ["axis", "figure", "base", "#1", "#2"]  # names too long: numbers
    for i, d in enumerate(files):
        role = "base" if i == 0 else f"#{i}"
        assert re.search(rf"^  {re.escape(role)} +{re.escape(d.path.name)} ", text, re.M)
        legend = rf"  {re.escape(d.path.name)} +{re.escape(summarize(d).label)}\n"
        assert re.search(legend, text), d.path.name  # the legend of the runs
    assert all(len(line) <= 80 for line in text.splitlines())
    assert "e+0" not in text.replace("e-0", "")  # no 1.5e+02x ratios


def test_compare_names_its_columns_by_file_when_they_fit(made: Made) -> None:
    summaries = [summarize(load_file(p)) for p in (made.fixed, made.loaded, made.adaptive)]
    buffer = io.StringIO()
    ratios = ratios_to_base(summaries)
    print_comparison(summaries, ratios, {}, [], Console(file=buffer, width=80))
    lines = buffer.getvalue().splitlines()
    header = next(line for line in lines if line.lstrip().startswith("axis"))
    assert header.split() == ["axis", "figure", "R.mcap", "RL.mcap", "RA.mcap"]
    assert all(len(line) <= 80 for line in lines)


def test_a_large_factor_reads_as_a_number(made: Made) -> None:
    fixed, loaded = (summarize(load_file(p)) for p in (made.fixed, made.loaded))
    words = sentence(loaded, fixed, "arm", 157.3)
    assert " is 157× worse on the arm than " in words


def test_profile_show_puts_the_derived_figures_first_and_breaks_no_key() -> None:
    result = CliRunner(env={"COLUMNS": "80"}).invoke(app, ["profile", "show"])
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    first_parameters = next(i for i, line in enumerate(lines) if line.startswith("Parameters:"))
    figures = next(i for i, line in enumerate(lines) if "Lowest eigenfrequencies" in line)
    assert figures < first_parameters
    words = {w for line in lines[first_parameters:] for w in line.split()}
    for key, _, _ in parameter_rows(load_profile().profile):
        if "." in key:
            assert key.split(".", 1)[1] in words, key  # the key whole, on one line


def test_inspect_prints_one_metadata_key_a_line(made: Made) -> None:
    result = CliRunner(env={"COLUMNS": "80"}).invoke(app, ["inspect", str(made.fixed)])
    assert result.exit_code == 0, result.output
    out = result.stdout
    assert "MCAP profile 'ros2', written by 'rtcli/" in out
    lines = out.splitlines()
    record = lines[lines.index("metadata:") + 1 :]
    assert record[0] == "  rtcli"
    keys = {line.split()[0]: line.split()[1:] for line in record if line.startswith("    ")}
    assert keys["kind"] == ["run"] and keys["command"] == ["rtcli", "replay"]
    # one key a line: every line is a record's name or a key and its value, none a wrap
    metadata = record[: next((i for i, line in enumerate(record) if not line.startswith("  ")),
                             len(record))]  # fmt: skip
    assert all(re.match(r"^  \S+$|^    \S+ +\S|^    \(empty: ", line) for line in metadata)
