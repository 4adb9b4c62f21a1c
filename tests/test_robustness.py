"""The robustness corpus's last defects (issue 27): each bad input is one line on stderr and
exit 2, before any work, with nothing written; a valid but odd input (a motionless clip)
still reads sensibly. Inputs that would block or stream forever (a FIFO, /dev/zero) are run
in a child process with a timeout, so a regression fails instead of hanging the suite."""

from __future__ import annotations

import copy
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from golden_files import baseline_of, run_folder
from test_check import METRICS

from dancebench.cli import main
from dancebench.common.files import CAPS, MIB
from dancebench.data import clips
from dancebench.retarget.leg_motion import LEG_JOINTS, STILL_RMS, legs_motion_ratio
from dancebench.robots.nao import JOINT_NAMES

SHORT = next(c for c in clips() if "05_03" in c.name)
DANCEBENCH = [sys.executable, "-m", "dancebench"]


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("dancebench: error: ") and err.count("\n") == 1, err
    return err


def child(args: list[str], cwd: Path, timeout: float = 60, **kwargs):
    """``dancebench ARGS`` in a child process (fd-level output captured)."""
    return subprocess.run(DANCEBENCH + args, cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, **kwargs)  # fmt: skip


def assert_one_line(result, *words: str) -> None:
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("dancebench: error: "), result.stderr
    assert result.stderr.count("\n") == 1, result.stderr
    for word in words:
        assert word in result.stderr, result.stderr


# -- unbounded reads ----------------------------------------------------------------------


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("args, what", [
    (["check", "--baseline", "{fifo}", "--run", "nowhere"], "not a baseline file"),
    (["sweep", "--config", "{fifo}", "--out", "s"], "not a sweep file"),
    (["run", "--mocap", "{fifo}", "--out", "r"], "not a motion-capture file"),
    (["run", "--beats", "{fifo}", "--out", "r"], "not a beat file"),
    (["run", "--rig", "{fifo}.toml", "--out", "r"], "not a rig map file"),
])  # fmt: skip
def test_a_fifo_is_named_as_one_instead_of_blocking_forever(tmp_path, fifo, args, what):
    (tmp_path / "pipe.toml").symlink_to(fifo)  # a link to a FIFO is a FIFO
    args = [a.replace("{fifo}", str(fifo)) for a in args]
    assert_one_line(child(args, tmp_path, timeout=30), "is a FIFO (named pipe)", what)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe", "pipe.toml"]


def test_dev_zero_as_a_baseline_is_refused_before_reading(tmp_path):
    # /dev/zero once grew to 17 GB in 30 s; a child with 1 GiB of address space shows it
    # is not read at all
    def limited():
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    result = child(["check", "--baseline", "/dev/zero", "--run", "nowhere"], tmp_path,
                   timeout=30, preexec_fn=limited)  # fmt: skip
    assert_one_line(result, "/dev/zero: is a character device, not a baseline file")


def test_a_file_over_the_cap_is_refused_without_reading_it(tmp_path, capsys):
    big = tmp_path / "big.json"
    with open(big, "wb") as handle:  # sparse: no disk taken, but st_size over the cap
        handle.truncate(CAPS["json"] + 1)
    assert main(["check", "--baseline", str(big), "--run", str(tmp_path)]) == 2
    err = one_line_error(capsys)
    assert f"larger than {CAPS['json'] // MIB} MiB" in err and "big.json" in err


