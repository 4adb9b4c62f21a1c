"""Which dance a run danced, in words, and what the refinement gave up or gained.

From ``metrics.json``'s ``inputs`` (``dance`` "refined" | "standing" | "paper" when the run
records it;
``retarget``, ``balance``, ``repair_collisions``), Table 1 (``keyposes``; the ``danced``
column when the run has it) and ``trajectory`` (``legs_motion_ratio``,
``single_support_kept`` when recorded). Runs without the newer fields read correctly: the
options alone name the dance, and the similarity comes from the columns that exist.
"""

from __future__ import annotations

from dancebench.report.headline import fmt

GROUPS = ("arms", "legs", "total")

#: what eq. 16 is, said once where it first appears (the report's first section)
EQ16_DEFINITION = (
    "**Pose error** (eq. 16 of the paper) compares two poses by their shape: for every pair "
    "of body points (head, shoulders, elbows, hands, hips, knees, ankles, feet) it takes the "
    "difference between the pair's distance in one pose and in the other, and adds these up, "
    "in mm; 0 mm means every distance agrees, lower is closer. **arms** sums the pairs within "
    "the arms (15 pairs), **legs** within the legs (28), **total** every pair of the whole body "
    "(136): the pairs between arms, legs, head and trunk are in the total only, which is why "
    "total is far more than arms + legs."
)


def _mean(rows: list[dict], column: str) -> dict | None:
    if not rows or not all(isinstance(r.get(column), dict) for r in rows):
        return None
    return {g: sum(r[column][g] for r in rows) / len(rows) for g in GROUPS}


#: what ``--dance standing`` does to the paper's key-poses (dancebench.refine.dance), in words
STANDING_DANCE = (
    "joint angles optimised for similarity to the human within NAO's position and velocity "
    "limits and its arm motors' torque, both soles flat on the floor with the centre of mass "
    "and the whole-body ZMP inside the feet along the whole trajectory, at least 10 mm between "
    "the robot's own links"
)
#: what ``--dance refined`` does (dancebench.stepping), in words
REFINED_DANCE = (
    "NAO dances with its feet: it lifts and lands them where and when the dancer does on the "
    "beat grid (within NAO's footstep range, each single support at least 0.25 s), its centre "
    "of mass made by ZMP preview control so that the whole-body ZMP stays inside the feet on "
    "the floor, the arms optimised for similarity within their position, velocity and torque "
    "limits, the legs solved for the soles' paths, at least 5 mm between the robot's own links"
)


def refinements(inputs: dict) -> list[str]:
    """The options that change the paper's dance, in words."""
    if inputs.get("dance") == "refined":
        return [REFINED_DANCE]  # it starts from the optimised angles whatever --retarget says
    if inputs.get("dance") == "standing":
        return [STANDING_DANCE]
    out = []
    if inputs.get("retarget") == "optimised":
        out.append("joint angles optimised for similarity within NAO's limits (instead of the "
                   "paper's analytic extraction, eqs. 6-15)")  # fmt: skip
    if inputs.get("balance"):
        out.append("legs made balance-safe (both soles flat on the floor, the centre of mass "
                   "and ZMP inside the feet)")  # fmt: skip
    if inputs.get("balance") or inputs.get("repair_collisions"):
        out.append("self-colliding poses moved to the nearest collision-free ones")
    return out


def dance_name(inputs: dict) -> str:
    """A short name: "the paper's dance", "the refined dance" or "the standing dance"."""
    dance = inputs.get("dance")
    if dance is None:
        dance = "refined" if refinements(inputs) else "paper"
    return {"paper": "the paper's dance", "standing": "the standing dance"}.get(
        dance, "the refined dance")


