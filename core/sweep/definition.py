"""A sweep's definition: clips x robots x seeds x variabilities, every case through the same
backends and modes; and the cases it expands to, each with a readable folder and an identity.

A *case* is one dance (a clip with its meter options, one seed, one variability) run through
all of the sweep's backends in all of its modes, in one worker process: exactly what
``dancebench run`` does, so a case folder is a ``run`` results folder. Backends are not split
into separate cases because they share the dance (trajectory, NAOqi export) and the
cross-engine agreement is measured between them.

A case's *identity* is everything that decides its result, with input files by name and
SHA-256 (not by path, so a moved clip or sweep folder still matches); its *key* is the SHA-256
of that identity. Resume compares the key against the one derived from a finished case's
``metrics.json``, so a changed clip, beat file or option is never mistaken for finished.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from dancebench.common.errors import DanceBenchError
from dancebench.run.choices import DANCES
from dancebench.run.pipeline import DanceInputs
from dancebench.run.provenance import sha256


@dataclass(frozen=True)
class Case:
    """One dance through the sweep's backends and modes, and where its results go."""

    inputs: DanceInputs  #: mocap path absolute, so metrics.json is the same on every worker
    backends: tuple[str, ...]
    modes: tuple[str, ...]
    folder: str  #: relative to the sweep folder: ``<clip stem>/seed<N>-var<V>``
    identity: dict = field(compare=False)  #: see :func:`case_identity`
    key: str = ""  #: SHA-256 of ``identity``


@dataclass(frozen=True)
class SweepDefinition:
    """The sweep's axes. ``clips`` are :class:`DanceInputs` templates (clip + meter + fps);
    each case takes one and sets its seed and variability."""

    clips: tuple[DanceInputs, ...]
    seeds: tuple[int, ...]
    variabilities: tuple[float, ...]
    backends: tuple[str, ...]
    modes: tuple[str, ...]  #: of dancebench.run.benchmark.MODES
    source: str | None = None  #: the TOML file it was read from, if any
    robots: tuple[str, ...] = ("nao",)  #: dancebench.robots.registry names

    def cases(self) -> list[Case]:
        """Every case, clip-major then robot, seed and variability (the summary's order)."""
        digests: dict[str, dict | None] = {}
        out = []
        for clip in self.clips:
            for robot in self.robots:
                for seed in self.seeds:
                    for variability in self.variabilities:
                        inputs = dataclasses.replace(clip, seed=seed, variability=variability,
                                                     robot=robot)  # fmt: skip
                        identity = case_identity(inputs, self.backends, self.modes, digests)
                        out.append(Case(inputs, self.backends, self.modes, case_folder(inputs),
                                        identity, identity_key(identity)))  # fmt: skip
        return out

    def record(self) -> dict:
        """The definition as JSON data (``sweep.json``)."""
        return {
            "source": self.source,
            "clips": [
                {
                    "mocap": str(c.mocap),
                    "fps": c.fps,
                    "beats": c.meter.beats,
                    "bpm": c.meter.bpm,
                    "offset_s": c.meter.offset_s,
                    "beats_per_bar": c.meter.beats_per_bar,
                    "retarget": c.retarget,
                    "balance": c.balance,
                    "repair_collisions": c.repair_collisions,
                    "audio": c.meter.audio,
                    "audio_offset_s": c.meter.audio_offset_s,
                    # (only when given: a sweep folder written before them still resumes)
                    **({"bpm_range": list(c.meter.bpm_range)} if c.meter.bpm_range else {}),
                    **({"meter_from": c.meter.meter_from} if c.meter.meter_from else {}),
                    # another dance or rig is another sweep: without them here a --dance
                    # paper sweep took a refined sweep's folder for its own and replaced its
                    # complete cases one by one, without --overwrite
                    **({"dance": c.dance} if c.dance != DANCES[0] else {}),
                    **({"rig": c.rig} if c.rig is not None else {}),
                }
                for c in self.clips
            ],  # fmt: skip
            # (only beside NAO: a NAO-only sweep folder written before robots still resumes)
            **({"robots": list(self.robots)} if self.robots != ("nao",) else {}),
            "seeds": seeds_record(self.seeds),
            "variability": list(self.variabilities),
            "backends": list(self.backends),
            "modes": list(self.modes),
        }


def seeds_record(seeds) -> list | dict:
    """The seeds as JSON data: a list, or ``{"from", "to"}`` for a range (never expanded)."""
    if isinstance(seeds, range) and seeds.step == 1 and len(seeds) > 1:
        return {"from": seeds.start, "to": seeds.stop - 1}
    return list(seeds)


def same_definition(a: dict, b: dict) -> bool:
    """Whether two ``record()`` documents define the same sweep (where it was read from, a
    TOML file or the command line, does not matter)."""
    def strip(record):
        return {k: v for k, v in record.items() if k != "source"}

    return json.dumps(strip(a), sort_keys=True) == json.dumps(strip(b), sort_keys=True)


def number_text(value: float) -> str:
    """Shortest text that reads back as ``value``: 1.0 -> "1", 0.5 -> "0.5" (folder names)."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def case_folder(inputs: DanceInputs) -> str:
    """``<clip stem>/seed<N>-var<V>`` (NAO) or ``<clip stem>/<robot>/seed<N>-var<V>``:
    stable, readable, and unique within a sweep."""
    robot = "" if inputs.robot == "nao" else f"{inputs.robot}/"
    return (f"{Path(inputs.mocap).stem}/{robot}seed{inputs.seed}-var"
            f"{number_text(inputs.variability)}")


def _file_identity(path, digests: dict) -> dict | None:
    if path is None:
        return None
    key = str(path)
    if key not in digests:
        digests[key] = {"name": Path(path).name, "sha256": sha256(path)}
    return digests[key]


def case_identity(inputs: DanceInputs, backends, modes, digests: dict | None = None) -> dict:
    """What decides a case's result: :func:`dancebench.run.benchmark.inputs_record` with the files
    by name + SHA-256 (``digests`` caches hashes)."""
    from dancebench.run.benchmark import inputs_record

    digests = {} if digests is None else digests
    return inputs_record(inputs, backends, modes, lambda path: _file_identity(path, digests))


def identity_from_record(inputs_record: dict) -> dict:
    """The identity of a finished case, from the ``inputs`` block of its metrics.json."""

    def file(record):
        return None if record is None else {"name": record["name"], "sha256": record["sha256"]}

    rig = inputs_record.get("rig")
    return {**inputs_record, "mocap": file(inputs_record["mocap"]),
            "beats": file(inputs_record["beats"]),
            "audio": file(inputs_record.get("audio")),
            "meter_from": file(inputs_record.get("meter_from")),
            **({"rig": file(rig)} if isinstance(rig, dict) else {})}  # fmt: skip


def identity_key(identity: dict) -> str:
    """SHA-256 (hex) of the identity's canonical JSON."""
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def check_unique_folders(cases: list[Case]) -> None:
    """Two different clips with one file stem would share a folder: refuse, naming both."""
    seen: dict[str, Case] = {}
    for case in cases:
        other = seen.setdefault(case.folder, case)
        if other is not case:
            raise DanceBenchError(
                f"clips: {other.inputs.mocap} and {case.inputs.mocap} would share the case "
                f"folder {case.folder!r}; give each clip once, with a distinct file name"
            )