def test_json_nested_100000_deep_is_one_line(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    assert main(["check", "--baseline", str(deep), "--run", str(tmp_path)]) == 2
    assert "deep.json: not a baseline file: JSON nested too deep" in one_line_error(capsys)


@pytest.mark.parametrize("option", ["--mocap", "--beats", "--audio"])
def test_a_folder_is_said_to_be_a_folder_not_missing(tmp_path, capsys, option):
    folder = tmp_path / "clips"
    folder.mkdir()
    args = ["run", "--out", str(tmp_path / "r")] + [option, str(folder)]
    if option != "--mocap":
        args += ["--mocap", str(SHORT)]
    assert main(args) == 2
    err = one_line_error(capsys)
    assert "is a folder" in err and "no such" not in err


# -- the values in metrics.json ------------------------------------------------------------


def _with(path: str, value) -> dict:
    document = copy.deepcopy(METRICS)
    section = document
    keys = path.split(".")
    for key in keys[:-1]:
        section = section[key]
    section[keys[-1]] = value
    return document


WRONG = [
    ("backends.mujoco.dynamic.self_collisions.frames", "40"),
    ("backends.mujoco.dynamic.pose.eq16_mean_mm.total", [400.0]),
    ("backends.mujoco.dynamic.balance.com_outside_fraction", float("nan")),
    ("backends.mujoco.dynamic.balance.com_outside_fraction", float("inf")),
    ("backends.mujoco.dynamic.balance.fell", "no"),
    ("keyposes.0.adapted.total", "30"),
]


def _field(path: str) -> str:
    return path.replace("keyposes.0", "keyposes[0]")


@pytest.mark.parametrize("path, value", WRONG)
def test_check_names_a_field_of_the_wrong_type_exit_2(tmp_path, capsys, path, value):
    golden = baseline_of(tmp_path, METRICS)
    capsys.readouterr()
    keys = path.split(".")
    document = _with(path, value) if keys[0] != "keyposes" else copy.deepcopy(METRICS)
    if keys[0] == "keyposes":
        document["keyposes"][0]["adapted"]["total"] = value
    assert main(["check", "--baseline", str(golden),
                 "--run", str(run_folder(tmp_path, "wrong", document))]) == 2  # fmt: skip
    assert f"field '{_field(path)}'" in one_line_error(capsys)


@pytest.mark.parametrize("path, value", WRONG[:3])
def test_baseline_refuses_to_write_a_field_of_the_wrong_type(tmp_path, capsys, path, value):
    out = tmp_path / "b.json"
    assert main(["baseline", "--run", str(run_folder(tmp_path, "wrong", _with(path, value))),
                 "--out", str(out)]) == 2  # fmt: skip
    assert f"field '{path}'" in one_line_error(capsys)
    assert not out.exists()


def test_a_null_measure_is_missing_from_the_run_a_regression(tmp_path, capsys):
    """null is what the writer records for a measure without a value (NaN, no frames):
    the run lacks it, and check says so (exit 1), naming it."""
    golden = baseline_of(tmp_path, METRICS)
    capsys.readouterr()
    path = "backends.mujoco.dynamic.balance.com_outside_fraction"
    assert main(["check", "--baseline", str(golden),
                 "--run", str(run_folder(tmp_path, "null", _with(path, None)))]) == 1
    out = capsys.readouterr().out
    assert "mujoco.dynamic.balance.com_outside_fraction" in out and "1 worse" in out


@pytest.mark.parametrize("schema", [99, 0, "1", True])
def test_a_metrics_file_of_another_schema_is_refused(tmp_path, capsys, schema):
    golden = baseline_of(tmp_path, METRICS)
    capsys.readouterr()
    document = METRICS | {"schema": schema}
    assert main(["check", "--baseline", str(golden),
                 "--run", str(run_folder(tmp_path, "other", document))]) == 2  # fmt: skip
    assert "field 'schema'" in one_line_error(capsys)


def test_the_current_schema_is_read(tmp_path, capsys):
    from dancebench.run.benchmark import SCHEMA_VERSION

    golden = baseline_of(tmp_path, METRICS)
    assert main(["check", "--baseline", str(golden), "--run",
                 str(run_folder(tmp_path, "now", METRICS | {"schema": SCHEMA_VERSION}))]) == 0


# -- options --------------------------------------------------------------------------------


@pytest.mark.parametrize("tolerance", ["inf", "nan", "-0.1"])
def test_an_impossible_tolerance_is_refused(tmp_path, capsys, tolerance):
    golden = baseline_of(tmp_path, METRICS)
    capsys.readouterr()
    assert main(["check", "--baseline", str(golden), "--run",
                 str(run_folder(tmp_path, "r", METRICS)), "--tolerance", tolerance]) == 2
    assert "--tolerance must be a finite number >= 0" in one_line_error(capsys)


@pytest.mark.parametrize("command, extra", [
    ("check", ["--mocap", "other.bvh"]),
    ("check", ["--seed", "3"]),
    ("check", ["--bpm", "120"]),
    ("baseline", ["--dance", "paper"]),
    ("baseline", ["--backends", "dart"]),
])  # fmt: skip
def test_run_with_options_that_would_make_another_run_is_refused(tmp_path, capsys, command,
                                                                 extra):  # fmt: skip
    golden = baseline_of(tmp_path, METRICS)
    capsys.readouterr()
    target = ["--baseline", str(golden)] if command == "check" else [
        "--out", str(tmp_path / "new.json")]
    assert main([command, *target, "--run", str(run_folder(tmp_path, "r", METRICS)),
                 *extra]) == 2  # fmt: skip
    err = one_line_error(capsys)
    assert f"{extra[0]} would make a new one" in err
    assert not (tmp_path / "new.json").exists()


def test_run_with_only_verbosity_is_still_a_check(tmp_path, capsys):
    golden = baseline_of(tmp_path, METRICS)
    assert main(["check", "--baseline", str(golden), "-q",
                 "--run", str(run_folder(tmp_path, "r", METRICS))]) == 0  # fmt: skip


def test_a_seed_range_past_64_bits_is_one_line(tmp_path, capsys):
    assert main(["sweep", "--seeds", "0-99999999999999999999", "--out", str(tmp_path / "s")]) == 2
    assert "100000000000000000000 seeds" in one_line_error(capsys)
    assert not (tmp_path / "s").exists()


# -- video ----------------------------------------------------------------------------------


@pytest.mark.parametrize("size", ["100000x100000", "8000x8000", "3842x400"])
def test_a_video_over_4k_is_refused_before_rendering(tmp_path, capsys, size):
    assert main(["video", str(tmp_path), "--size", size, "--out", str(tmp_path / "v.mp4")]) == 2
    assert "at most 3840x2160" in one_line_error(capsys)
    assert not (tmp_path / "v.mp4").exists()


@pytest.mark.parametrize("damage", ["empty", "truncated", "text"])
def test_a_damaged_series_is_named_in_one_line(tmp_path, capsys, damage):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "metrics.json").write_text(json.dumps(METRICS))
    whole = tmp_path / "whole.npz"
    np.savez(whole, times=np.linspace(0, 1, 100), q_commanded=np.zeros((100, 26)))
    data = {"empty": b"", "truncated": whole.read_bytes()[:300], "text": b"not a zip"}[damage]
    (folder / "series.npz").write_bytes(data)
    assert main(["video", str(folder), "--out", str(tmp_path / "v.mp4"), "-q"]) == 2
    err = one_line_error(capsys)
    assert "series.npz: damaged" in err and "Traceback" not in err
    assert not (tmp_path / "v.mp4").exists()


