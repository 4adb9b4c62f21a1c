"""The one list of self-collision pairs that every engine checks.

A pair is two links that both carry collision geometry and are not neighbours. Neighbours are
links joined through geometry-less links only (e.g. torso and upper arm, through the massless
shoulder link): their primitives meet at the joint by construction, so every engine would
report a contact there that is not a collision. Every other pair is checked, in every engine,
with the same primitives.
"""

from __future__ import annotations

from functools import cache
from itertools import combinations

from .model import RobotModel


def _geometric_parent(model: RobotModel, link: str) -> str | None:
    """Nearest ancestor of ``link`` that carries geometry (None for the root)."""
    parents = {j.child: j.parent for j in model.joints}
    parent = parents.get(link)
    while parent is not None and parent not in model.geometry:
        parent = parents.get(parent)
    return parent


@cache
def collision_pairs(model: RobotModel) -> tuple[tuple[str, str], ...]:
    """Sorted pairs of link names (URDF link names) to check for self-collision."""
    links = sorted(model.geometry)
    adjacent = {frozenset((link, _geometric_parent(model, link))) for link in links
                if link != model.root_link}  # fmt: skip
    return tuple((a, b) for a, b in combinations(links, 2) if frozenset((a, b)) not in adjacent)
