"""``dancebench video``: the report's 3-D view as an MP4, rendered headless on the CPU.

The same panels as report.html (:func:`dancebench.report.animation.panel_states`: the
commanded dance, then each engine's reached motion), side by side, each posed and drawn by
PyBullet's TinyRenderer (:mod:`dancebench.backends.pybullet_render`), links red while they
collide, labelled with the panel's name and the time; encoded by the ffmpeg that
``imageio-ffmpeg`` ships (``pip install 'dancebench[video]'``). One video frame per view frame
(:data:`dancebench.report.animation.FPS`).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from dancebench.common.atomic import publish_output
from dancebench.common.errors import DanceBenchError
from dancebench.common.ownership import mp4_metadata_args
from dancebench.report.animation import FPS, panel_states, report_model, stick_figure
from dancebench.report.style import BACKEND_COLOURS, OTHER_COLOURS

DEFAULT_SIZE = (1280, 400)  # [px] the whole video; each panel gets an equal share of the width
#: the largest video [px]: 4K UHD. PyBullet's TinyRenderer draws each panel in memory (8 bytes
#: a pixel and more per frame) and H.264 levels stop at 8192 px a side; 100000x100000 once
#: ended in a segmentation fault with 2.4 GiB taken.
MAX_SIZE = (3840, 2160)
INSTALL = "pip install 'dancebench[video]'"


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> (W, H), both even (H.264 in yuv420p), at least 16 px and at most
    :data:`MAX_SIZE`."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise DanceBenchError(f"--size must be WIDTHxHEIGHT in pixels, e.g. 1280x400, got "
                              f"{text!r}") from None  # fmt: skip
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise DanceBenchError(f"--size {text}: width and height must be even and at least 16 px")
    if width > MAX_SIZE[0] or height > MAX_SIZE[1]:
        raise DanceBenchError(f"--size {text}: at most {MAX_SIZE[0]}x{MAX_SIZE[1]} px (4K UHD)")
    return width, height


def load_run(run_dir: Path) -> tuple[dict, dict]:
    """``metrics.json`` and ``series.npz`` of a results folder (a one-line error if not one)."""
    import json

    metrics_file, series_file = run_dir / "metrics.json", run_dir / "series.npz"
    for path in (metrics_file, series_file):
        if not path.is_file():
            raise DanceBenchError(f"{path}: not found; RUN_DIR must be a finished results "
                                  "folder of `dancebench run`")  # fmt: skip
    try:
        metrics = json.loads(metrics_file.read_text())
    except (ValueError, OSError, RecursionError) as error:
        raise DanceBenchError(f"{metrics_file}: unreadable results ({error})") from None
    try:
        with np.load(series_file) as data:
            series = {k: data[k] for k in data.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as error:
        # np.load says EOFError of an empty file, BadZipFile of a truncated one
        reason = str(error) or "empty file"
        raise DanceBenchError(f"{series_file}: damaged, not a complete series.npz ({reason}); "
                              "make the run again") from None  # fmt: skip
    if not isinstance(metrics, dict):
        raise DanceBenchError(f"{metrics_file}: not a dancebench metrics document")
    return metrics, series


def _colour(name: str, order: list[str]) -> str:
    if name == "commanded":
        return "#333333"
    return BACKEND_COLOURS.get(name) or OTHER_COLOURS[order.index(name) % len(OTHER_COLOURS)]


def _label(image: np.ndarray, lines: list[tuple[str, tuple]]) -> np.ndarray:
    from PIL import Image, ImageDraw

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    for k, (text, colour) in enumerate(lines):
        draw.text((6, 4 + 13 * k), text, fill=colour)
    return np.asarray(picture)


def require_extra():
    """Raise the one-line error naming the extra when imageio-ffmpeg or PyBullet is missing."""
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise DanceBenchError(f"dancebench video needs imageio-ffmpeg: {INSTALL}") from None
    from dancebench.backends.pybullet_render import pybullet

    if pybullet is None:
        raise DanceBenchError(f"dancebench video renders with PyBullet: {INSTALL}")


def render_video(run_dir: Path, out: Path, size=DEFAULT_SIZE, progress=None,
                 overwrite: bool = False) -> dict:  # fmt: skip
    """Write the MP4 of ``run_dir`` to ``out`` (atomically, signed as dancebench's; an
    existing ``out`` is replaced only if it is a dancebench video and ``overwrite``:
    :func:`dancebench.common.atomic.publish_output`); returns ``{"frames", "size", "fps",
    "panels"}``. ``progress(done, total)`` is called as frames are rendered."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise DanceBenchError(f"dancebench video needs imageio-ffmpeg: {INSTALL}") from None
    from dancebench.backends.pybullet_render import Renderer
    from dancebench.common.errors import BackendNotFound

    metrics, series = load_run(run_dir)
    states = panel_states(metrics, series, FPS)
    if states is None:
        raise DanceBenchError(f"{run_dir / 'series.npz'}: no trajectory (times, q_commanded)")
    clock, panels = states
    width, height = size
    share = (width // len(panels)) // 2 * 2
    widths = [share] * (len(panels) - 1) + [width - share * (len(panels) - 1)]
    if min(widths) < 16:
        raise DanceBenchError(f"--size {width}x{height}: too narrow for {len(panels)} panels")
    order = [p.name for p in panels]
    try:
        model = report_model(metrics)
        links = stick_figure(model).links
        renderers = [Renderer(w, height, model) for w in widths]
    except BackendNotFound as missing:
        raise DanceBenchError(str(missing)) from None
    part = out.with_name(f".{out.name}.part.mp4")
    writer = imageio_ffmpeg.write_frames(str(part), (width, height), fps=FPS, codec="libx264",
                                         pix_fmt_out="yuv420p", macro_block_size=1,
                                         ffmpeg_log_level="error",
                                         output_params=mp4_metadata_args())  # fmt: skip
    writer.send(None)
    try:
        for k, t in enumerate(clock):
            tiles = []
            for panel, renderer in zip(panels, renderers, strict=True):
                renderer.pose(panel.q[k], panel.base_position[k], panel.base_rotation[k])
                hit = [links[b] for b in range(len(links)) if int(panel.colliding[k]) >> b & 1]
                renderer.colour(_colour(panel.name, order), hit)
                target = panel.base_position[k] * np.array([1.0, 1.0, 0.0]) + [0, 0, 0.28]
                lines = [(panel.name, (20, 20, 20)), (f"{t:5.2f} s", (60, 60, 60))]
                if panel.fall_s is not None and t >= panel.fall_s:
                    lines.append((f"fell at {panel.fall_s:.2f} s", (213, 94, 0)))
                if t > panel.end_s + 1e-6:
                    lines.append((f"replay stopped at {panel.end_s:.2f} s", (90, 90, 90)))
                if hit:
                    lines.append(("self-collision", (228, 0, 58)))
                tiles.append(_label(renderer.picture(target), lines))
            writer.send(np.ascontiguousarray(np.hstack(tiles)))
            if progress is not None:
                progress(k + 1, len(clock))
        writer.close()
        publish_output(part, out, option="--out", overwrite=overwrite)
    except (OSError, RuntimeError) as error:  # ffmpeg died: its pipe broke, or it exited != 0
        writer.close()
        part.unlink(missing_ok=True)
        if isinstance(error, DanceBenchError):
            raise
        reason = " ".join(str(error).split())[:200]
        raise DanceBenchError(f"--out {out}: ffmpeg could not encode the video ({reason})"
                              ) from None  # fmt: skip
    except BaseException:
        writer.close()
        part.unlink(missing_ok=True)
        raise
    finally:
        for renderer in renderers:
            renderer.close()
    return {"frames": len(clock), "size": (width, height), "fps": FPS, "panels": order}
