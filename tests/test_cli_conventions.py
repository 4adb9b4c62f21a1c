"""CLI conventions (issue 27, in part): a bare `dancebench` lists the commands, one error
prefix, a reader that goes away (`| head`) ends the command quietly, `dancebench clips`."""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys

from dancebench.cli import main
from dancebench.commands import COMMAND_MODULES
from dancebench.data import clips
from dancebench.mocap.load import load_motion


def dancebench(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "dancebench", *args], capture_output=True,
                          text=True, timeout=120, **kwargs)  # fmt: skip


def test_a_bare_dancebench_lists_the_commands():
    done = dancebench()
    assert done.returncode == 0, done.stderr
    for name in COMMAND_MODULES:
        assert name.replace("_", "-") in done.stdout, name
    assert done.stderr == ""


def test_a_top_level_usage_error_has_one_prefix():
    done = dancebench("no-such-command")
    assert done.returncode == 2
    assert done.stderr.count("dancebench: error:") == 1
    assert "dancebench: dancebench" not in done.stderr and done.stderr.count("\n") == 1


def test_a_reader_that_goes_away_ends_the_command_quietly():
    # stdout's reader is gone before the command writes anything: every write meets a
    # broken pipe (deterministically, not a race with the pipe's buffer)
    process = subprocess.Popen([sys.executable, "-m", "dancebench", "clips"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    process.stdout.close()
    _, error = process.communicate(timeout=120)
    assert process.returncode == 0
    assert error == b"", error


def test_clips_lists_every_bundled_clip_with_its_checksum_and_source(capsys):
    assert main(["clips", "--json"]) == 0
    records = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["name"] for r in records] == [c.name for c in clips()]
    for record, path in zip(records, clips(), strict=True):
        assert record["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        motion = load_motion(path)
        assert record["frames"] == motion.n_frames + motion.trimmed_frames
        assert abs(record["fps"] - motion.fps) < 0.01
        assert record["source"].startswith("github.com/") and record["cmu_trial"] in path.name
        assert record["licence"]
    assert main(["clips"]) == 0
    text = capsys.readouterr().out
    assert all(c.name in text for c in clips())


def test_help_loads_neither_numpy_nor_scipy_nor_an_engine():
    # every command's --help, in a fresh interpreter: which heavy modules did it load?
    code = ("import sys\n"
            "from dancebench.cli import build_parser\n"
            "parser = build_parser()\n"
            "parser.format_help()\n"
            "for sub in parser._subparsers._group_actions[0].choices.values():\n"
            "    sub.format_help()\n"
            "heavy = ('numpy', 'scipy', 'matplotlib', 'pybullet', 'mujoco', 'dartpy')\n"
            "print(','.join(m for m in heavy if m in sys.modules))\n")  # fmt: skip
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ""
    help_run = dancebench("run", "--help")
    assert help_run.returncode == 0 and "--bpm-range" in help_run.stdout


def test_the_light_inputs_module_keeps_the_meters_bpm_limit():
    from dancebench.meter.beats import MAX_BPM
    from dancebench.run import inputs

    assert inputs.MAX_BPM == MAX_BPM


def test_every_commands_help_ends_with_examples_that_parse():
    import shlex

    from dancebench.cli import build_parser

    parser = build_parser()
    for name, sub in parser._subparsers._group_actions[0].choices.items():
        text = sub.format_help()
        assert "\nexamples:\n" in text, name
        lines = text.split("\nexamples:\n", 1)[1].strip().splitlines()
        assert lines, name
        for line in lines:
            words = shlex.split(line)
            assert words[:2] == ["dancebench", name], line
            parser.parse_args(words[1:])  # a usage error would exit 2 here
