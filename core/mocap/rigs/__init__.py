"""Skeleton maps: which node of a motion-capture rig stands for each body-model label.

A rig map is data, one TOML file per rig (this folder holds the bundled ones); supporting a new
skeleton means writing a new file, not code. A file has ``name``, ``description``, ``unit``
(``m``, ``cm``, ``mm``, ``in``, ``ft``, ``asf`` = CMU's ASF length unit, ``auto`` = from the
body's size, or ``arbitrary`` = normalise to a stated height), optionally ``joints`` (every
joint name the rig defines, so detection can tell how much of a skeleton the map explains)
and a ``[labels]`` table mapping each label of :data:`dancebench.mocap.labels.LABELS` to an
expression over node names:

- ``"lShldr"``: the node itself;
- ``"end(lFoot)"``: the End Site below a joint (node ``"lFoot/end"``, see
:mod:`dancebench.mocap.bvh`);
- ``"mid(a, b)"``: the midpoint of two expressions (they may nest).

Node names are matched as written or without a namespace prefix (``mixamorig:Hips``,
``mixamorig7:Hips`` and ``Beta:Hips`` all answer to ``Hips``), so one map serves every
prefix an exporter puts in front.

Detection (:func:`detect_rig`) scores every map that fits (all its nodes exist) by how much of
the skeleton it explains: the share of the skeleton's joints that are in the map's ``joints``,
then the share of the map's ``joints`` found in the skeleton. The best one wins; when none
fits, :mod:`dancebench.mocap.auto_rig` maps the skeleton from its topology and names.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from dancebench.common.errors import SkeletonMapError
from dancebench.common.files import check_regular, read_text
from dancebench.mocap.bvh import END_SITE_SUFFIX
from dancebench.mocap.labels import LABELS

RIG_DIR = Path(__file__).parent
UNITS = ("m", "cm", "mm", "in", "ft", "asf", "auto", "arbitrary")


@dataclass(frozen=True)
class Rig:
    """One rig map.

    Attributes:
        name: Short rig name, e.g. "daz_cmu".
        path: The TOML file it was read from.
        description: One line for humans.
        unit: Length unit of the rig's files, one of :data:`UNITS`.
        labels: Label -> expression, as written in the file.
        joints: Every joint name the rig defines (empty: only those the labels use).
        confidence: How sure the mapping is, 0-1 (1 for a map file; the automatic mapper's
            own estimate otherwise).
    """

    name: str
    path: str
    description: str
    unit: str
    labels: dict[str, str]
    joints: tuple[str, ...] = ()
    confidence: float = 1.0

    @property
    def nodes(self) -> tuple[str, ...]:
        """Every node name the map refers to, sorted."""
        found: set[str] = set()
        for expression in self.labels.values():
            _walk(expression, found)
        return tuple(sorted(found))

    def missing(self, node_names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
        """Nodes this map needs that ``node_names`` lacks (prefixes ignored)."""
        present = node_index(node_names)
        return tuple(n for n in self.nodes if n not in present)

    def evaluate(self, label: str, node_names, positions: np.ndarray) -> np.ndarray:
        """Position of ``label`` from node positions of shape (frames, nodes, 3) -> (frames, 3)."""
        return _evaluate(self.labels[label], node_index(node_names), positions)

    def label_nodes(self, label: str, node_names) -> tuple[int, ...]:
        """Indices of the nodes ``label``'s expression reads."""
        found: set[str] = set()
        _walk(self.labels[label], found)
        index = node_index(node_names)
        return tuple(sorted(index[name] for name in found))

    def explains(self, node_names) -> tuple[float, float]:
        """(share of the skeleton's joints this rig defines, share of the rig's joints present).

        End Sites do not count; prefixes are ignored.
        """
        joints = [strip_prefix(n) for n in node_names if END_SITE_SUFFIX not in n]
        known = set(self.joints) or set(self.nodes)
        hits = sum(1 for name in joints if name in known)
        present = set(joints)
        return hits / max(len(joints), 1), len(known & present) / max(len(known), 1)


