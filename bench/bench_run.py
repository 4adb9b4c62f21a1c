"""The whole default run, and the pipeline's stages one by one.

Run: ``python -m pytest bench -o python_files='bench_*.py' --benchmark-json
results/benchmarks/bench.json`` (results/benchmarks/ is git-ignored).

The run's target is relative, measured in the same run: its wall time at most 1.5x the time
the engines spend in their own step functions. It is measured on the default run, whose
refined dance every engine plays to the end (a dance that falls stops its replay 1 s after
the fall, and fixed costs - pipeline, report, processes - would dominate the ratio); the
default run is timed once more on its own, for its wall time.
"""

from __future__ import annotations

import json
import time

import pytest

from dancebench.cli import main
from dancebench.data import default_clip
from dancebench.run.pipeline import DanceInputs, MeterOptions

WALL_OVER_STEP_TARGET = 1.5


def test_default_run_wall_time(benchmark, tmp_path):
    out = tmp_path / "default"

    def run():
        assert main(["run", "--out", str(out), "--quiet"]) == 0

    benchmark.pedantic(run, rounds=1, iterations=1)
    timings = json.loads((out / "metrics.json").read_text())["timings"]
    benchmark.extra_info.update(wall_s=timings["wall_s"], engine_step_s=timings["engine_step_s"],
                                wall_over_engine_step=timings["wall_over_engine_step"])
    print(f"\ndefault run: wall {timings['wall_s']:.2f} s, engines' step "
          f"{timings['engine_step_s']:.2f} s (replays stop 1 s after a fall)")


def test_full_length_run_wall_time_within_1_5x_engine_step_time(benchmark, tmp_path):
    # the default refined dance stands in every engine, so each plays the whole clip (the
    # paper's falls at once and its replays stop 1 s later)
    out = tmp_path / "refined"

    def run():
        assert main(["run", "--out", str(out), "--quiet"]) == 0

    started = time.perf_counter()
    benchmark.pedantic(run, rounds=1, iterations=1)
    wall = time.perf_counter() - started
    timings = json.loads((out / "metrics.json").read_text())["timings"]
    ratio = timings["wall_over_engine_step"]
    benchmark.extra_info.update(wall_s=wall, engine_step_s=timings["engine_step_s"],
                                wall_over_engine_step=ratio)  # fmt: skip
    print(f"\nrefined default clip: wall {timings['wall_s']:.2f} s, engines' step "
          f"{timings['engine_step_s']:.2f} s, ratio {ratio:.2f}")
    assert ratio <= WALL_OVER_STEP_TARGET


@pytest.fixture(scope="module")
def stages():
    """Inputs of each stage, computed once."""
    from dancebench.keyposes.adapt import adapt_to_nao
    from dancebench.keyposes.synthesis import segment_lengths
    from dancebench.keyposes.tga import build_tga
    from dancebench.meter.beats import metrical_classes
    from dancebench.meter.tempo import estimate_meter
    from dancebench.mocap.body_model import body_points, to_body_frame
    from dancebench.mocap.load import load_motion

    motion = load_motion(default_clip(), trim_frames="auto")
    body = to_body_frame(body_points(motion))
    meter = estimate_meter(motion)
    classes, n = metrical_classes(meter, motion.times)
    tga = build_tga(body, classes, n)
    lengths = segment_lengths(body)
    keyposes = adapt_to_nao(tga, lengths, 0)
    return dict(motion=motion, body=body, meter=meter, classes=classes, n=n, tga=tga,
                lengths=lengths, keyposes=keyposes)  # fmt: skip


def test_stage_load_and_fk(benchmark):
    from dancebench.mocap.load import load_motion

    benchmark(load_motion, default_clip(), trim_frames="auto")


def test_stage_meter_estimation(benchmark, stages):
    from dancebench.meter.tempo import estimate_meter

    benchmark(estimate_meter, stages["motion"])


def test_stage_tga(benchmark, stages):
    from dancebench.keyposes.tga import build_tga

    benchmark(build_tga, stages["body"], stages["classes"], stages["n"])


def test_stage_keypose_synthesis_and_adaptation(benchmark, stages):
    from dancebench.keyposes.adapt import adapt_to_nao

    benchmark(adapt_to_nao, stages["tga"], stages["lengths"], 0)


def test_stage_retarget_and_trajectory(benchmark, stages):
    from dancebench.retarget.trajectory import dance_trajectory

    duration = float(stages["motion"].times[-1])
    benchmark(dance_trajectory, stages["keyposes"], stages["meter"], duration)


def test_stage_whole_pipeline(benchmark):
    from dancebench.run.pipeline import prepare_dance

    benchmark(prepare_dance, DanceInputs(default_clip(), meter=MeterOptions()))
