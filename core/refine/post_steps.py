"""Balance, then self-collision repair, as two steps after the retargeting (``--balance``,
``--repair-collisions``)."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import TYPE_CHECKING

from dancebench.meter.beats import Meter

if TYPE_CHECKING:
    from dancebench.refine.collision_repair import CollisionRepair


def refined_keyposes(keypose_angles, target, meter: Meter, duration_s: float, *, balance: bool):
    """Key-poses refined for the engines: with ``balance``, balance-safe
    (:func:`dancebench.refine.balance.refine_balance`) and then free of self-collisions by moving
    the arms only (the legs hold the balance); without, free of self-collisions by moving
    every retargeted joint. Moving the arms shifts the CoM a little, so a balance-safe result
    is refined and checked again (up to :data:`REFINE_ROUNDS` times) until both hold; what is
left then is reported by the repair, never raised.

    Returns: (angles, BalanceRefinement or None, CollisionRepair).
    """
    from dancebench.refine.balance import refine_balance
    from dancebench.refine.collision_repair import ARM_VARIABLES, collides, repair_collisions
    from dancebench.refine.optimise import keypose_spacing
    from dancebench.refine.variables import VARIABLES

    repair: CollisionRepair | None
    spacing = keypose_spacing(meter, duration_s)
    if not balance:
        repair = repair_collisions(keypose_angles, spacing, joints=VARIABLES, target=target)
        return repair.angles, None, repair
    begin = time.perf_counter()
    first = refine_balance(keypose_angles, spacing, target=target)
    refined, repair = first, None
    for _ in range(REFINE_ROUNDS):
        if repair is not None and not collides(refined.angles):
            break
        repair = repair_collisions(refined.angles, spacing, joints=ARM_VARIABLES, target=target)
        refined = refine_balance(repair.angles, spacing, target=target)
    # a collision left after the rounds is the repair's to report (colliding_after): the
    # run plays the best key-poses found rather than stop
    # the balance report runs from the retargeted key-poses to the final ones
    report = replace(refined, start=first.start, start_eq16_mm=first.start_eq16_mm,
                     seconds=time.perf_counter() - begin)  # fmt: skip
    return refined.angles, report, repair


REFINE_ROUNDS = 3
