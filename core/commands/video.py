"""``dancebench video RUN_DIR``: the report's side-by-side 3-D view of NAO as an MP4.

The commanded dance and each engine's reached motion, rendered headless on the CPU by
PyBullet's TinyRenderer and encoded with the ffmpeg of imageio-ffmpeg
(pip install 'dancebench[video]').
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dancebench.commands.options import add_overwrite_option, writable_file
from dancebench.commands.run import add_verbosity_options, progress_for
from dancebench.common.errors import DanceBenchError


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "video", help="render a run's commanded and reached motion side by side as an MP4",
        description=__doc__.split("\n\n", 1)[1],
    )  # fmt: skip
    parser.add_argument("run_dir", metavar="RUN_DIR", help="a results folder of `dancebench run`")
    parser.add_argument("--out", metavar="FILE.mp4", help="the video (default RUN_DIR/dance.mp4)")
    parser.add_argument(
        "--size",
        metavar="WxH",
        default="1280x400",
        help="video size in pixels, shared by the panels (default 1280x400)",
    )
    add_overwrite_option(parser, "--out's video")
    parser.add_argument("--robot", metavar="NAME",
                        help="the robot RUN_DIR was danced by (default: the one its metrics.json "
                             "records); another name is an error, not a redraw")  # fmt: skip
    add_verbosity_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dancebench.report.video import parse_size, render_video, require_extra

    size = parse_size(args.size)
    require_extra()
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise DanceBenchError(f"{run_dir}: not a folder; RUN_DIR must be a results folder")
    out = Path(args.out) if args.out else run_dir / "dance.mp4"
    if out.suffix.lower() != ".mp4":
        raise DanceBenchError(f"--out {out}: the video is an MP4; give a name ending in .mp4")
    writable_file("--out", str(out), args.overwrite)
    if args.robot is not None:
        _check_robot(run_dir, args.robot)
    progress = progress_for(args)
    progress.step("rendering")
    result = render_video(run_dir, out, size, progress.update, overwrite=args.overwrite)
    print(
        f"wrote {out}: {result['frames']} frames at {result['fps']:g} fps, "
        f"{size[0]}x{size[1]}, panels {', '.join(result['panels'])}"
    )
    return 0


def _check_robot(run_dir: Path, name: str) -> None:
    """``--robot`` must name the robot the run was danced by (a video shows what was danced)."""
    from dancebench.report.video import load_run
    from dancebench.robots.registry import robot

    robot(name)  # a known robot, or the one-line error naming them
    recorded = (load_run(run_dir)[0].get("inputs") or {}).get("robot", "nao")
    if recorded != name:
        raise DanceBenchError(f"--robot {name}: {run_dir} was danced by {recorded}; leave "
                              "--robot out to draw the run's own robot")
