"""The paper's §4 results, each side by side with what rtcli measures: a thin call of
`rtcli study paper` (rtcli.api.study), printing one line per claim without writing files.

    python benchmarks/paper_claims.py
"""

from __future__ import annotations

import time

from rtcli.api.study import study_paper


def main() -> None:
    """Print one line per claim: number, holds, what was measured."""
    start = time.perf_counter()
    study = study_paper()
    for claim in study.claims:
        mark = "holds" if claim.holds else "DOES NOT HOLD"
        print(f"claim {claim.number} ({mark}) {claim.title}\n    {claim.measured}")
    held = sum(c.holds for c in study.claims)
    print(f"{held} of {len(study.claims)} hold ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
