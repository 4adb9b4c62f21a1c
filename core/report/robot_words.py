"""The report of a robot other than NAO: its name where the report says NAO, and what its
dance is.

Every section is written for NAO; for another robot (metrics.json ``inputs.robot``) the
blocks are renamed (:func:`renamed`: the word NAO, not NAOqi, becomes the robot's title) and
:func:`robot_sentence` says which robot danced, where its description comes from, and that
its key-poses are solved from eq. 16 because the paper's analytic retargeting (eqs. 6-15) is
NAO's kinematics.
"""

from __future__ import annotations

import re
from dataclasses import replace

from dancebench.report.document import Bullets, Heading, Image, Paragraph, Table

_NAO = re.compile(r"\bNAO\b")
ROBOT_SENTENCE_START = "**Robot: "


def robot_name(metrics: dict) -> str:
    """``inputs.robot`` of a run (``nao`` before it was recorded)."""
    return (metrics.get("inputs") or {}).get("robot", "nao")


def renamed(blocks: list, title: str) -> list:
    """``blocks`` with the word NAO replaced by ``title`` in every text."""
    def name(text: str) -> str:
        return _NAO.sub(title, text)

    out = []
    for block in blocks:
        if isinstance(block, Paragraph) and block.text.startswith(ROBOT_SENTENCE_START):
            pass  # the robot's own sentence names NAO as NAO
        elif isinstance(block, Heading | Paragraph):
            block = replace(block, text=name(block.text))
        elif isinstance(block, Bullets):
            block = Bullets(tuple(name(item) for item in block.items))
        elif isinstance(block, Image):
            block = replace(block, title=name(block.title), caption=name(block.caption))
        elif isinstance(block, Table):
            block = replace(block, header=tuple(name(h) for h in block.header))
        out.append(block)
    return out


def robot_sentence(metrics: dict) -> str:
    """Which robot danced, its size and source, and how its key-poses were made."""
    from dancebench.robots.registry import robot, summary

    row = summary(robot(robot_name(metrics)))
    return (f"{ROBOT_SENTENCE_START}{robot(str(row['name'])).title}** ({row['dof']} dof, "
            f"{row['height_m']:.3f} m, {row['mass_kg']:.3f} kg; {row['licence']}, from "
            f"`{row['source']}`). The paper's analytic retargeting (eqs. 6-15) is NAO's "
            "kinematics and only NAO's: this robot's key-poses are solved from eq. 16 "
            "itself, the objective of NAO's optimised retargeting, standing on both feet "
            "where they stand, the whole-body ZMP of every transition inside the soles, "
            "within its joint limits, speeds and efforts and clear of self-collision "
            f"(`dancebench.humanoid`). {_feet_sentence(metrics)}")


def _feet_sentence(metrics: dict) -> str:
    """What the robot's feet do: it steps, or it stands and why."""
    refinement = metrics.get("refinement") or {}
    if refinement.get("method") == "stepping":
        return ("It steps at the beat like the dancer (`dancebench.stepping`, with this "
                "robot's footstep range, stance and soles): its legs are the whole-body "
                "solve's, its upper body that of those key-poses.")
    if "fallbacks" not in refinement:
        return "It dances standing on both feet (`--dance standing`)."
    why = "; ".join(refinement.get("first_check_failures") or []) or "its check failed"
    if len(refinement["fallbacks"]) == 1:  # no stepping dance was tried
        return f"It dances standing on both feet, not stepping: {why}."
    return (f"It dances standing on both feet: no stepping dance passed its check (the first "
            f"found: {why}).")


def keypose_text(metrics: dict) -> str:
    """The Table-1 paragraph of a robot other than NAO (neutral and danced columns)."""
    rows = [r for r in metrics.get("keyposes") or [] if "danced" in r and "neutral" in r]
    closer = sum(1 for r in rows if r["danced"]["total"] < r["neutral"]["total"])
    n = len(rows)
    text = ("Pose error (eq. 16) in mm between each key-pose adapted to this robot's "
            "segment lengths (eqs. 2-5) and the robot: in its neutral pose (neutral) and in "
            "the key-pose the trajectory dances (danced). Lower is closer. There is no "
            "adapted, non-adapted or optimised column: those belong to the paper's analytic "
            "retargeting (eqs. 6-15), which this robot does not have.")
    if closer is not None and n:
        text += f" The danced key-pose is closer than the neutral pose on {closer} of {n}."
    return text
