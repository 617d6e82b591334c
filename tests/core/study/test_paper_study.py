"""The paper's §4 claims, measured by `rtcli.core.study.paper_study` on both of its paths on
the robot as built (the one-sample computation delay, the PD tuned for it), judged on the
true error: each figure held within 25 % of what is measured (a regression either way
trips it), and a claim that does not hold is held to its figures."""

from __future__ import annotations

from collections.abc import Mapping

import pytest

from rtcli.core.study.gain_robustness import GainCase
from rtcli.core.study.paper_study import FIG6, FOUR_WAVES, ClaimResult, PaperStudy, run_study
from tests.physics import default_profile, shipped_path

NEAR = 0.25
"""Each figure within this share of what was measured."""


@pytest.fixture(scope="module")
def study() -> PaperStudy:
    paths = {FIG6: shipped_path("skew-sine.yaml"), FOUR_WAVES: shipped_path("four-waves.yaml")}
    return run_study(default_profile(), paths)


@pytest.fixture(scope="module")
def claims(study: PaperStudy) -> Mapping[str, ClaimResult]:
    return {c.key: c for c in study.claims}


def near(value: float, measured: float) -> bool:
    return value == pytest.approx(measured, rel=NEAR)


@pytest.mark.parametrize(
    ("key", "holds", "turntable", "arm"),
    [
        ("1.fig6.first", True, 1.9, 2.6),
        ("1.fig6.settled", True, 3.7, 20.1),
        ("1.four_waves.first", True, 2.8, 4.5),
        ("1.four_waves.settled", True, 3.6, 15.1),
        ("2.fig6.first", False, 2.1, 3.0),
        ("2.fig6.settled", True, 12.8, 21.3),
        ("2.four_waves.first", False, 3.6, 5.1),
        ("2.four_waves.settled", True, 16.7, 24.7),
    ],
)
def test_claims_1_and_2_adaptive_against_fixed(
    claims: Mapping[str, ClaimResult], key: str, holds: bool, turntable: float, arm: float
) -> None:
    """Adaptive better than fixed at 0 kg (claim 1) and at 50 kg 2× / 6× better (claim 2):
    on a first run the arm is 3.0× / 5.1× better, not 6× (the run must learn the payload
    first); settled it is 21-25× (judged on the true error: on the encoders' the settled
    arm would be floor-limited, 2.8e-6 m against a 2.4-2.5e-6 m floor)."""
    claim = claims[key]
    assert claim.holds is holds, claim.measured
    assert near(claim.figures["factor_turntable"], turntable)
    assert near(claim.figures["factor_arm"], arm)
    assert claim.figures["measured_arm"] > claim.figures["adaptive_arm"]
    assert near(claim.figures["floor_arm"], 2.4e-6)


def test_claim_3_the_model_30_percent_low_is_learnt_within_the_path(
    claims: Mapping[str, ClaimResult],
) -> None:
    claim = claims["3.four_waves"]
    assert claim.holds, claim.measured
    f = claim.figures
    assert near(f["first_wave_turntable"] / f["last_wave_turntable"], 17.0)
    assert near(f["first_wave_arm"] / f["last_wave_arm"], 16.0)


@pytest.mark.parametrize(
    ("key", "replays"), [("4.fig6.n20", 6), ("4.fig6.slow", 77), ("4.four_waves.slow", 31)]
)
def test_claim_4_settled_errors_do_not_depend_on_n_or_the_speed(
    claims: Mapping[str, ClaimResult], key: str, replays: int
) -> None:
    """Settled within 0-10 % whatever N or the speed; the 20× slower law needs more replays
    to settle and its first run is 2-4× worse (the learning transient, 20× longer)."""
    claim = claims[key]
    assert claim.holds, claim.measured
    f = claim.figures
    assert abs(f["settled_change_turntable"]) <= 0.05 and abs(f["settled_change_arm"]) <= 0.125
    assert near(f["replays"], replays)
    if key.endswith("slow"):
        assert f["first_change_turntable"] > 0.7 and f["first_change_arm"] > 1.3


def _cases(study: PaperStudy, gain: str) -> list[GainCase]:
    return [c for c in study.gain_cases if c.gain == gain]


