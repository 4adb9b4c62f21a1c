"""Whether an engine's early stop is a failure of the engine or a result of the dance.

A robot that has fallen flails: its joints can exceed the divergence speed
(:data:`dancebench.backends.fairness.DIVERGENCE_SPEED`) with the engine working as it should
(an elbow at 296 rad/s after NAO has hit the floor). Such a run is a result, "ok, fell at
t", measured up to where it stopped; only an engine that stops (diverges or crashes) while
NAO is still up has failed.
"""

from __future__ import annotations


def stopped_after_fall(error: str | None, block: dict, end_s: float | None) -> dict | None:
    """``{"at_s", "reason"}`` (metrics.json's ``stopped_after_fall_s`` and ``stop_reason``)
    when a run that stopped early with ``error`` had fallen first. ``block``: its measures,
    whose ``balance.fell`` is read over the frames recorded before the stop; ``end_s``: the
    time of its last recorded frame [s]. None when it did not stop early, or stopped while
    upright (a failure)."""
    if error is None:
        return None
    balance = block.get("balance") if isinstance(block, dict) else None
    if not (isinstance(balance, dict) and balance.get("fell")):
        return None
    return {"at_s": None if end_s is None else round(float(end_s), 6), "reason": str(error)}


__all__ = ["stopped_after_fall"]