# -- messages -------------------------------------------------------------------------------


def _with_value(tmp_path: Path, value: str, column: int) -> tuple[Path, int]:
    lines = SHORT.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    row = lines[first + 10].split()
    row[column] = value
    lines[first + 10] = " ".join(row)
    path = tmp_path / "huge.bvh"
    path.write_text("\n".join(lines) + "\n")
    return path, first + 11


@pytest.mark.parametrize("value, column", [("1e308", 0), ("-1e308", 5), ("2e6", 9)])
def test_an_absurd_value_in_a_bvh_names_the_file_and_line_without_warnings(tmp_path, value,
                                                                           column):  # fmt: skip
    path, line = _with_value(tmp_path, value, column)
    result = child(["run", "--mocap", str(path), "--out", "r", "-q"], tmp_path)
    assert_one_line(result, f"{path}:{line}: value beyond +-1e+06", f"(value {column + 1})")
    assert not (tmp_path / "r").exists()


def test_a_large_but_possible_value_is_read(tmp_path):
    from dancebench.mocap.bvh import read_bvh

    path, _ = _with_value(tmp_path, "3600", 5)  # ten turns of the root, in degrees
    assert read_bvh(path).motion[10, 5] == 3600.0


def _angles(leg_rms: float, frames: int = 200) -> dict[str, np.ndarray]:
    wave = np.sin(np.linspace(0.0, 6 * np.pi, frames)) * np.sqrt(2.0)  # RMS 1
    return {n: (leg_rms * wave if n in LEG_JOINTS else 0.3 * wave) for n in JOINT_NAMES}


def test_legs_that_stand_still_give_no_ratio():
    # a motionless clip once read "legs move 11274032799 % as much as the paper's"
    still = _angles(1e-15)
    assert legs_motion_ratio(_angles(0.2), still) is None
    assert legs_motion_ratio(_angles(0.2), _angles(0.5 * STILL_RMS)) is None
    moving = _angles(2 * STILL_RMS)
    assert legs_motion_ratio(_angles(STILL_RMS), moving) == pytest.approx(0.5)
    assert legs_motion_ratio(_angles(0.1), _angles(0.2)) == pytest.approx(0.5)


def _still_clip(tmp_path: Path) -> Path:
    lines = SHORT.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    still = tmp_path / "still.bvh"
    still.write_text("\n".join(lines[:first] + [lines[first]] * (len(lines) - first)) + "\n")
    return still