def test_claim_5_holds_for_the_rotation_motors_damping_alone(
    study: PaperStudy, claims: Mapping[str, ClaimResult]
) -> None:
    """Of the six gains 1.3 × past their margins, the adaptation calms only
    kd_rotation_motor's loop (its integrand R ė changes sign in an oscillation); a
    proportional gain's integrand R e is ≥ 0 while an error persists, so the law only
    raises it (gain_robustness's docstring): none of their loops is calmer."""
    assert [c.key for c in study.claims if c.number == 5 and c.holds] == ["5.kd_rotation_motor"]
    calmed = [c for c in _cases(study, "kd_rotation_motor") if "margin" in c.chosen]
    assert {c.outcome for c in calmed} == {"calmer"}
    for c in calmed:  # 7.4-7.9e-3 rad → 1.6-3.4e-3 rad
        assert c.adaptive < c.fixed / 2.0
    for gain in ("kp_rotation_motor", "kp_turntable", "kp_arm"):
        assert not {c.outcome for c in _cases(study, gain)} & {"stabilised", "calmer"}


def test_claim_5_every_case_is_in_the_table(study: PaperStudy) -> None:
    """6 gains × 2 factors × 2 loads × 2 paths; a fixed loop past its margin saturates its
    amplifiers for seconds (all but kp_turntable's at 1.3 × its margin: its growth is slow
    and friction bounds it)."""
    assert len(study.gain_cases) == 48
    saturated = [c for c in study.gain_cases if c.gain == "kd_rotation_motor"]
    assert all(c.saturated > 1.0 for c in saturated)


@pytest.mark.parametrize(
    ("path", "first", "last"), [(FIG6, 1.15e-3, 4.39e-5), (FOUR_WAVES, 7.82e-4, 2.24e-5)]
)
def test_claims_6_and_7_successive_replays(
    claims: Mapping[str, ClaimResult], path: str, first: float, last: float
) -> None:
    """The model 30 % low, 50 kg: each replay better than the last (6); after five the
    turntable is 4.4e-5 / 2.2e-5 rad and the arm 1.1e-5 / 3.1e-6 m, not the ≤ 2e-5 rad and
    ≤ 3e-6 m asked (7): the Fig. 6 path, one wave, is still learning at replay 5."""
    assert claims[f"6.{path}"].holds, claims[f"6.{path}"].measured
    f6 = claims[f"6.{path}"].figures
    assert near(f6["replay_1_turntable"], first) and near(f6["replay_5_turntable"], last)
    claim = claims[f"7.{path}"]
    assert not claim.holds
    assert near(claim.figures["turntable"], last)
    assert near(claim.figures["arm"], {FIG6: 1.13e-5, FOUR_WAVES: 3.13e-6}[path])


@pytest.mark.parametrize(("path", "payload"), [(FIG6, 49.0), (FOUR_WAVES, 50.0)])
def test_claim_8_the_payload_is_identified(
    claims: Mapping[str, ClaimResult], path: str, payload: float
) -> None:
    claim = claims[f"8.{path}"]
    assert claim.holds, claim.measured
    assert claim.figures["payload"] == pytest.approx(payload, abs=1.0)


def test_claim_9_the_law_is_stable_at_five_times_its_speed(
    claims: Mapping[str, ClaimResult],
) -> None:
    claim = claims["9.four_waves"]
    assert claim.holds, claim.measured
    assert claim.figures["worst"] == 7.0  # 50 kg, every sample; ×10 to ×15 elsewhere


@pytest.mark.parametrize(("path", "turntable"), [(FIG6, 7.3), (FOUR_WAVES, 12.7)])
def test_claim_10_the_payload_structure_beats_the_papers(
    claims: Mapping[str, ClaimResult], path: str, turntable: float
) -> None:
    claim = claims[f"10.{path}"]
    assert claim.holds, claim.measured
    f = claim.figures
    assert near(f["paper_turntable"] / f["payload_turntable"], turntable)
    assert f["paper_arm"] > f["payload_arm"]


def test_claim_11_the_adaptation_never_makes_a_stable_loop_diverge(
    claims: Mapping[str, ClaimResult],
) -> None:
    claim = claims["11.safety"]
    assert claim.holds, claim.measured
    assert claim.figures == {"cases": 144.0, "diverged": 0.0}
