"""NAO's self-collision pairs: :func:`dancebench.robots.pairs.collision_pairs` of its model."""

from __future__ import annotations

from dancebench.robots import pairs

from .description import MODEL


def collision_pairs() -> tuple[tuple[str, str], ...]:
    """Sorted pairs of NAO link names to check for self-collision."""
    return pairs.collision_pairs(MODEL)
