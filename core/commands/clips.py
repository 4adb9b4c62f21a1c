"""``dancebench clips``: the bundled dance clips, with their provenance."""

from __future__ import annotations

import argparse
import json


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "clips", help="list the bundled dance clips and where they come from",
        description="The bundled clips (CMU Graphics Lab Motion Capture Database), each with "
        "its CMU trial, the rig map that reads it, its frames and rate, its SHA-256 and the "
        "repository it was copied from. A clip is given to --mocap by its path, and to a sweep "
        "by its name.",
        epilog="examples:\n  dancebench clips\n  dancebench clips --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    parser.add_argument("--json", action="store_true", help="one JSON object per clip")
    parser.set_defaults(func=run)


def clip_records() -> list[dict]:
    """Each bundled clip: ``name``, ``path``, ``frames``, ``fps`` (the header's), ``sha256``,
    ``bytes`` and its :data:`dancebench.data.PROVENANCE` fields, ``licence``."""
    from dancebench import data
    from dancebench.run.provenance import sha256

    out = []
    for path in data.clips():
        header = path.read_text(encoding="utf-8", errors="replace").split("MOTION", 1)[-1]
        fields = dict(line.split(":", 1) for line in header.splitlines()[1:3] if ":" in line)
        frame_time = float(fields.get("Frame Time", "nan"))
        out.append({"name": path.name, "path": str(path),
                    "frames": int(fields.get("Frames", "0")),
                    "fps": round(1.0 / frame_time, 3) if frame_time > 0 else None,
                    "sha256": sha256(path), "bytes": path.stat().st_size,
                    **data.PROVENANCE.get(path.name, {}), "licence": data.LICENCE})  # fmt: skip
    return out


def run(args: argparse.Namespace) -> int:
    for record in clip_records():
        if args.json:
            print(json.dumps(record, sort_keys=True))
        else:
            print(f"{record['name']:<40} CMU {record.get('cmu_trial', '?'):<6} "
                  f"{record['frames']:>5} frames at {record['fps']:g} fps, rig "
                  f"{record.get('rig', '?')}: {record.get('description', '')}\n"
                  f"{'':<40} from {record.get('source', '?')}")  # fmt: skip
    return 0