def test_a_motionless_clip_is_danced_at_a_guessed_tempo_it_says_is_a_guess(tmp_path, capsys):
    """Valid input gives a result: a pose held still has no tempo; it is danced at
    FALLBACK_BPM with confidence 0, and the warning names what to give."""
    from dancebench.meter.tempo import FALLBACK_BPM

    out = tmp_path / "r"
    assert main(["run", "--mocap", str(_still_clip(tmp_path)), "--out", str(out), "-q",
                 "--backends", "mujoco", "--mode", "kinematic"]) == 0  # fmt: skip
    err = capsys.readouterr().err
    assert "confidence 0.00" in err and "--bpm BPM" in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["meter"]["bpm"] == pytest.approx(FALLBACK_BPM)
    assert metrics["meter"]["confidence"] == 0.0 and metrics["meter"]["candidates"] == []
    assert metrics["trajectory"]["legs_motion_ratio"] is None
    from dancebench.schemas import validate

    validate(metrics, "metrics")  # an odd run is still a well-formed one
    assert "%" not in (out / "report.md").read_text().split("legs move", 1)[-1][:20]


def test_no_tempo_within_a_range_the_user_gave_is_an_error_naming_the_options():
    from dancebench.common.errors import MeterError
    from dancebench.meter.tempo import FALLBACK_BPM, estimate_meter

    still = np.zeros((600, 3))
    assert estimate_meter(still, 120.0).bpm == pytest.approx(FALLBACK_BPM)
    with pytest.raises(MeterError, match="no tempo in 60-200 bpm .* --bpm BPM"):
        estimate_meter(still, 120.0, bpm_range=(60.0, 200.0))


@pytest.mark.slow
def test_a_corrupt_mp3_is_one_line_without_decoder_output(tmp_path):
    song = tmp_path / "corrupt.mp3"
    song.write_bytes(b"ID3\x03\x00\x00\x00\x00\x00\x00" + bytes(range(256)) * 40)
    result = child(["run", "--audio", str(song), "--out", "r", "-q"], tmp_path)
    assert_one_line(result, "corrupt.mp3: not an audio file soundfile can decode",
                    "a damaged file")  # fmt: skip
    assert "does not exist" not in result.stderr


@pytest.mark.slow
def test_a_full_disk_names_the_results_folder_and_leaves_nothing(tmp_path):
    def small_files():  # a file-size limit fails writes as a full disk does, without the disk
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))

    result = child(["run", "-q", "--backends", "mujoco", "--mode", "kinematic", "--out",
                    "full"], tmp_path, timeout=300, preexec_fn=small_files)  # fmt: skip
    assert_one_line(result, "full: File too large", "nothing was written")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_a_local_ray_writes_nothing_in_the_home_folder(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    script = ("from dancebench.sweep.ray_ import RayPool\n"
              "with RayPool(workers=1) as pool:\n    print(pool.describe())\n")  # fmt: skip
    env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")} | {"HOME": str(home)}
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            env=env, timeout=300, cwd=tmp_path)  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    assert "Ray" in result.stdout
    assert list(home.iterdir()) == [], list(home.rglob("*"))


def test_the_bounds_themselves_are_accepted(tmp_path):
    """The limits are inclusive: 4K UHD is rendered, a value of exactly 1e6 is read."""
    from dancebench.mocap.bvh import MAX_VALUE, read_bvh
    from dancebench.report.video import MAX_SIZE, parse_size

    assert parse_size("3840x2160") == MAX_SIZE == (3840, 2160)
    assert parse_size("3840x16") == (3840, 16)
    path, _ = _with_value(tmp_path, "1000000", 0)
    assert MAX_VALUE == 1e6 and read_bvh(path).motion[10, 0] == 1e6
    path, _ = _with_value(tmp_path, "-1000000.5", 0)
    with pytest.raises(Exception, match="beyond"):
        read_bvh(path)


def test_a_file_at_the_cap_is_read_and_one_byte_more_is_not(tmp_path, monkeypatch):
    from dancebench.common import files

    monkeypatch.setitem(files.CAPS, "json", 64)
    path = tmp_path / "x.json"
    path.write_bytes(b" " * 62 + b"{}")  # 64 bytes: at the cap
    assert files.read_text(path, "metrics file", "json") == " " * 62 + "{}"
    path.write_bytes(b" " * 63 + b"{}")
    with pytest.raises(files.DanceBenchError, match="larger than"):
        files.read_bytes(path, "metrics file", "json")
