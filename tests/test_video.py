"""`dancebench video`: a real MP4 of the run's side-by-side view, decoded back."""

from __future__ import annotations

import builtins
import json

import numpy as np
import pytest

from dancebench.cli import main
from dancebench.data import clips
from dancebench.report.animation import FPS

imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="the video extra is not installed")
pytest.importorskip("pybullet", reason="the video extra renders with PyBullet")
SHORT = next(c for c in clips() if "05_03" in c.name)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("video") / "run"
    assert main(["run", "--mocap", str(SHORT), "--backends", "mujoco", "--mode", "dynamic",
                 "--out", str(out), "--quiet"]) == 0  # fmt: skip
    return out


def _decode(path):
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    frames = [np.frombuffer(f, np.uint8).reshape(meta["size"][1], meta["size"][0], 3)
              for f in reader]  # fmt: skip
    return meta, frames


def test_video_has_every_frame_at_the_asked_size(run_dir, tmp_path, capsys):
    out = tmp_path / "dance.mp4"
    assert main(["video", str(run_dir), "--out", str(out), "--size", "320x120", "--quiet"]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    meta, frames = _decode(out)
    duration = json.loads((run_dir / "metrics.json").read_text())["trajectory"]["duration_s"]
    assert meta["size"] == (320, 120) and meta["fps"] == pytest.approx(FPS)
    assert len(frames) == int(np.floor(duration * FPS + 1e-9)) + 1
    # two panels (commanded, mujoco): the robot moves in each half, and the halves differ
    left = [f[:, :160].astype(int) for f in frames]
    right = [f[:, 160:].astype(int) for f in frames]
    assert np.abs(left[0] - left[len(left) // 2]).mean() > 0.5
    assert np.abs(right[0] - right[len(right) // 2]).mean() > 0.5
    assert np.abs(left[20] - right[20]).mean() > 0.5  # mujoco's NAO is down, the command is not
    assert not list(tmp_path.glob(".*part*"))  # written atomically


def test_video_errors_are_one_line(run_dir, tmp_path, capsys, monkeypatch):
    assert main(["video", str(tmp_path / "nowhere")]) == 2
    assert "dancebench: error:" in capsys.readouterr().err
    assert main(["video", str(tmp_path)]) == 2  # a folder that is not a results folder
    assert "metrics.json: not found" in capsys.readouterr().err
    assert main(["video", str(run_dir), "--size", "321x120"]) == 2
    assert "even" in capsys.readouterr().err
    real_import = builtins.__import__

    def no_ffmpeg(name, *args, **kwargs):
        if name == "imageio_ffmpeg":
            raise ImportError("No module named 'imageio_ffmpeg'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ffmpeg)
    out = tmp_path / "x.mp4"
    assert main(["video", str(run_dir), "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "pip install 'dancebench[video]'" in error[0]
    assert not out.exists()
