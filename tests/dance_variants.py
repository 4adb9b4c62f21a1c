"""Dances the bundle does not contain, made from its clips by rewriting the BVH text:
time-warped (Frame Time scaled), mirrored left <-> right, cut to their first seconds."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

_NAME = re.compile(r"^(\s*)(ROOT|JOINT)(\s+)(\S+)(.*)$")


def _lines(path: Path) -> tuple[list[str], int]:
    lines = Path(path).read_text().splitlines()
    motion = next(k for k, line in enumerate(lines) if line.strip() == "MOTION")
    return lines, motion


def _header_index(lines: list[str], start: int, key: str) -> int:
    return next(k for k in range(start, len(lines)) if lines[k].strip().startswith(key))


def time_warped(path: Path, factor: float, out: Path) -> Path:
    """The clip played ``factor`` times as long: every frame lasts ``factor`` x as long."""
    lines, motion = _lines(path)
    k = _header_index(lines, motion, "Frame Time:")
    old = float(lines[k].split(":", 1)[1])
    lines[k] = f"Frame Time: {old * factor:.9g}"
    out.write_text("\n".join(lines) + "\n")
    return out


def cut(path: Path, seconds: float, out: Path) -> Path:
    """The clip's first ``seconds`` [s]."""
    lines, motion = _lines(path)
    frames_at = _header_index(lines, motion, "Frames:")
    time_at = _header_index(lines, motion, "Frame Time:")
    frame_time = float(lines[time_at].split(":", 1)[1])
    first = time_at + 1
    keep = min(int(np.floor(seconds / frame_time)) + 1, len(lines) - first)
    lines[frames_at] = f"Frames: {keep}"
    out.write_text("\n".join(lines[: first + keep]) + "\n")
    return out


def swap_side(name: str) -> str:
    """``CC_Base_L_Thigh`` <-> ``CC_Base_R_Thigh``, ``lShldr`` <-> ``rShldr``,
    ``leftEye`` <-> ``rightEye``; names without a side stay."""
    for a, b in (("_L_", "_R_"), ("Left", "Right"), ("left", "right")):
        if a in name:
            return name.replace(a, b)
        if b in name:
            return name.replace(b, a)
    if re.match(r"^[lr][A-Z]", name):
        return {"l": "r", "r": "l"}[name[0]] + name[1:]
    return name


def mirrored(path: Path, out: Path) -> Path:
    """The clip reflected through its sagittal plane, left and right joints renamed: the
    mirror image dance. The lateral axis is the one along which the left and right joints'
    offsets differ most; a reflection M keeps rotations about that axis and negates those
    about the other two (M R M), and negates the lateral coordinate of offsets and positions."""
    lines, motion = _lines(path)
    names, offsets, channels = [], {}, []
    current = None
    for line in lines[:motion]:
        match = _NAME.match(line)
        words = line.split()
        if match:
            current = match[4]
            names.append(current)
        elif words[:2] == ["End", "Site"]:
            current = None
        elif words and words[0] == "OFFSET" and current is not None:
            offsets[current] = np.array([float(v) for v in words[1:4]])
        elif words and words[0] == "CHANNELS":
            channels += [(current, c) for c in words[2:]]
    pairs = [(n, swap_side(n)) for n in names if swap_side(n) != n and swap_side(n) in offsets]
    spread = sum(np.abs(offsets[a] - offsets[b]) for a, b in pairs)
    axis = "XYZ"[int(np.argmax(spread))]
    sign = np.array([-1.0 if (c == f"{axis}position" or (c.endswith("rotation")
                                                        and c[0] != axis)) else 1.0
                     for _, c in channels])  # fmt: skip
    out_lines = []
    for line in lines[:motion]:
        match = _NAME.match(line)
        words = line.split()
        if match:
            line = f"{match[1]}{match[2]}{match[3]}{swap_side(match[4])}{match[5]}"
        elif words and words[0] == "OFFSET":
            values = [float(v) for v in words[1:4]]
            values["XYZ".index(axis)] *= -1.0
            indent = line[: len(line) - len(line.lstrip())]
            line = indent + "OFFSET " + " ".join(f"{v:.9g}" for v in values)
        out_lines.append(line)
    time_at = _header_index(lines, motion, "Frame Time:")
    out_lines += lines[motion : time_at + 1]
    for line in lines[time_at + 1 :]:
        if line.strip():
            values = np.array([float(v) for v in line.split()]) * sign
            out_lines.append(" ".join(f"{v:.9g}" for v in values))
    out.write_text("\n".join(out_lines) + "\n")
    return out
