"""`rtcli plot`: each kind writes a non-empty image of the asked format, atomically."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.cli.report_fixtures import Made, invoke, made

__all__ = ["made"]  # the session fixture

MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".pdf": b"%PDF-", ".svg": b"<?xml"}


@pytest.mark.parametrize(
    ("what", "suffix", "runs"),
    [
        ("errors", ".png", ("fixed", "adaptive")),
        ("path", ".svg", ("trajectory",)),
        ("voltages", ".pdf", ("voltages", "loaded")),
        ("parameters", ".png", ("adaptive",)),
    ],
)
def test_each_kind_writes_its_format(
    made: Made, tmp_path: Path, what: str, suffix: str, runs: tuple[str, ...]
) -> None:
    out = tmp_path / f"fig{suffix}"
    result = invoke("plot", *(getattr(made, r) for r in runs), "-o", out, "--what", what)
    assert result.exit_code == 0, result.output
    data = out.read_bytes()
    assert len(data) > 1000
    assert data.startswith(MAGIC[suffix])
    if suffix == ".svg":
        assert b"<svg" in data[:1000]
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary file left


def test_same_inputs_same_svg_bytes(made: Made, tmp_path: Path) -> None:
    a, b = tmp_path / "a.svg", tmp_path / "b.svg"
    for out in (a, b):
        assert invoke("plot", made.fixed, "-o", out).exit_code == 0
    assert a.read_bytes() == b.read_bytes()


def test_refuses_unknown_extension_and_existing_output(made: Made, tmp_path: Path) -> None:
    result = invoke("plot", made.fixed, "-o", tmp_path / "fig.jpg")
    assert result.exit_code == 1  # read, but not a format rtcli writes
    assert "unknown image format '.jpg'; expected one of .png, .svg, .pdf" in result.stderr
    existing = tmp_path / "fig.png"
    existing.write_bytes(b"keep me")
    result = invoke("plot", made.fixed, "-o", existing)
    assert result.exit_code == 1
    assert result.stderr.splitlines()[0] == f"Error: {existing}: exists; use --force to overwrite"
    assert existing.read_bytes() == b"keep me"


def test_errors_of_a_trajectory_file_exit_1(made: Made, tmp_path: Path) -> None:
    result = invoke("plot", made.trajectory, "-o", tmp_path / "e.png")
    assert result.exit_code == 1
    assert result.stderr.splitlines()[0] == (
        f"Error: {made.trajectory}: a trajectory file holds no tracking error; cannot plot it"
    )
    assert not (tmp_path / "e.png").exists()
