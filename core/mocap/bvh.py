"""BVH (Biovision hierarchy) parser: skeleton, channels, offsets and the raw motion array.

This module only reads the file; it does no kinematics and no unit or axis conversion, so
everything it returns is in the file's own units and its own (usually Y-up) axes. Forward
kinematics lives in :mod:`dancebench.mocap.skeleton_fk`, units and z-up in
:mod:`dancebench.mocap.load`.

Conventions kept from the file, as the BVH format defines them:

- Each joint's CHANNELS line lists its channels in the order the motion columns store them.
  Rotation channels, in that listed order, compose intrinsically:
  ``R_local = R_c1(a1) @ R_c2(a2) @ R_c3(a3)`` (e.g. ``Zrotation Xrotation Yrotation`` gives
  ``Rz @ Rx @ Ry``). Any order and any subset of the six channel names is accepted.
- Position channels are added to the joint's OFFSET (the joint sits at ``OFFSET + position``
  in its parent's frame). This is what the CC rig needs: its root OFFSET (0, 105.21, 0) cm
  is the rest height and the position channels are relative to it. Readers that let the
  channels replace the OFFSET (bvhio does) put that rig's feet ~1 m below the floor.
- Every ``End Site`` becomes a node of its own, named ``"<parent>/end"``, with no channels,
  so that tips (toes, head top) are available to forward kinematics like any joint.

Every problem raises :class:`dancebench.common.errors.MocapFormatError` with a message
``"<file>:<line>: <problem>"``, before anything is returned.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn, cast

import numpy as np

from dancebench.common.errors import MocapFormatError
from dancebench.common.files import read_bytes

#: the largest magnitude a motion value may have: 1 km in millimetres, 2778 turns in degrees.
#: Larger ones are not a body's motion, and squared in the kinematics they overflow.
MAX_VALUE = 1e6

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
CHANNEL_NAMES = POSITION_CHANNELS + ROTATION_CHANNELS
END_SITE_SUFFIX = "/end"


@dataclass(frozen=True)
class BvhFile:
    """A parsed BVH file, in the file's units and axes.

    Attributes:
        path: The file the data came from.
        names: Node names in file order (depth first); End Sites are ``"<parent>/end"``.
        parents: Parent index of each node, -1 for the root; always ``parents[i] < i``.
        offsets: OFFSET of each node in its parent's frame. Shape (nodes, 3), file units.
        channels: Channel names of each node, in file order (empty for End Sites).
        channel_start: Column in ``motion`` of each node's first channel.
        motion: The MOTION rows as stored: positions in file units, rotations in degrees.
            Shape (frames, total channels). Read-only.
        frame_time: The header's ``Frame Time`` [s].
        frame_time_text: The same, as written (its digits say how precise it is).
    """

    path: str
    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    channel_start: tuple[int, ...]
    motion: np.ndarray
    frame_time: float
    frame_time_text: str

    @property
    def n_frames(self) -> int:
        return self.motion.shape[0]

    @property
    def frame_rate(self) -> float:
        """``1 / Frame Time`` [1/s], snapped to a whole rate the printed digits allow.

        Exporters print 1/120 s as ``0.008333``; taken literally that is 120.0048 fps, and
        times drift by 0.5 ms over the 14 s salsa clips. If some whole number ``n`` has
        ``1/n`` within half a unit of the last printed digit (and within 0.1 %), the rate is
        ``n``.
        """
        _, _, decimals = self.frame_time_text.lower().partition(".")
        if "e" in decimals or not decimals.isdigit():
            return 1.0 / self.frame_time
        half_digit = 0.5 * 10.0 ** -len(decimals)
        whole = round(1.0 / self.frame_time)
        close = abs(whole * self.frame_time - 1.0) < 1e-3
        if whole > 0 and close and abs(1.0 / whole - self.frame_time) <= half_digit:
            return float(whole)
        return 1.0 / self.frame_time

    def column(self, node: str, channel: str) -> int:
        """Motion column of ``channel`` of ``node`` (raises KeyError if it has none)."""
        i = self.names.index(node)
        return self.channel_start[i] + self.channels[i].index(channel)


class _Tokens:
    """Whitespace tokens of the HIERARCHY section, each with its 1-based line number."""

    def __init__(self, path: str, lines: list[str]):
        self.path = path
        self.items: list[tuple[str, int]] = []
        self.pos = 0
        self.motion_line = None  # line index (0-based) of the MOTION keyword
        for index, line in enumerate(lines):
            words = line.split()
            if words[:1] == ["MOTION"]:
                self.motion_line = index
                if len(words) > 1:
                    self.error(index + 1, f"unexpected text after MOTION: {words[1]!r}")
                break
            self.items.extend((word, index + 1) for word in words)
        self.last_line = (self.motion_line + 1) if self.motion_line is not None else len(lines)

    def error(self, line: int, problem: str) -> NoReturn:
        raise MocapFormatError(f"{self.path}:{line}: {problem}")

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            where = "before MOTION" if self.motion_line is not None else "(truncated file?)"
            self.error(self.last_line, f"unexpected end of hierarchy {where}: expected {what}")
        item = self.items[self.pos]
        self.pos += 1
        return item

    def expect(self, word: str) -> int:
        token, line = self.next(repr(word))
        if token != word:
            self.error(line, f"expected {word!r}, found {token!r}")
        return line

    def number(self, what: str) -> float:
        token, line = self.next(what)
        try:
            value = float(token)
        except ValueError:
            self.error(line, f"{what} must be a number, found {token!r}")
        if not np.isfinite(value):
            self.error(line, f"{what} is not finite: {token!r}")
        if abs(value) > MAX_VALUE:
            self.error(line, f"{what} {token} is beyond +-{MAX_VALUE:g} (no body has it)")
        return value

    def name(self, keyword: str, line: int) -> str:
        """The joint name after ROOT/JOINT: the rest of ``line`` up to a ``{``.

        Names may contain spaces; a ``{`` on the same line is left for the caller.
        """
        words = []
        while self.pos < len(self.items) and self.items[self.pos][1] == line:
            if self.items[self.pos][0] == "{":
                break
            words.append(self.items[self.pos][0])
            self.pos += 1
        if not words:
            self.error(line, f"{keyword} without a name")
        return " ".join(words)


class _Skeleton:
    def __init__(self) -> None:
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float]] = []
        self.channels: list[tuple[str, ...]] = []


def _parse_offset(tokens: _Tokens) -> tuple[float, float, float]:
    tokens.expect("OFFSET")
    return cast(tuple[float, float, float],
                tuple(tokens.number(f"OFFSET {axis}") for axis in "xyz"))  # fmt: skip


def _parse_channels(tokens: _Tokens) -> tuple[str, ...]:
    keyword, line = tokens.next("CHANNELS")
    if keyword != "CHANNELS":
        tokens.error(line, f"expected 'CHANNELS', found {keyword!r}")
    count, _ = tokens.next("a channel count")
    if not count.isdigit():
        tokens.error(line, f"CHANNELS must be followed by a channel count, found {count!r}")
    names = []
    # Channel names follow on the same line; a joint may continue there ("... } JOINT").
    while tokens.pos < len(tokens.items):
        word, word_line = tokens.items[tokens.pos]
        if word_line != line or not word.endswith(("position", "rotation")):
            break
        names.append(word)
        tokens.pos += 1
    if int(count) != len(names):
        tokens.error(line, f"CHANNELS declares {count} channels but lists {len(names)}")
    for name in names:
        if name not in CHANNEL_NAMES:
            tokens.error(line, f"unknown channel {name!r}; valid: {', '.join(CHANNEL_NAMES)}")
    if len(set(names)) != len(names):
        tokens.error(line, f"duplicate channel in {' '.join(names)}")
    return tuple(names)


#: Deepest joint nesting read (real skeletons are a few tens deep); deeper is refused with a
#: line rather than exhausting Python's recursion limit (~1000 frames).
MAX_DEPTH = 256


def _parse_joint(tokens: _Tokens, skeleton: _Skeleton, name: str, line: int, parent: int,
                 depth: int = 0):  # fmt: skip
    if depth > MAX_DEPTH:
        tokens.error(line, f"joint {name!r} is nested {depth} levels deep; at most {MAX_DEPTH} "
                           "are read")  # fmt: skip
    if name in skeleton.names:
        tokens.error(line, f"duplicate joint name {name!r}")
    index = len(skeleton.names)
    skeleton.names.append(name)
    skeleton.parents.append(parent)
    tokens.expect("{")
    skeleton.offsets.append(_parse_offset(tokens))
    skeleton.channels.append(_parse_channels(tokens))
    n_end_sites = 0
    while True:
        token, line = tokens.next(f"JOINT, End Site or the '}}' closing {name!r}")
        if token == "}":
            return
        if token == "JOINT":
            _parse_joint(tokens, skeleton, tokens.name("JOINT", line), line, index, depth + 1)
        elif token == "End":
            tokens.expect("Site")
            n_end_sites += 1
            suffix = END_SITE_SUFFIX + ("" if n_end_sites == 1 else str(n_end_sites))
            skeleton.names.append(name + suffix)
            skeleton.parents.append(index)
            tokens.expect("{")
            skeleton.offsets.append(_parse_offset(tokens))
            skeleton.channels.append(())
            tokens.expect("}")
        else:
            tokens.error(line, f"expected JOINT, End Site or '}}', found {token!r}")


def _parse_hierarchy(path: str, lines: list[str]) -> tuple[_Skeleton, int]:
    """Parse HIERARCHY; returns the skeleton and the 0-based index of the MOTION line."""
    tokens = _Tokens(path, lines)
    first, line = tokens.next("HIERARCHY")
    if first != "HIERARCHY":
        tokens.error(line, f"expected 'HIERARCHY' at the start of the file, found {first!r}")
    keyword, line = tokens.next("ROOT")
    if keyword != "ROOT":
        tokens.error(line, f"expected 'ROOT', found {keyword!r}")
    skeleton = _Skeleton()
    _parse_joint(tokens, skeleton, tokens.name("ROOT", line), line, -1)
    if tokens.pos < len(tokens.items):
        token, line = tokens.items[tokens.pos]
        problem = "only one ROOT is supported" if token == "ROOT" else f"unexpected {token!r}"
        tokens.error(line, f"{problem} after the root joint's closing '}}'")
    if tokens.motion_line is None:
        tokens.error(len(lines), "missing MOTION section")
    return skeleton, tokens.motion_line


def _parse_header(path: str, lines: list[str], motion_line: int) -> tuple[int, str, int]:
    """Parse ``Frames:`` and ``Frame Time:``; returns (frames, frame time text, first data line)."""
    index = motion_line + 1
    header: list[tuple[int, list[str]]] = []
    while len(header) < 2:
        if index >= len(lines):
            raise MocapFormatError(
                f"{path}:{index}: missing {'Frames:' if not header else 'Frame Time:'} line "
                "after MOTION (truncated file?)"
            )
        if lines[index].strip():
            header.append((index + 1, lines[index].split()))
        index += 1
    (frames_line, frames_words), (time_line, time_words) = header
    if frames_words[:1] != ["Frames:"] or len(frames_words) != 2:
        raise MocapFormatError(f"{path}:{frames_line}: expected 'Frames: <count>'")
    try:
        frames = int(frames_words[1])
    except ValueError:
        raise MocapFormatError(
            f"{path}:{frames_line}: frame count must be an integer, found {frames_words[1]!r}"
        ) from None
    if frames <= 0:
        raise MocapFormatError(f"{path}:{frames_line}: zero frames (Frames: {frames})")
    if time_words[:2] != ["Frame", "Time:"] or len(time_words) != 3:
        raise MocapFormatError(f"{path}:{time_line}: expected 'Frame Time: <seconds>'")
    try:
        frame_time = float(time_words[2])
    except ValueError:
        raise MocapFormatError(
            f"{path}:{time_line}: Frame Time must be a number, found {time_words[2]!r}"
        ) from None
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise MocapFormatError(f"{path}:{time_line}: Frame Time must be > 0, found {frame_time}")
    return frames, time_words[2], index


def _parse_motion(
    path: str, lines: list[str], first: int, frames: int, skeleton: _Skeleton
) -> np.ndarray:
    n_channels = sum(len(c) for c in skeleton.channels)
    try:
        # numpy's C reader is ~2x faster than float() per token, but on failure it says
        # nothing this module wants to say; then the careful path below finds the line.
        motion = np.loadtxt(lines[first:], dtype=np.float64, comments=None, ndmin=2)
        fast = motion.shape == (frames, n_channels)
    except ValueError:
        fast = False
    if not fast:
        motion = _parse_motion_carefully(path, lines, first, frames, n_channels)
    bad = ~(np.abs(motion) <= MAX_VALUE)  # NaN and inf too
    if bad.any():
        row, column = np.argwhere(bad)[0]
        number = [i + 1 for i in range(first, len(lines)) if lines[i].strip()][row]
        node, channel = _column_owner(skeleton, int(column))
        value = motion[row, column]
        what = "non-finite value" if not np.isfinite(value) else (
            f"value beyond +-{MAX_VALUE:g} (no capture of a body has it)")
        raise MocapFormatError(f"{path}:{number}: {what} {value:g} in {node} {channel} "
                               f"(value {column + 1})")  # fmt: skip
    return motion


def _parse_motion_carefully(
    path: str, lines: list[str], first: int, frames: int, n_channels: int
) -> np.ndarray:
    """Parse motion rows token by token, raising on the first line that is wrong."""
    rows = [(i + 1, line) for i, line in enumerate(lines[first:], start=first) if line.strip()]
    if len(rows) < frames:
        last = rows[-1][0] if rows else first
        raise MocapFormatError(
            f"{path}:{last + 1}: truncated file: header says {frames} frames, "
            f"found {len(rows)} motion lines"
        )
    if len(rows) > frames:
        raise MocapFormatError(
            f"{path}:{rows[frames][0]}: more motion lines than the header's {frames} frames"
        )
    words = [line.split() for _, line in rows]
    for (number, _), row in zip(rows, words, strict=True):
        if len(row) != n_channels:
            raise MocapFormatError(
                f"{path}:{number}: expected {n_channels} values (the hierarchy's channel "
                f"count), found {len(row)}"
            )
        for column, word in enumerate(row):
            try:
                float(word)
            except ValueError:
                raise MocapFormatError(
                    f"{path}:{number}: value {column + 1} is not a number: {word!r}"
                ) from None
    return np.array(words, dtype=np.float64)


def _column_owner(skeleton: _Skeleton, column: int) -> tuple[str, str]:
    for name, channels in zip(skeleton.names, skeleton.channels, strict=True):
        if column < len(channels):
            return name, channels[column]
        column -= len(channels)
    raise IndexError(column)


def read_bvh(path: str | Path) -> BvhFile:
    """Read a BVH file into a :class:`BvhFile` (file units, file axes, rotations in degrees).

    Raises:
        MocapFormatError: ``"<file>:<line>: <problem>"`` for an unreadable file, a malformed
            hierarchy, a missing MOTION section, zero frames, a Frame Time <= 0, a truncated
            motion section, a wrong number of values on a line, or a non-numeric/NaN/inf value.
    """
    path = str(path)
    data = read_bytes(path, "BVH file", "bvh", MocapFormatError)
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark is accepted
    except UnicodeDecodeError as error:
        raise MocapFormatError(f"{path}:0: not a text BVH file ({error.reason})") from error
    lines = text.splitlines()
    if not any(line.strip() for line in lines):
        raise MocapFormatError(f"{path}:1: empty file")
    skeleton, motion_line = _parse_hierarchy(path, lines)
    frames, frame_time, first = _parse_header(path, lines, motion_line)
    motion = _parse_motion(path, lines, first, frames, skeleton)
    motion.setflags(write=False)
    offsets = np.array(skeleton.offsets, dtype=np.float64)
    offsets.setflags(write=False)
    starts = np.concatenate([[0], np.cumsum([len(c) for c in skeleton.channels])[:-1]])
    return BvhFile(
        path=path,
        names=tuple(skeleton.names),
        parents=tuple(skeleton.parents),
        offsets=offsets,
        channels=tuple(skeleton.channels),
        channel_start=tuple(int(s) for s in starts),
        motion=motion,
        frame_time=float(frame_time),
        frame_time_text=frame_time,
    )
