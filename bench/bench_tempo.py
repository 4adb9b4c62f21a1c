"""The motion tempo estimate's error over time-warped, mirrored and cut versions of every
bundled clip.

Run: ``python -m pytest bench/bench_tempo.py -o python_files=bench_*.py -s``

No clip has a ground-truth tempo, so each variant is measured against what it must give
relative to its original: a clip warped by x (Frame Time / x) must show x times the tempo, a
mirrored one the same tempo. The relative error is counted in two ways: the plain error, and
the error up to an octave (an estimate at half or double counts as its octave), so that the
octave flips are counted apart. Cuts (the first or last 20 % dropped) are reported too: they
change the dance, so they are a robustness figure, not an error. Everything is printed and
stored in the benchmark JSON (``extra_info``); the only assertions are the issues': every
bundled clip warped by 0.8 and 1.25 within 3 % (issue 23; where the warped tempo is inside
the admissible range), mirrored exactly, the partners agreeing, and a 60 s clip estimated in
under 1 s.
"""

import numpy as np
import pytest

from dancebench import data
from dancebench.meter.tempo import DEFAULT_BPM_RANGE, estimate_meter
from dancebench.mocap.load import load_motion
from dancebench.mocap.variants import cut, mirrored, time_warped

WARPS = (0.8, 0.85, 0.9, 0.95, 1.05, 1.1, 1.15, 1.2, 1.25)


def octave_error(estimate: float, expected: float) -> float:
    """Relative error of ``estimate`` against the nearest of expected/2, expected, 2 expected."""
    return min(abs(estimate / (expected * k) - 1) for k in (0.5, 1.0, 2.0))


def variant_tempo(tmp_path, name: str, text: str) -> float:
    path = tmp_path / name
    path.write_text(text)
    return estimate_meter(load_motion(path, trim_frames="auto")).bpm


def test_tempo_error_over_warped_clips(benchmark, tmp_path):
    rows = []
    for clip in data.clips():
        text = clip.read_text()
        motion = load_motion(clip, trim_frames="auto")
        base = estimate_meter(motion).bpm
        frames = load_motion(clip).n_frames
        for factor in WARPS:
            bpm = variant_tempo(tmp_path, f"w{factor}-{clip.name}", time_warped(text, factor))
            rows.append((clip.stem, f"warp x{factor}", bpm, factor * base))
        rows.append((clip.stem, "mirrored", variant_tempo(tmp_path, f"m-{clip.name}",
                                                          mirrored(text)), base))  # fmt: skip
        for label, first, stop in (("cut first 20 %", frames // 5, frames),
                                   ("cut last 20 %", 0, frames - frames // 5)):  # fmt: skip
            bpm = variant_tempo(tmp_path, f"c{first}-{clip.name}", cut(text, first, stop))
            rows.append((clip.stem, label, bpm, base))
    print(f"\n{'clip':<40} {'variant':<15} {'bpm':>7} {'expected':>8} {'error':>7} {'octave':>7}")
    for stem, label, bpm, expected in rows:
        print(f"{stem:<40} {label:<15} {bpm:7.2f} {expected:8.2f} "
              f"{abs(bpm / expected - 1):7.2%} {octave_error(bpm, expected):7.2%}")
    warps = [r for r in rows if r[1].startswith("warp")]
    cuts = [r for r in rows if r[1].startswith("cut")]
    errors = np.array([abs(b / e - 1) for _, _, b, e in warps])
    octave = np.array([octave_error(b, e) for _, _, b, e in warps])
    cut_octave = np.array([octave_error(b, e) for _, _, b, e in cuts])
    mirror = max(abs(b / e - 1) for _, label, b, e in rows if label == "mirrored")
    summary = {
        "warp_variants": len(warps),
        "warp_error_median": float(np.median(errors)),
        "warp_error_max": float(errors.max()),
        "warp_within_2_percent": float(np.mean(errors <= 0.02)),
        "warp_octave_flips": int(np.sum((errors > 0.02) & (octave <= 0.02))),
        "warp_octave_error_max": float(octave.max()),
        "mirror_error_max": float(mirror),
        "cut_within_2_percent_up_to_octave": float(np.mean(cut_octave <= 0.02)),
        "cut_exact_within_2_percent": float(np.mean([abs(b / e - 1) <= 0.02 for *_, b, e in cuts])),
    }
    print("\n".join(f"  {k}: {v:.4g}" if isinstance(v, float) else f"  {k}: {v}"
                    for k, v in summary.items()))  # fmt: skip
    benchmark.extra_info.update(summary)
    # the time of one estimate, on the longest clip
    motion = load_motion(data.default_clip(), trim_frames="auto")
    benchmark.pedantic(estimate_meter, args=(motion,), rounds=5, iterations=1)
    # issue 23: warped clips within +-3 % of the warp (where the warped tempo is admissible)
    issue = [abs(b / e - 1) for _, label, b, e in warps if label in ("warp x0.8", "warp x1.25")
             and DEFAULT_BPM_RANGE[0] <= e <= DEFAULT_BPM_RANGE[1]]  # fmt: skip
    assert max(issue) <= 0.03
    assert mirror <= 1e-6


def test_a_60_s_clip_is_estimated_in_under_a_second(benchmark):
    """Issue 23: the estimate of a 60 s clip (the bundled salsa lead looped to 60 s at its
    120 fps, every body label with its feet) under 1 s. Measured as the median of 5 rounds,
    and as a ratio to a numpy reference of comparable size on the same machine (an FFT of
    the clip's 54 velocity channels), so a slow machine shows as such."""
    import time

    from dancebench.mocap.body_model import body_points

    motion = load_motion(data.default_clip(), trim_frames="auto")
    points = body_points(motion)
    repeats = int(np.ceil(60.0 * motion.fps / motion.n_frames))
    looped = {k: np.concatenate([v] * repeats)[: int(60.0 * motion.fps)] for k, v in
              points.items()}  # fmt: skip
    result = benchmark.pedantic(estimate_meter, args=(looped, motion.fps), rounds=5,
                                iterations=1)  # fmt: skip
    assert result.bpm > 0
    start = time.perf_counter()
    channels = np.stack([v for v in looped.values()], axis=1).reshape(len(looped["CHIP"]), -1)
    np.abs(np.fft.rfft(channels, 8 * channels.shape[0], axis=0)) ** 2
    reference = time.perf_counter() - start
    median = benchmark.stats.stats.median
    benchmark.extra_info.update(seconds=median, ratio_to_fft=median / reference)
    print(f"\n60 s clip: {median:.3f} s per estimate ({median / reference:.1f} x one FFT of "
          "its channels)")
    assert median < 1.0


@pytest.mark.parametrize("factor", [0.8, 1.25])
def test_the_partners_agree_when_warped(tmp_path, factor):
    lead, follow = (
        variant_tempo(tmp_path, name, time_warped((data.DATA_DIR / name).read_text(), factor))
        for name in ("cmu_60_05_salsa_lead.bvh", "cmu_61_05_salsa_follow.bvh")
    )
    print(f"\nx{factor}: lead {lead:.2f} bpm, follow {follow:.2f} bpm ({lead / follow - 1:+.2%})")
    assert lead == pytest.approx(follow, rel=0.03)
