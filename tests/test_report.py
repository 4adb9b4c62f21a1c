"""report.md and report.html from real runs: contents, self-containment, degraded runs, cost."""

from __future__ import annotations

import base64
import copy
import json
import re

import numpy as np
import pytest
from engine_faults import CrashingMuJoCo
from engines import require

from dancebench import backends
from dancebench.cli import main
from dancebench.common.balance import margins, signed_margin, support_polygons
from dancebench.data import clips
from dancebench.measures.agreement import compare
from dancebench.report import write_report
from dancebench.report.agreement_words import label, unit
from dancebench.report.balance_traces import commanded_trace
from dancebench.report.headline import fmt
from dancebench.report.plots import render_plots
from dancebench.report.results_folder import write_results
from dancebench.retarget.similarity import similarity
from dancebench.robots.nao import JOINT_NAMES
from dancebench.robots.nao.labels import robot_points
from dancebench.run.benchmark import run_benchmark
from dancebench.run.pipeline import DanceInputs, MeterOptions

SHORT = next(c for c in clips() if "05_03" in c.name)  # 3.6 s of modern dance
PLOTS = ("measures", "balance", "joints", "keypose_similarity", "keyposes", "meter")


def expected_plots(metrics: dict) -> tuple[str, ...]:
    """The figures a run's report draws: the steps figure only where the dance steps."""
    steps = metrics["trajectory"].get("steps")
    return (*PLOTS[:2], "steps", *PLOTS[2:]) if steps and steps["list"] else PLOTS
ENGINES = ["mujoco", "pybullet"]


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """Both modes; real engines, one that crashes in dynamic mode, one that is unavailable."""
    require(*ENGINES)
    with pytest.MonkeyPatch.context() as patch:
        patch.setitem(backends._classes, "crashing", CrashingMuJoCo)
        patch.delitem(backends._classes, "dart", raising=False)
        patch.setitem(backends.unavailable, "dart", "ImportError: no dartpy here")
        # A fixed grid, not the estimated one: this tests the report, and on some trajectories
        # PyBullet misses a grazing self-contact by a frame, which the agreement section then
        # rightly reports (the estimated 05_03 grid gives one since the tempo estimator changed).
        dance = DanceInputs(SHORT, meter=MeterOptions(bpm=100.0, offset_s=0.2))
        result = run_benchmark(dance, [*ENGINES, "crashing", "dart"])
    out = write_results(result, tmp_path_factory.mktemp("report") / "full")
    return result, out, (out / "report.md").read_text(), (out / "report.html").read_text()


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    """`dancebench run` with one backend in one mode."""
    out = tmp_path_factory.mktemp("report") / "single"
    assert main(["run", "--mocap", str(SHORT), "--backends", "mujoco", "--mode", "kinematic",
                 "--out", str(out), "--quiet"]) == 0  # fmt: skip
    return out, (out / "report.md").read_text(), (out / "report.html").read_text()


