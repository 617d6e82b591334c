"""The paper's §4 claims, measured by `rtcli.core.study.paper_study` on both of its paths, with
thresholds at what is measured: a regression trips them, and a claim that does not hold
is held to its figures (the arm's error floor is the encoder's quantization)."""

from __future__ import annotations

from collections.abc import Mapping

import pytest

from rtcli.core.study.paper_study import FIG6, FOUR_WAVES, ClaimResult, run_study
from tests.physics import default_profile, shipped_path


@pytest.fixture(scope="module")
def claims() -> Mapping[str, ClaimResult]:
    paths = {FIG6: shipped_path("skew-sine.yaml"), FOUR_WAVES: shipped_path("four-waves.yaml")}
    return {c.key: c for c in run_study(default_profile(), paths)}


def figures(claims: Mapping[str, ClaimResult], key: str) -> Mapping[str, float]:
    return claims[key].figures


PATHS = (FIG6, FOUR_WAVES)


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("stage", ["first", "settled"])
def test_claim_1_adaptive_beats_fixed_at_0_kg(claims, path: str, stage: str) -> None:  # type: ignore[no-untyped-def]
    claim = claims[f"1.{path}.{stage}"]
    assert claim.holds, claim.measured
    assert claim.figures["factor_turntable"] > 1.5 and claim.figures["factor_arm"] > 2.2


@pytest.mark.parametrize(
    ("path", "stage", "turntable", "arm"),
    [
        (FIG6, "first", 1.9, 2.5),
        (FIG6, "settled", 9.0, 5.5),
        (FOUR_WAVES, "first", 3.0, 3.9),
        (FOUR_WAVES, "settled", 12.0, 6.0),
    ],
)
def test_claim_2_factors_at_50_kg(
    claims, path: str, stage: str, turntable: float, arm: float
) -> None:  # type: ignore[no-untyped-def]
    """The turntable is ≥ 2× better everywhere; the arm reaches the paper's 6× only settled on
    the four-wave path: against the tuned PD the fixed arm error at 50 kg is only 8× the
    encoder's quantization floor, so a first run, which must learn, cannot be 6× better."""
    f = figures(claims, f"2.{path}.{stage}")
    assert f["factor_turntable"] >= max(turntable, 2.0)
    assert f["factor_arm"] >= arm


def test_claim_3_the_model_30_percent_low_is_learnt_within_the_path(claims) -> None:  # type: ignore[no-untyped-def]
    claim = claims["3.four_waves"]
    assert claim.holds, claim.measured
    f = claim.figures
    assert f["first_wave_turntable"] / f["last_wave_turntable"] > 10.0
    assert f["first_wave_arm"] / f["last_wave_arm"] > 12.0


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("variant", ["n20", "slow"])
def test_claim_4_settled_errors_do_not_depend_on_n_or_the_speed(
    claims, path: str, variant: str
) -> None:  # type: ignore[no-untyped-def]
    claim = claims[f"4.{path}.{variant}"]
    assert claim.holds, claim.measured
    f = claim.figures
    assert abs(f["settled_change_turntable"]) < 0.1 and abs(f["settled_change_arm"]) < 0.1
    if variant == "slow":  # the first run is the learning transient, 20× longer
        assert f["first_change_turntable"] > 0.5 and f["first_change_arm"] > 1.0


def test_claim_5_the_clamp_holds_a_gain_at_0_and_the_oscillation_dies_down(claims) -> None:  # type: ignore[no-untyped-def]
    claim = claims["5.four_waves"]
    assert claim.holds, claim.measured
    assert "kd_turntable" in claim.measured
    f = claim.figures
    assert f["adaptive_last_wave"] < f["fixed_last_wave"] / 5.0


@pytest.mark.parametrize("path", PATHS)
def test_claims_6_and_7_successive_replays(claims, path: str) -> None:  # type: ignore[no-untyped-def]
    """Each replay better than the last; after five the turntable is within 2e-5 rad. The arm
    settles at 3.5e-6–6e-6 m, not the 3e-6 asked (the encoder's quantization alone is
    2.4e-6 m RMS)."""
    assert claims[f"6.{path}"].holds, claims[f"6.{path}"].measured
    f = figures(claims, f"7.{path}")
    assert f["turntable"] <= 2e-5
    assert f["arm"] <= 6.5e-6


@pytest.mark.parametrize("path", PATHS)
def test_claim_8_the_payload_is_identified(claims, path: str) -> None:  # type: ignore[no-untyped-def]
    claim = claims[f"8.{path}"]
    assert claim.holds, claim.measured
    assert abs(claim.figures["payload"] - 50.0) <= 2.5


def test_claim_9_the_law_is_stable_at_five_times_its_speed(claims) -> None:  # type: ignore[no-untyped-def]
    claim = claims["9.four_waves"]
    assert claim.holds, claim.measured
    assert claim.figures["worst"] >= 7.0


@pytest.mark.parametrize("path", PATHS)
def test_claim_10_the_payload_structure_beats_the_papers(claims, path: str) -> None:  # type: ignore[no-untyped-def]
    f = figures(claims, f"10.{path}")
    assert f["paper_turntable"] > 5.0 * f["payload_turntable"]
