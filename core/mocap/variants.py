"""Variants of a BVH clip for robustness checks: time-warped, mirrored left-right, cut.

Each function takes the text of a BVH file and returns the text of the variant, so a check
runs on a file that a user could have (nothing here knows about dancebench's own frames).
"""

from __future__ import annotations

import re

#: The channels that change sign under a reflection x -> -x (see :func:`mirrored`).
MIRRORED_CHANNELS = ("Xposition", "Yrotation", "Zrotation")
_SIDE_PATTERNS = (  # (regex, left text, right text) of the usual left/right joint names
    (re.compile(r"_L_"), "_L_", "_R_"),
    (re.compile(r"_R_"), "_R_", "_L_"),
    (re.compile(r"^l(?=[A-Z])"), "l", "r"),
    (re.compile(r"^r(?=[A-Z])"), "r", "l"),
    (re.compile(r"^L(?=[A-Z][a-z])"), "L", "R"),
    (re.compile(r"^R(?=[A-Z][a-z])"), "R", "L"),
    (re.compile(r"Left"), "Left", "Right"),
    (re.compile(r"Right"), "Right", "Left"),
    (re.compile(r"left"), "left", "right"),
    (re.compile(r"right"), "right", "left"),
)


def _motion_start(lines: list[str]) -> int:
    """Index of the ``Frame Time`` line."""
    for i, line in enumerate(lines):
        if line.strip().lower().startswith("frame time"):
            return i
    raise ValueError("no 'Frame Time' line: not a BVH file")


def time_warped(text: str, factor: float) -> str:
    """The clip played ``factor`` times faster: every frame kept, ``Frame Time / factor``.

    A dance at B beats/min becomes one at ``factor x B``.
    """
    if not factor > 0:
        raise ValueError(f"factor must be > 0, got {factor!r}")
    lines = text.splitlines()
    i = _motion_start(lines)
    frame_time = float(lines[i].split(":", 1)[1])
    lines[i] = f"Frame Time: {frame_time / factor:.12g}"
    return "\n".join(lines) + "\n"


def swap_side(name: str) -> str:
    """``name`` with left and right exchanged (``lShldr`` <-> ``rShldr``, ``CC_Base_L_Hand``
    <-> ``CC_Base_R_Hand``, ``LeftArm`` <-> ``RightArm``); other names unchanged."""
    for pattern, left, right in _SIDE_PATTERNS:
        if pattern.search(name):
            return pattern.sub(right, name, count=1) if left != right else name
    return name


def mirrored(text: str) -> str:
    """The clip reflected left-right: the dancer's left does what the right did.

    Assumes the file's X axis is the dancer's lateral axis (Y up, facing along Z, as in the
    CMU conversions). The reflection M = diag(-1, 1, 1) turns a rotation R into M R M, which
    for rotations about X, Y, Z is Rx(a), Ry(-b), Rz(-c): so X offsets and positions and Y, Z
    angles change sign, whatever the channel order, and left and right joints swap names.
    """
    lines = text.splitlines()
    start = _motion_start(lines)
    flip: list[bool] = []
    out = []
    for line in lines[:start]:
        words = line.split()
        indent = line[: len(line) - len(line.lstrip())]
        if words and words[0] in ("ROOT", "JOINT") and len(words) == 2:
            line = f"{indent}{words[0]} {swap_side(words[1])}"
        elif words and words[0] == "OFFSET" and len(words) == 4:
            x = float(words[1])
            line = f"{indent}OFFSET {-x:.9g} {words[2]} {words[3]}"
        elif words and words[0] == "CHANNELS":
            flip.extend(name in MIRRORED_CHANNELS for name in words[2:])
        out.append(line)
    out.append(lines[start])
    sign = [-1.0 if f else 1.0 for f in flip]
    for line in lines[start + 1:]:
        words = line.split()
        if len(words) != len(sign):
            out.append(line)
            continue
        pairs = zip(sign, words, strict=True)
        out.append(" ".join(f"{-float(w):.9g}" if s < 0 else w for s, w in pairs))
    return "\n".join(out) + "\n"


def cut(text: str, first: int, stop: int) -> str:
    """Frames ``first`` to ``stop - 1`` of the clip (0-based), ``Frames:`` updated."""
    lines = text.splitlines()
    start = _motion_start(lines)
    rows = [line for line in lines[start + 1:] if line.strip()]
    kept = rows[first:stop]
    if len(kept) < 1:
        raise ValueError(f"frames {first}..{stop - 1} of {len(rows)}: nothing left")
    header = [f"Frames: {len(kept)}" if line.strip().lower().startswith("frames:") else line
              for line in lines[:start]]  # fmt: skip
    return "\n".join([*header, lines[start], *kept]) + "\n"


__all__ = ["cut", "mirrored", "swap_side", "time_warped"]