def strip_prefix(name: str) -> str:
    """A node name without its namespace prefix: ``"mixamorig7:Hips"`` -> ``"Hips"``; End
    Sites keep their suffix (``"mixamorig:Head/end"`` -> ``"Head/end"``)."""
    head, slash, tail = name.partition("/")
    return head.rsplit(":", 1)[-1].rsplit("|", 1)[-1] + slash + tail


def node_index(node_names) -> dict[str, int]:
    """Name -> node index, each node also under its name without a prefix when that is unique."""
    index = {name: i for i, name in enumerate(node_names)}
    stripped: dict[str, list[int]] = {}
    for i, name in enumerate(node_names):
        stripped.setdefault(strip_prefix(name), []).append(i)
    for name, nodes in stripped.items():
        if len(nodes) == 1:
            index.setdefault(name, nodes[0])
    return index


def _split_call(expression: str) -> tuple[str, list[str]] | None:
    """``"mid(a, end(b))"`` -> ``("mid", ["a", "end(b)"])``; None for a plain name."""
    expression = expression.strip()
    head, paren, rest = expression.partition("(")
    if not paren or head.strip() not in ("mid", "end") or not rest.endswith(")"):
        return None
    args, depth, start, body = [], 0, 0, rest[:-1]
    for i, char in enumerate(body):
        depth += {"(": 1, ")": -1}.get(char, 0)
        if char == "," and depth == 0:
            args.append(body[start:i].strip())
            start = i + 1
    args.append(body[start:].strip())
    return head.strip(), args


def _walk(expression: str, found: set[str]) -> None:
    call = _split_call(expression)
    if call is None:
        found.add(expression.strip())
    elif call[0] == "end":
        found.add(call[1][0] + END_SITE_SUFFIX)
    else:
        for argument in call[1]:
            _walk(argument, found)


def _evaluate(expression: str, index: dict[str, int], positions: np.ndarray) -> np.ndarray:
    call = _split_call(expression)
    if call is None:
        return positions[:, index[expression.strip()]]
    if call[0] == "end":
        return positions[:, index[call[1][0] + END_SITE_SUFFIX]]
    a, b = (_evaluate(argument, index, positions) for argument in call[1])
    return 0.5 * (a + b)


def load_rig(path: str | Path) -> Rig:
    """Read and check one rig map file.

    Raises:
        SkeletonMapError: unreadable TOML, a missing key, an unknown unit, a label that is
            not in the body model, a missing label, or a malformed expression.
    """
    path = str(path)
    text = read_text(path, "rig map", "toml", SkeletonMapError)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SkeletonMapError(f"{path}: invalid TOML: {error}") from error
    for key in ("name", "unit", "labels"):
        if key not in data:
            raise SkeletonMapError(f"{path}: rig map lacks the key {key!r}")
    if data["unit"] not in UNITS:
        raise SkeletonMapError(f"{path}: unit {data['unit']!r} is not one of {', '.join(UNITS)}")
    labels = data["labels"]
    unknown = sorted(set(labels) - set(LABELS))
    missing = [label for label in LABELS if label not in labels]
    if unknown or missing:
        raise SkeletonMapError(
            f"{path}: [labels] must map exactly {', '.join(LABELS)}; "
            f"unknown: {unknown or 'none'}, missing: {missing or 'none'}"
        )
    for label, expression in labels.items():
        call = _split_call(expression) if isinstance(expression, str) else ("?", [])
        bad = not isinstance(expression, str) or not expression.strip()
        if call is not None:
            arity = {"mid": 2, "end": 1}.get(call[0])
            bad = bad or len(call[1]) != arity or not all(call[1])
        if bad:
            raise SkeletonMapError(
                f"{path}: label {label}: bad expression {expression!r}; "
                "use a node name, end(<joint>) or mid(<a>, <b>)"
            )
    joints = data.get("joints", [])
    if not isinstance(joints, list) or not all(isinstance(j, str) and j for j in joints):
        raise SkeletonMapError(f"{path}: joints must be a list of joint names")
    return Rig(
        name=str(data["name"]),
        path=path,
        description=str(data.get("description", "")),
        unit=data["unit"],
        labels={label: labels[label] for label in LABELS},
        joints=tuple(joints),
    )


