"""The `rtcli` package as a git revision holds it, for benchmarks that time the code before
a change side by side with the code after it, in one session on one machine.

`package_at(ref, folder)` writes the revision's `rtcli/` (and the shipped `profiles/`,
`trajectories/`, `sweeps/` beside it, where its `shipped_file` looks in a checkout) into
`folder` (``git archive``, nothing of the work tree touched) and returns the folder to put
first on ``PYTHONPATH``; the installed dependencies are shared with the current code.
"""

from __future__ import annotations

import io
import subprocess
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def describe(ref: str) -> str:
    """`ref` as a short commit and its subject, e.g. ``68f1789 compiled_loop split: ...``."""
    done = subprocess.run(
        ["git", "log", "-1", "--format=%h %s", ref],
        cwd=ROOT, check=True, capture_output=True, text=True,
    )  # fmt: skip
    return done.stdout.strip()[:72]


def package_at(ref: str, folder: Path) -> Path:
    """`folder`, holding the `rtcli` package of git revision `ref`."""
    archive = subprocess.run(
        ["git", "archive", "--format=tar", ref, "rtcli", "profiles", "trajectories", "sweeps"],
        cwd=ROOT, check=True, capture_output=True,
    ).stdout  # fmt: skip
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(folder, filter="data")
    return folder
