"""Lumped-parameter drive chains: rigid bodies joined by springs, dampers and transmissions.

A chain is a line of bodies 0..n-1; link k joins body k to body k+1 through a
transmission of ratio `n_k` (body k turns `n_k` times per unit motion of body k+1),
so its elongation is ``q_k / n_k - q_{k+1}`` in the units of body k+1 and its
stiffness and damping are referred to body k+1. This one rule covers gear stages
(ratio = speed ratio), couplings (ratio 1) and a ball screw (ratio = 2π/lead, rad/m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rtcli.core.arrays import Matrix, Vector


@dataclass(frozen=True)
class Body:
    """A rigid body: inertia (kg m² or kg), viscous (N m s/rad or N s/m) and Coulomb
    (N m or N) friction against the frame; the Coulomb force is smoothed as
    tanh(v / coulomb_velocity) (rad/s or m/s; 0: an exact sign)."""

    name: str
    inertia: float
    viscous_friction: float = 0.0
    coulomb_friction: float = 0.0
    coulomb_velocity: float = 0.0


@dataclass(frozen=True)
class Link:
    """Spring-damper through a transmission between two consecutive bodies."""

    stiffness: float
    damping: float
    ratio: float = 1.0


@dataclass(frozen=True)
class Chain:
    """Bodies in order from the motor to the output; `links[k]` joins body k and k+1."""

    bodies: tuple[Body, ...]
    links: tuple[Link, ...]

    def __post_init__(self) -> None:
        if len(self.links) != len(self.bodies) - 1:
            raise ValueError("a chain of n bodies has n-1 links")

    @property
    def names(self) -> tuple[str, ...]:
        """Coordinate names, motor first."""
        return tuple(b.name for b in self.bodies)


def link_direction(chain: Chain, k: int) -> Vector:
    """w (n,) with elongation of link k = w · q."""
    w = np.zeros(len(chain.bodies))
    w[k] = 1.0 / chain.links[k].ratio
    w[k + 1] = -1.0
    return w


def mass_matrix(chain: Chain) -> Matrix:
    """Diagonal inertia matrix (n, n)."""
    return np.diag([b.inertia for b in chain.bodies])


def stiffness_matrix(chain: Chain) -> Matrix:
    """K (n, n) = Σ k_k w_k w_kᵀ; singular along the chain's rigid-body motion."""
    n = len(chain.bodies)
    K = np.zeros((n, n))
    for k, link in enumerate(chain.links):
        w = link_direction(chain, k)
        K += link.stiffness * np.outer(w, w)
    return K


def damping_matrix(chain: Chain) -> Matrix:
    """D (n, n): link dampers plus viscous friction of each body against the frame."""
    D = np.diag([b.viscous_friction for b in chain.bodies])
    for k, link in enumerate(chain.links):
        w = link_direction(chain, k)
        D += link.damping * np.outer(w, w)
    return D


def rigid_motion(chain: Chain) -> Vector:
    """The motion (n,) that stretches no link, normalised to 1 at the last body."""
    n = len(chain.bodies)
    v = np.ones(n)
    for k in range(n - 2, -1, -1):
        v[k] = v[k + 1] * chain.links[k].ratio
    return v


def block_diagonal(*blocks: Matrix) -> Matrix:
    """Block-diagonal assembly of square matrices."""
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    i = 0
    for b in blocks:
        m = b.shape[0]
        out[i : i + m, i : i + m] = b
        i += m
    return out