@cache
def bundled_rigs() -> tuple[Rig, ...]:
    """Every rig map shipped in this folder, sorted by file name (read once)."""
    return tuple(load_rig(path) for path in sorted(RIG_DIR.glob("*.toml")))


#: What a skeleton no rig map fits can do (the end of :func:`detect_rig`'s error).
NO_MAP_ADVICE = f"give a map of your own with --rig FILE.toml (like those in {RIG_DIR})"


def detect_rig(node_names, source: str = "skeleton", rigs: tuple[Rig, ...] | None = None) -> Rig:
    """The rig map that best explains the skeleton (see the module docstring).

    Raises:
        SkeletonMapError: no map fits; names each rig tried and the nodes it lacks.
    """
    rigs = bundled_rigs() if rigs is None else rigs
    fitting = [rig for rig in rigs if not rig.missing(node_names)]
    if fitting:
        # max() keeps the first of equals, so ties go to the file name order
        return max(fitting, key=lambda rig: rig.explains(node_names))
    reports = []
    for rig in rigs:
        missing = rig.missing(node_names)
        shown = ", ".join(missing[:3]) + (
            f", ... ({len(missing)} in all)" if len(missing) > 3 else ""
        )
        reports.append(f"{rig.name} lacks {shown}")
    raise SkeletonMapError(
        f"{source}: skeleton matches no rig map ({'; '.join(reports)}); {NO_MAP_ADVICE}"
    )


def check_rig_choice(rig: str, option: str = "--rig") -> str:
    """``rig`` as given on a command line: "auto", a bundled rig name or a readable map file
    (checked now, so a bad one is a one-line error before any work). Returns it, a path made
    absolute."""
    if rig == "auto":
        return rig
    if rig.endswith(".toml"):
        path = check_regular(rig, "rig map file", SkeletonMapError, prefix=f"{option}: ")
        load_rig(path)
        return str(path.resolve())
    names = [r.name for r in bundled_rigs()]
    if rig not in names:
        raise SkeletonMapError(
            f"{option}: unknown rig {rig!r}; bundled rigs: {', '.join(names)}, auto, "
            "or a path to a .toml map"
        )
    return rig


def resolve_rig(joint_names, rig: Rig | str | Path | None = None, source="skeleton") -> Rig:
    """A rig map from a :class:`Rig`, a bundled rig name, a TOML path, or None (detect).

    Raises:
        SkeletonMapError: unknown rig name, or a map whose nodes the skeleton lacks.
    """
    if rig is None:
        return detect_rig(joint_names, source)
    if isinstance(rig, str) and not rig.endswith(".toml") and rig == "auto":
        raise SkeletonMapError("rig 'auto' needs the motion: use dancebench.mocap.load")
    if isinstance(rig, str) and not rig.endswith(".toml"):
        named = {r.name: r for r in bundled_rigs()}
        if rig not in named:
            raise SkeletonMapError(
                f"unknown rig {rig!r}; bundled rigs: {', '.join(named)} (or a path to a "
                f".toml map like those in {RIG_DIR})"
            )
        rig = named[rig]
    elif not isinstance(rig, Rig):
        rig = load_rig(rig)
    missing = rig.missing(joint_names)
    if missing:
        raise SkeletonMapError(
            f"{source}: rig map {rig.name} needs nodes it lacks: {', '.join(missing)}"
        )
    return rig