def dance_sentence(inputs: dict, method: str | None = None) -> str:
    """Which dance NAO danced, in words a reader knows; ``method``: metrics.json's
    ``refinement.method`` ("standing" where the stepping dance fell back to standing)."""
    if inputs.get("dance") == "refined" and method == "standing":
        return ("**Danced: the refined dance, fallen back to standing**: no step plan passed "
                "the stepping dance's check, even with the fallbacks `refinement.fallbacks` "
                f"lists, so NAO danced without lifting a foot: {STANDING_DANCE}.")  # fmt: skip
    changes = refinements(inputs)
    name = dance_name(inputs)
    if not changes:
        return (f"**Danced: {name}**: key-poses retargeted onto NAO with the paper's analytic "
                "method (eqs. 6-15), clamped to its joint limits, no refinement.")  # fmt: skip
    return f"**Danced: {name}**, beyond the paper: " + "; ".join(changes) + "."


def danced_column(rows: list[dict], inputs: dict) -> str | None:
    """Table 1's column holding the key-poses the trajectory danced: ``danced`` if present,
    else the one the options name; None when a refinement changed the poses after it (balance,
    collision repair) and the table has no danced column."""
    if rows and all("danced" in r for r in rows):
        return "danced"
    if inputs.get("balance") or inputs.get("repair_collisions"):
        return None
    if inputs.get("retarget") == "optimised" and rows and all("optimised" in r for r in rows):
        return "optimised"
    return "adapted"


#: [mm] danced and paper's pose errors closer than this are the same key-poses (no "gives up
#: 0 mm" on the paper's own dance)
SAME_MM = 0.05


def similarity_sentence(rows: list[dict], inputs: dict) -> str | None:
    """What the refinement gave up or gained in similarity against the paper's angles."""
    paper = _mean(rows, "adapted")
    if paper is None:
        return None
    column = danced_column(rows, inputs)
    if column is None:
        return (
            "What the refinement gave up or gained in similarity is not in this run's "
            "Table 1 (it has no danced column; `dancebench keyposes --balance --json` "
            "reports it); the paper's analytic angles score "
            f"{fmt(paper['total'], 'mm')} pose error (total, mean over the key-poses)."
        )
    danced = _mean(rows, column) if column != "adapted" else paper
    assert danced is not None  # danced_column names a column of every row (a dict: the schema)
    unchanged = all(abs(danced[g] - paper[g]) < SAME_MM for g in GROUPS)
    if column == "adapted" or inputs.get("dance") == "paper" or unchanged:
        return (f"The key-poses danced are the paper's: {fmt(paper['total'], 'mm')} pose error "
                f"(total), {fmt(paper['arms'], 'mm')} arms, {fmt(paper['legs'], 'mm')} legs, "
                "mean over the key-poses.")  # fmt: skip
    parts = []
    for group in GROUPS:
        change = danced[group] - paper[group]
        relative = f" ({100 * change / paper[group]:+.0f} %)" if paper[group] else ""
        parts.append(f"{group} {fmt(paper[group])} → {fmt(danced[group])} mm{relative}")
    total = danced["total"] - paper["total"]
    verb = "gains" if total < 0 else "gives up"
    return (f"Against the paper's analytic angles, the danced key-poses' pose error (mean over "
            f"the key-poses) goes {'; '.join(parts)}: the refinement {verb} "
            f"{fmt(abs(total), 'mm')} of similarity in total.")  # fmt: skip


def legs_sentence(trajectory: dict, dance: str | None = None) -> str | None:
    """How much the danced legs still move against the paper's dance, when the run records
    it (nothing for the paper's dance itself: it is the reference, 100 % by definition)."""
    ratio = trajectory.get("legs_motion_ratio")
    kept = trajectory.get("single_support_kept")
    if dance == "paper":
        return None
    parts = []
    if ratio is not None:
        parts.append(f"the legs move {100 * ratio:.0f} % as much as in the paper's dance")
    if kept is not None:
        parts.append("its single-support (one-foot) phases are kept" if kept
                     else "its single-support (one-foot) phases are not kept")  # fmt: skip
    if not parts:
        return None
    text = "; ".join(parts)
    return text[0].upper() + text[1:] + "."