def _images(html: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', html)]


def test_report_files_and_plots_are_written(full):
    result, out, markdown, _ = full
    for name in expected_plots(result.metrics):
        data = (out / "plots" / f"{name}.png").read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n"), name
        assert f"](plots/{name}.png)" in markdown
    assert (out / "metrics.json").exists()  # still written last, after the report


def test_html_is_self_contained_and_embeds_every_plot(full):
    result, out, _, html = full
    drawn = expected_plots(result.metrics)
    lowered = html.lower()
    for external in ("http://", "https://", "<link", "@import", "url(", "//cdn", "fetch(",
                     "xmlhttprequest", "import("):
        assert external not in lowered, external
    # scripts are inline (the 3-D view, the scroll cue), never loaded from a file or a server
    scripts = re.findall(r"<script[^>]*>", lowered)
    assert scripts and not any("src=" in tag for tag in scripts)
    sources = re.findall(r'src="([^"]*)"', html)
    assert len(sources) == len(drawn) and all(s.startswith("data:image/png;base64,")
                                              for s in sources)  # fmt: skip
    assert _images(html) == [(out / "plots" / f"{n}.png").read_bytes() for n in drawn]
    hrefs = re.findall(r'href="([^"]*)"', html)
    assert hrefs and all(h.startswith("#") for h in hrefs)  # in-page navigation only
    anchors = set(re.findall(r'id="([^"]+)"', html))
    assert {h[1:] for h in hrefs} <= anchors


def test_markdown_has_table_1_rows(full):
    result, _, markdown, _ = full
    rows = result.metrics["keyposes"]
    comparisons = [k for k in rows[0] if k != "pose"]  # the paper's three, and any added since
    assert len(rows) == 8 and comparisons[:3] == ["adapted", "neutral", "non_adapted"]
    assert "| pose | adapted arms | adapted legs | adapted total | neutral arms |" in markdown
    lines = markdown.splitlines()
    for row in rows:
        line = next(x for x in lines if x.startswith(f"| {row['pose']} |"))
        cells = [c.strip() for c in line.split("|")[1:-1]]
        assert len(cells) == 1 + 3 * len(comparisons)
        for c, name in enumerate(comparisons):
            for g, group in enumerate(("arms", "legs", "total")):
                shown = float(cells[1 + 3 * c + g])
                assert shown == pytest.approx(row[name][group], rel=5e-3, abs=0.05)
    assert re.search(r"^\| mean \|", markdown, re.M)


def test_agreement_section_says_where_engines_agree_and_differ(full):
    result, _, markdown, _ = full
    section = markdown.split("## Cross-engine agreement", 1)[1].split("\n## ", 1)[0]
    kinematic, dynamic = section.split("### Dynamic mode")
    names = result.metrics["agreement"]["kinematic"]["backends"]
    assert result.metrics["agreement"]["kinematic"]["agree"]
    assert f"All {len(names)} engines" in kinematic and "agree on all" in kinematic
    assert "Nothing forces the engines to agree in dynamic mode" in dynamic
    # The pose or balance measure on which the engines differ most is said in words, with
    # every value (this clip falls at once, so pose measures may all be n/a).
    measures = result.metrics["agreement"]["dynamic"]["measures"]
    relative = {}
    for key, entry in measures.items():
        values = list(entry["values"].values())
        if (key.startswith(("pose.", "balance.")) and key != "balance.weight_N"
                and all(isinstance(v, float) for v in values) and any(values)):
            relative[key] = (max(values) - min(values)) / max(abs(v) for v in values)
    worst = max(relative, key=relative.get)
    if relative[worst] > 0.05:
        line = next(b for b in dynamic.splitlines() if b.startswith(f"- {label(worst)}: "))
        for backend, v in measures[worst]["values"].items():
            assert f"{backend} {fmt(v, unit(worst))}" in line
    else:  # every engine within 5 %: said so, by name, not as a difference
        line = next(b for b in dynamic.splitlines() if b.startswith("- Within 5 % of each"))
        assert label(worst) in line
        assert not any(b.startswith(f"- {label(worst)}: ") for b in dynamic.splitlines())
    assert f"| `{worst}` |" in dynamic  # and in the table


def test_a_kinematic_disagreement_is_said_as_a_bug(full, tmp_path):
    result, _, _, _ = full
    metrics = copy.deepcopy(result.metrics)
    names = [n for n in metrics["backends"] if metrics["backends"][n].get("kinematic")]
    wrong = metrics["backends"][names[0]]["kinematic"]
    wrong["pose"]["eq16_mean_mm"]["legs"] += 5.0  # what a backend loading a bad model shows
    metrics["agreement"]["kinematic"] = compare(
        {n: metrics["backends"][n]["kinematic"] for n in names}, "kinematic"
    )
    write_report(metrics, result.series, tmp_path)
    markdown = (tmp_path / "report.md").read_text()
    assert "**Warning: the engines disagree in kinematic mode" in markdown
    section = markdown.split("### Kinematic mode")[-1].split("### Dynamic mode")[0]
    assert "**The engines disagree in kinematic mode**" in section
    assert "pose error legs, mean:" in section and "| **no** |" in section


def test_failed_and_unavailable_backends_appear_with_their_reason(full):
    result, _, markdown, html = full
    assert result.metrics["backends"]["crashing"]["status"] == "failed"
    assert result.metrics["backends"]["dart"]["status"] == "unavailable"
    verdict = markdown.split("## Can NAO dance it?", 1)[1].split("\n## ", 1)[0]
    assert re.search(r"^- \*\*crashing\*\*: failed \(dynamic: .*simulated engine crash", verdict,
                     re.M)  # fmt: skip
    assert re.search(r"^- \*\*dart\*\*: not run, unavailable: .*no dartpy here", verdict, re.M)
    assert "pip install &#x27;dancebench[dart]&#x27;" in html  # escaped, not dropped


def test_one_backend_in_one_mode_says_what_is_missing(single):
    out, markdown, html = single
    assert "Only one backend was run" in markdown
    assert "Only mujoco ran in kinematic mode: nothing to compare." in markdown
    assert "Dynamic mode was not run" in markdown
    assert "No backend ran in dynamic mode" in markdown
    assert "### Dynamic mode" not in markdown.split("## Cross-engine agreement")[1]
    drawn = sorted(p.stem for p in (out / "plots").glob("*.png"))
    metrics = json.loads((out / "metrics.json").read_text())
    # the commanded trajectory still has balance, joints and (a stepping dance) its steps
    assert drawn == sorted(expected_plots(metrics))
    assert len(_images(html)) == len(expected_plots(metrics))


def test_missing_key_poses_remove_a_former_figure(single, tmp_path):
    out, _, _ = single
    metrics = json.loads((out / "metrics.json").read_text())
    series = dict(np.load(out / "series.npz"))
    (tmp_path / "plots").mkdir()
    (tmp_path / "plots" / "keyposes.png").write_bytes(b"from an earlier run")
    without = {k: v for k, v in series.items() if not k.startswith("keyposes.")}
    write_report(metrics, without, tmp_path)
    assert not (tmp_path / "plots" / "keyposes.png").exists()
    markdown = (tmp_path / "report.md").read_text()
    assert "*No figure: the series have no key-poses" in markdown
    assert len(_images((tmp_path / "report.html").read_text())) == len(expected_plots(metrics)) - 1


def test_stick_figure_key_poses_reproduce_table_1(full):
    result, out, _, _ = full
    series = np.load(out / "series.npz")
    human = {k.split(".")[-1]: series[k] for k in series.files if k.startswith("keyposes.human.")}
    robot = {k.split(".")[-1]: series[k] for k in series.files if k.startswith("keyposes.nao.")}
    assert human["LHND"].shape == robot["LHND"].shape == (8, 3)
    scores = similarity(human, robot)
    rows = result.metrics["keyposes"]
    if not result.metrics["trajectory"].get("steps"):
        # The pair the figure draws is Table 1's "danced" pair (the key-poses played).
        for group in ("arms", "legs", "total"):
            expected = [row["danced"][group] for row in rows]
            np.testing.assert_allclose(scores[group], expected, rtol=1e-9, atol=1e-9)
        return
    # A stepping dance plays each class many times, each a little different: Table 1's
    # danced column is the mean over every played instant of the class, the figure the
    # instant closest to that mean - both recomputed here from the commanded trajectory
    times, q = series["times"], series["q_commanded"]
    at = np.abs(times[None, :] - series["keyposes.times"][:, None]).argmin(axis=1)
    classes = series["keyposes.classes"]
    played = robot_points(dict(zip(JOINT_NAMES, q[at].T, strict=True)))
    reference = {label: points[classes] for label, points in human.items()}
    instants = similarity(reference, played)
    for c in range(len(rows)):
        mine = instants["total"][classes == c]
        assert rows[c]["danced"]["total"] == pytest.approx(mine.mean(), rel=1e-9)
        assert scores["total"][c] == pytest.approx(
            mine[np.argmin(np.abs(mine - mine.mean()))], rel=1e-9)


def test_vectorised_margins_match_core_balance(full):
    result, _, _, _ = full
    trace = commanded_trace(result.series["times"], result.series["q_commanded"])
    rng = np.random.default_rng(0)
    points = trace.com_xy + rng.normal(0.0, 0.05, trace.com_xy.shape)  # inside and outside
    polygons = list(trace.polygons)
    polygons[::7] = [np.empty((0, 2))] * len(polygons[::7])  # frames with no foot down
    polygons[1::11] = [p[:1] for p in polygons[1::11]]  # a point, as a lone corner would be
    polygons[2::13] = [p[:2] for p in polygons[2::13]]  # a segment
    reference = [signed_margin(p, h) for p, h in zip(points, polygons, strict=True)]
    np.testing.assert_allclose(margins(points, polygons), reference, rtol=0, atol=1e-12)
    hulls = support_polygons(np.zeros((3, 2, 4, 3)), np.zeros((3, 2), dtype=bool))
    assert np.all(margins(np.zeros((3, 2)), hulls) == -np.inf)


def test_every_figure_is_drawn_or_says_why_not(full):
    # (what drawing costs is measured by bench/bench_run.py, not by a timed assertion here)
    result, _, _, _ = full
    plots = render_plots(result.metrics, result.series)
    drawn = expected_plots(result.metrics)
    assert list(plots.plots) == list(drawn)
    assert plots.missing == ({} if "steps" in drawn else {"steps": "the dance does not step"})
