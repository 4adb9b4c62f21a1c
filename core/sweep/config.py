"""A :class:`~dancebench.sweep.definition.SweepDefinition` from the command line and/or a TOML file.

TOML (every key optional; paths relative to the TOML file's folder; a bare name such as
``cmu_05_03_modern_dance_cc`` is a bundled clip)::

    clips = ["cmu_05_03_modern_dance_cc.bvh",                  # default: every bundled clip
             {path = "mine/waltz.bvh", beats = "mine/waltz.beats", beats_per_bar = 3},
             {path = "mine/samba.bvh", rig = "mixamo"},   # rig: a bundled map, "auto" or a .toml
             {path = "mine/salsa.bvh", audio = "mine/salsa.flac", audio_offset = 3.2}]
    seeds = [0, 1, 2]                                          # or "0-2", as --seeds; default [0]
    robots = ["nao", "op3", "g1"]                            # or "nao,g1", as --robot; default nao
    rig = "daz_cmu"                # every clip's rig map, unless a clip names its own
    variability = [0.5, 1.0]                                   # default [1.0]
    backends = ["pybullet", "mujoco", "dart"]                  # default: all three
    mode = "kinematic"                                         # kinematic | dynamic | both
    fps = 120.0                    # these apply to every clip that does not set its own
    bpm = 110.0
    offset = 0.25
    beats = "one.beats"
    beats_per_bar = 2
    audio = "song.wav"             # instead of beats/bpm: beats tracked from the music
    audio_offset = 12.5            # where the clips start in the song [s] (default 0)
    bpm_range = "150-220"          # the tempi the motion estimate may choose [beats/min]
    meter_from = "partner.bvh"     # instead: the meter estimated from a partner's clip

Options given on the command line replace the TOML's top-level values; a clip's own values
replace both. A clip that names its own meter source (``beats``, ``bpm``, ``audio`` or
``meter_from``) drops the one it would inherit. Errors name the file and the field, before
anything is written; an ``audio`` file that is not audio too (a song shorter than its clip
fails that case).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import re
import tomllib
from pathlib import Path

from dancebench.common.errors import DanceBenchError
from dancebench.common.files import check_regular, read_text
from dancebench.sweep.definition import SweepDefinition, check_unique_folders

TOP_KEYS = ("clips", "robots", "seeds", "variability", "backends", "mode", "fps", "bpm", "offset",
            "beats", "beats_per_bar", "dance", "retarget", "balance", "repair_collisions",
            "audio", "audio_offset", "bpm_range", "meter_from", "rig")  # fmt: skip
#: how the key-poses become a trajectory, and the defaults `dancebench run` has
METHOD_DEFAULTS = {"dance": "refined", "retarget": "analytic", "balance": False,
                   "repair_collisions": False}  # fmt: skip
CLIP_KEYS = ("path", "fps", "bpm", "offset", "beats", "beats_per_bar", "rig", "audio",
             "audio_offset", "bpm_range", "meter_from")
METER_KEYS = ("fps", "bpm", "offset", "beats", "beats_per_bar", "audio", "audio_offset",
              "bpm_range", "meter_from")
_PATHS = ("beats", "audio", "meter_from")  #: meter keys that name a file
DEFAULT_MODE = "both"  # as `dancebench run`


def resolve_clip(text: str, base: Path | None, field: str) -> Path:
    """A clip path: relative to ``base`` (a TOML file's folder) or the current folder, else a
    bundled clip's name. Absolute, so every worker records the same path."""
    from dancebench.data import bundled_clip, clip_names

    candidates = [Path(text)] if base is None or Path(text).is_absolute() else [base / text]
    for candidate in candidates:
        if candidate.exists():
            return check_regular(candidate, "motion-capture file", prefix=f"{field}: ").resolve()
    bundled = bundled_clip(text)
    if bundled is not None:
        return bundled.resolve()
    raise DanceBenchError(f"{field}: {text}: no such motion-capture file, nor a bundled clip "
                          f"({clip_names()})")  # fmt: skip


#: the most cases a sweep may have (clips x seeds x variabilities); a bigger one is refused
#: before anything is built (``--seeds 0-1000000000`` would be a billion cases)
MAX_CASES = 100_000


def parse_seeds(text: str, field: str = "--seeds") -> list[int]:
    """``"0,1,5-7"`` -> ``[0, 1, 5, 6, 7]`` (ranges inclusive; seeds are >= 0). The ranges are
    counted before they are expanded: more than :data:`MAX_CASES` seeds are refused."""
    ranges: list[range] = []
    for word in (w.strip() for w in text.split(",")):
        if not word:
            continue
        match = re.fullmatch(r"(-?\d+)(?:-(\d+))?", word)
        if match is None:
            raise DanceBenchError(f"{field}: {word!r} is not a seed; give whole numbers >= 0, "
                                  "e.g. 0,1,2 or 0-9")  # fmt: skip
        low = int(match[1])
        high = low if match[2] is None else int(match[2])
        if high < low:
            raise DanceBenchError(f"{field}: empty range {word!r}")
        ranges.append(range(low, high + 1))
    # counted by arithmetic: len() of a range past 2**63 raises OverflowError
    _check_count(sum(r.stop - r.start for r in ranges), field)
    return check_seeds([seed for r in ranges for seed in r], field)


def _check_count(n: int, field: str) -> None:
    if n > MAX_CASES:
        raise DanceBenchError(f"{field}: {n} seeds; a sweep has at most {MAX_CASES} cases "
                              "(clips x seeds x variabilities): give fewer")  # fmt: skip


def parse_robots(value, field: str) -> list[str]:
    """``"nao,op3"`` (or a TOML list) -> ``["nao", "op3"]``, each a known robot, once."""
    from dancebench.robots.registry import ROBOT_NAMES

    names = ([n.strip() for n in value.split(",")] if isinstance(value, str)
             else [str(n) for n in _listed(value)])  # fmt: skip
    if not names or not all(names):
        raise DanceBenchError(f"{field}: give robot names separated by commas, e.g. nao,op3")
    unknown = [n for n in names if n not in ROBOT_NAMES]
    if unknown:
        raise DanceBenchError(f"{field}: unknown robot {', '.join(map(repr, unknown))}; known "
                              f"robots: {', '.join(ROBOT_NAMES)}")  # fmt: skip
    return list(dict.fromkeys(names))


def check_seeds(seeds: list, field: str) -> list[int]:
    _check_count(len(seeds), field)
    if not seeds:
        raise DanceBenchError(f"{field} is empty")
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            # The key-pose streams are numpy default_rng([seed, joint]): no negative seeds.
            raise DanceBenchError(f"{field}: seeds are whole numbers >= 0, got {seed!r}")
    return list(dict.fromkeys(seeds))


def parse_numbers(text: str, field: str = "--variability") -> list[float]:
    """``"0.5,1"`` -> ``[0.5, 1.0]``."""
    values = []
    for word in (w.strip() for w in text.split(",")):
        if word:
            try:
                values.append(float(word))
            except ValueError:
                raise DanceBenchError(f"{field}: {word!r} is not a number") from None
    return check_variabilities(values, field)


def check_variabilities(values: list, field: str) -> list[float]:
    if not values:
        raise DanceBenchError(f"{field} is empty")
    for value in values:
        if isinstance(value, bool) or not isinstance(value, int | float) or not (
                math.isfinite(value) and value >= 0):  # fmt: skip
            raise DanceBenchError(f"{field}: variability must be a number >= 0, got {value!r}")
    return list(dict.fromkeys(float(v) for v in values))


def _number(source: str, field: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DanceBenchError(f"{source}: {field}: expected a number, got {value!r}")
    return float(value)


def _toml_meter(source: str, prefix: str, table: dict, base: Path) -> dict:
    """The meter/fps keys of a TOML table, typed; ``beats`` resolved against ``base``."""
    out: dict[str, object] = {}
    for key in METER_KEYS:
        if key not in table:
            continue
        value, field = table[key], prefix + key
        if key == "bpm_range":
            from dancebench.run.inputs import parse_bpm_range

            if not isinstance(value, str):
                raise DanceBenchError(f"{source}: {field}: expected \"LO-HI\" [beats/min], "
                                      f"got {value!r}")  # fmt: skip
            try:
                parse_bpm_range(value)
            except DanceBenchError as error:
                raise DanceBenchError(f"{source}: {field}: {error}") from None
            out[key] = value
        elif key in _PATHS:
            if not isinstance(value, str):
                raise DanceBenchError(f"{source}: {field}: expected a file path, got {value!r}")
            out[key] = str((base / value).resolve())
        elif key == "beats_per_bar":
            if isinstance(value, bool) or not isinstance(value, int):
                raise DanceBenchError(f"{source}: {field}: expected a whole number, got {value!r}")
            out[key] = value
        else:
            out[key] = _number(source, field, value)
    return out


def _listed(value) -> list:
    return value if isinstance(value, list) else [value]


def read_toml(path: str | Path) -> dict:
    """The settings of a sweep TOML file, typed and with paths resolved (see module doc)."""
    from dancebench import backends
    path = Path(path)
    source = str(path)
    text = read_text(path, "sweep file", "toml", prefix="--config: ")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise DanceBenchError(f"--config: {source}: not valid TOML: {error}") from error
    unknown = [key for key in data if key not in TOP_KEYS]
    if unknown:
        raise DanceBenchError(f"{source}: unknown key {unknown[0]!r}; known: {', '.join(TOP_KEYS)}")
    base = path.parent
    settings = _toml_meter(source, "", data, base)
    if "clips" in data:
        settings["clips"] = [_toml_clip(source, k, entry, base)
                             for k, entry in enumerate(_listed(data["clips"]))]  # fmt: skip
        if not settings["clips"]:
            raise DanceBenchError(f"{source}: clips is empty")
    if "seeds" in data:  # a list, or what --seeds takes: "0-3", "0,2,5-7"
        seeds = data["seeds"]
        settings["seeds"] = (parse_seeds(seeds, f"{source}: seeds") if isinstance(seeds, str)
                             else check_seeds(_listed(seeds), f"{source}: seeds"))  # fmt: skip
    if "robots" in data:  # a list, or what --robot takes: "nao,op3"
        settings["robots"] = parse_robots(data["robots"], f"{source}: robots")
    if "rig" in data:  # every clip's rig map, unless a clip names its own (as --rig)
        rig = data["rig"]
        if not isinstance(rig, str) or not rig:
            raise DanceBenchError(f"{source}: rig: expected a rig name or a .toml path")
        settings["rig"] = str((base / rig).resolve()) if rig.endswith(".toml") else rig
    if "variability" in data:
        settings["variability"] = check_variabilities(_listed(data["variability"]),
                                                      f"{source}: variability")  # fmt: skip
    if "backends" in data:
        names = _listed(data["backends"])
        if not all(isinstance(n, str) for n in names):
            raise DanceBenchError(f"{source}: backends: expected names, got {names!r}")
        known = "known: " + ", ".join(backends.NAMES)
        if not names:
            raise DanceBenchError(f"{source}: backends is empty; {known}")
        unknown = [n for n in names if n not in backends.NAMES]
        if unknown:
            raise DanceBenchError(f"{source}: backends: unknown backend {unknown[0]!r}; {known}")
        settings["backends"] = list(dict.fromkeys(names))
    if "mode" in data:
        from dancebench.run.benchmark import MODE_CHOICES

        if not isinstance(data["mode"], str) or data["mode"] not in MODE_CHOICES:
            raise DanceBenchError(f"{source}: mode: expected one of {', '.join(MODE_CHOICES)}, "
                                  f"got {data['mode']!r}")  # fmt: skip
        settings["mode"] = data["mode"]
    if "dance" in data:
        from dancebench.run.pipeline import DANCES

        if data["dance"] not in DANCES:
            raise DanceBenchError(f"{source}: dance: expected one of {', '.join(DANCES)}, "
                                  f"got {data['dance']!r}")  # fmt: skip
        settings["dance"] = data["dance"]
    if "retarget" in data:
        from dancebench.run.pipeline import RETARGET_METHODS

        if data["retarget"] not in RETARGET_METHODS:
            choices = ", ".join(RETARGET_METHODS)
            raise DanceBenchError(f"{source}: retarget: expected one of {choices}, "
                                  f"got {data['retarget']!r}")  # fmt: skip
        settings["retarget"] = data["retarget"]
    for key in ("balance", "repair_collisions"):
        if key in data:
            if not isinstance(data[key], bool):
                raise DanceBenchError(f"{source}: {key}: expected true or false, "
                                      f"got {data[key]!r}")  # fmt: skip
            settings[key] = data[key]
    return settings


def _toml_clip(source: str, index: int, entry, base: Path) -> dict:
    field = f"clips[{index}]"
    if isinstance(entry, str):
        return {"path": resolve_clip(entry, base, f"{source}: {field}")}
    if not isinstance(entry, dict):
        raise DanceBenchError(f"{source}: {field}: expected a path or a table, got {entry!r}")
    unknown = [key for key in entry if key not in CLIP_KEYS]
    if unknown:
        raise DanceBenchError(f"{source}: {field}: unknown key {unknown[0]!r}; known: "
                              + ", ".join(CLIP_KEYS))  # fmt: skip
    if not isinstance(entry.get("path"), str):
        raise DanceBenchError(f"{source}: {field}.path: a clip table needs a path")
    clip = {"path": resolve_clip(entry["path"], base, f"{source}: {field}.path"),
            **_toml_meter(source, f"{field}.", entry, base)}  # fmt: skip
    if "rig" in entry:
        rig = entry["rig"]
        if not isinstance(rig, str) or not rig:
            raise DanceBenchError(f"{source}: {field}.rig: expected a rig name or a .toml path")
        clip["rig"] = str((base / rig).resolve()) if rig.endswith(".toml") else rig
    return clip


def _overlay(base: dict, top: dict) -> dict:
    """``top``'s meter keys over ``base``'s; a meter source in ``top`` replaces ``base``'s."""
    out = dict(base)
    drops = {"beats": ("bpm", "offset", "audio", "audio_offset", "meter_from"),
             "bpm": ("beats", "audio", "audio_offset", "meter_from"),
             "audio": ("beats", "bpm", "offset", "meter_from"),
             "meter_from": ("beats", "bpm", "offset", "audio", "audio_offset")}  # fmt: skip
    for source, dropped in drops.items():
        if source in top:
            for key in dropped:
                out.pop(key, None)
    out.update({k: v for k, v in top.items() if k in METER_KEYS})
    return out


def command_line_settings(args: argparse.Namespace) -> dict:
    """The sweep settings given on the command line (None-valued options were not given)."""
    from dancebench.run.inputs import backend_names

    settings: dict = {}
    if args.clips is not None:
        names = [w.strip() for w in args.clips.split(",") if w.strip()]
        if not names:
            raise DanceBenchError("--clips is empty")
        settings["clips"] = [{"path": resolve_clip(n, None, "--clips")} for n in names]
    robot = getattr(args, "robot", "nao")
    if robot != "nao":
        settings["robots"] = parse_robots(robot, "--robot")
    if args.seeds is not None:
        settings["seeds"] = parse_seeds(args.seeds)
    if args.variabilities is not None:
        settings["variability"] = parse_numbers(args.variabilities)
    if args.backends is not None:
        settings["backends"] = backend_names(args.backends)
    if args.mode is not None:
        settings["mode"] = args.mode
    for key, default in METHOD_DEFAULTS.items():
        # argparse gives the default when the option is absent: only a change overrides TOML
        value = getattr(args, key, default)
        if value != default:
            settings[key] = value
    for key in METER_KEYS:
        value = getattr(args, key, None)
        if value is not None:
            settings[key] = str(Path(value).resolve()) if key in _PATHS else value
    return settings


def sweep_definition(args: argparse.Namespace) -> SweepDefinition:
    """The sweep the parsed ``dancebench sweep`` options ask for, checked before any work."""
    from dancebench import backends
    from dancebench.data import clips
    from dancebench.run.benchmark import MODE_CHOICES
    from dancebench.run.inputs import dance_inputs

    toml = read_toml(args.config) if args.config else {}
    cli = command_line_settings(args)
    settings = {**{k: v for k, v in toml.items() if k not in METER_KEYS},
                **{k: v for k, v in cli.items() if k not in METER_KEYS}}  # fmt: skip
    shared = _overlay({k: v for k, v in toml.items() if k in METER_KEYS}, cli)
    entries = settings.get("clips") or [{"path": p.resolve()} for p in clips()]
    templates = []
    for entry in entries:
        meter = _overlay(shared, entry)
        options = argparse.Namespace(
            fps=_float(meter.get("fps")), beats=meter.get("beats"), bpm=_float(meter.get("bpm")),
            offset=_float(meter.get("offset")), beats_per_bar=meter.get("beats_per_bar", 2),
            audio=meter.get("audio"), audio_offset=_float(meter.get("audio_offset")),
            bpm_range=meter.get("bpm_range"), meter_from=meter.get("meter_from"),
            seed=0, variability=1.0,
            # a clip's own wins, then --rig, then the TOML's top-level rig (as the meter keys)
            rig=entry.get("rig") or getattr(args, "rig", None) or settings.get("rig"),
            **{key: settings.get(key, default) for key, default in METHOD_DEFAULTS.items()},
        )  # fmt: skip
        try:
            templates.append(dance_inputs(options, mocap=str(entry["path"])))
        except DanceBenchError as error:
            raise DanceBenchError(f"clip {Path(entry['path']).name}: {error}") from error
    _check_beat_files(templates)
    robots = tuple(settings.get("robots", ["nao"]))
    if any(t.dance == "paper" for t in templates) and robots != ("nao",):
        raise DanceBenchError("--dance paper is the paper's analytic retargeting (eqs. 6-15: "
                              f"NAO's kinematics); robots {', '.join(robots)} dance refined")
    n_cases = (len(templates) * len(robots) * len(settings.get("seeds", [0]))
               * len(settings.get("variability", [1.0])))  # fmt: skip
    if n_cases > MAX_CASES:
        raise DanceBenchError(f"--clips/--robot/--seeds/--variability: {n_cases} cases; a sweep "
                              f"has at most {MAX_CASES}: give fewer")  # fmt: skip
    definition = SweepDefinition(
        clips=tuple(templates),
        seeds=tuple(settings.get("seeds", [0])),
        variabilities=tuple(settings.get("variability", [1.0])),
        backends=tuple(settings.get("backends", backends.NAMES)),
        modes=MODE_CHOICES[settings.get("mode", DEFAULT_MODE)],
        source=str(Path(args.config).resolve()) if args.config else None,
        robots=robots,
    )
    paths = [c.mocap for c in definition.clips]
    twice = next((p for k, p in enumerate(paths) if p in paths[:k]), None)
    if twice is not None:
        raise DanceBenchError(f"clips: {twice} is given twice; give each clip once")
    check_unique_folders(definition.cases())
    return definition


def _float(value):
    # TOML and argparse may give 120 or 120.0: one type, so a case's identity is one text.
    return None if value is None else float(value)


def _check_beat_files(templates) -> None:
    """Read every beat file now, so a bad one is a one-line error before any case runs (the
    end-of-motion check waits for the clip's duration, in the case)."""
    from dancebench.meter.beats import meter_from_beat_file

    for beats, per_bar in {(t.meter.beats, t.meter.beats_per_bar) for t in templates}:
        if beats is not None:
            meter_from_beat_file(beats, math.inf, per_bar)
    audio = sorted({t.meter.audio for t in templates if t.meter.audio is not None})
    if audio:  # a file that is not audio, now; a song shorter than a clip fails that case
        from dancebench.meter.audio import check_audio_file

        for path in audio:
            check_audio_file(path)


def default_out_dir(definition: SweepDefinition) -> Path:
    """``results/<toml stem>``, or ``results/sweep-<8 hex of the definition>``: the same
    sweep run again lands in the same folder and resumes there."""
    if definition.source is not None:
        return Path("results") / Path(definition.source).stem
    text = json.dumps(definition.record(), sort_keys=True)
    return Path("results") / f"sweep-{hashlib.sha256(text.encode()).hexdigest()[:8]}"
