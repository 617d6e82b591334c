"""The plant's matrix exponential (numpy, so that a replay does not import scipy) against
scipy's and against an extended-precision Taylor series, on the plant's own stiff
matrices and on matrices of every scale."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from rtcli.core.control.replay import plant_of
from rtcli.core.mechanics.plant import expm, exponential_functions, linear_part
from tests.physics import default_profile

STEP = 0.007  # s, the controller's sample


def _block(A: np.ndarray, h: float) -> np.ndarray:
    """The 3s × 3s block matrix whose exponential holds e^{Ah}, φ1 and φ2."""
    s = A.shape[0]
    W = np.zeros((3 * s, 3 * s))
    W[:s, :s] = A * h
    W[:s, s : 2 * s] = np.eye(s)
    W[s : 2 * s, 2 * s :] = np.eye(s)
    return W


def _taylor(W: np.ndarray) -> np.ndarray:
    """e^W in 80-bit long double: scaled to ‖W‖ ≤ 1/4, 40 terms, squared back."""
    X = W.astype(np.longdouble)
    norm = float(np.abs(X).sum(axis=0).max())
    k = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0 else 0
    A = X / (2**k)
    term = np.eye(W.shape[0], dtype=np.longdouble)
    total = term.copy()
    for i in range(1, 40):
        term = term @ A / i
        total = total + term
    for _ in range(k):
        total = total @ total
    return total


@pytest.mark.parametrize(("kind", "load", "tolerance"), [
    ("simulation", 0.0, 2e-13), ("simulation", 50.0, 2e-13),
    ("extended", 0.0, 2e-11), ("extended", 50.0, 2e-11),
])  # fmt: skip
def test_the_plants_exponential_is_as_accurate_as_scipys_or_better(
    kind: str, load: float, tolerance: float
) -> None:
    plant = plant_of(default_profile(), kind, load)
    W = _block(linear_part(plant, plant.model.matrices(0.1))[0], STEP)
    reference = _taylor(W)
    scale = float(np.abs(reference).max())
    ours = float(np.abs(expm(W) - reference).max()) / scale
    theirs = float(np.abs(scipy.linalg.expm(W) - reference).max()) / scale
    assert ours <= tolerance
    assert ours <= theirs  # measured: 4e-14 vs 1e-12 (5 DOF), 3e-12 vs 6e-11 (11 DOF)


def test_a_stack_is_each_matrix_on_its_own_with_its_own_scaling() -> None:
    rng = np.random.default_rng(7)
    scales = np.array([0.0, 1e-6, 0.5, 3.0, 15.0, 40.0])  # 1 to 15 squarings
    stack = rng.standard_normal((scales.size, 6, 6)) * scales[:, None, None]
    together = expm(stack)
    for W, E in zip(stack, together, strict=True):
        np.testing.assert_array_equal(E, expm(W))
        np.testing.assert_allclose(E, scipy.linalg.expm(W), rtol=1e-9, atol=1e-12 * np.abs(E).max())


def test_the_exponential_of_zero_is_the_identity_and_inverses_multiply_to_it() -> None:
    np.testing.assert_allclose(expm(np.zeros((4, 4))), np.eye(4), rtol=0, atol=1e-15)
    W = np.random.default_rng(3).standard_normal((5, 5))
    np.testing.assert_allclose(expm(W) @ expm(-W), np.eye(5), rtol=0, atol=1e-13)


def test_phi_functions_of_a_scalar_are_the_closed_forms() -> None:
    """φ1(z) = (e^z − 1)/z, φ2(z) = (e^z − 1 − z)/z², times h and h, for z = a h."""
    a, h = -3.0, 0.1
    z = a * h
    phi, phi1, phi2 = exponential_functions(np.array([[a]]), h)
    assert phi[0, 0] == pytest.approx(np.exp(z), rel=1e-15)
    assert phi1[0, 0] == pytest.approx(h * np.expm1(z) / z, rel=1e-14)
    assert phi2[0, 0] == pytest.approx(h * (np.expm1(z) - z) / z**2, rel=1e-13)
