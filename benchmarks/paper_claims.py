"""The paper's §4 results, each side by side with what rtcli measures (rtcli.core.paper_study):
both of the paper's paths, first run and settled, against the profile's tuned PD.

    python benchmarks/paper_claims.py
"""

from __future__ import annotations

import time

from rtcli.core.paper_study import FIG6, FOUR_WAVES, run_study
from rtcli.core.skew_sine import sample
from rtcli.io.profile_yaml import load_profile, shipped_file
from rtcli.io.trajectory_spec import load_skew_sine


def main() -> None:
    """Print one line per claim: number, holds, what was measured."""
    profile = load_profile().profile
    paths = {
        key: sample(load_skew_sine(shipped_file("trajectories", name), profile).path)
        for key, name in ((FIG6, "skew-sine.yaml"), (FOUR_WAVES, "four-waves.yaml"))
    }
    start = time.perf_counter()
    claims = run_study(profile, paths)
    for claim in claims:
        mark = "holds" if claim.holds else "DOES NOT HOLD"
        print(f"claim {claim.number} ({mark}) {claim.title}\n    {claim.measured}")
    held = sum(c.holds for c in claims)
    print(f"{held} of {len(claims)} hold ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
