"""The shipped JSON Schemas (dancebench.schemas) accept every real output and catch real
mistakes.

A schema nobody checks drifts from what the code writes; one that accepts anything documents
nothing. So every document here is a real one, written by the command or function a user runs
(`dancebench run`, `keyposes --json`, `sweep`), in the variants whose fields differ: the
default stepping dance in all three engines and both modes, the paper's dance falling at once
(null balance and pose measures), engines that fail mid-run, before their first frame, at
load, or are not installed; and the negative tests take a real document and make one mistake.
"""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest
from engine_faults import CrashingMuJoCo, FaultyMuJoCo, UnloadableMuJoCo

from dancebench import backends, schemas
from dancebench.cli import main
from dancebench.common.errors import DanceBenchError, SchemaError
from dancebench.data import clip_path
from dancebench.report.results_folder import write_results
from dancebench.run.benchmark import inputs_record, run_benchmark
from dancebench.run.pipeline import DanceInputs, MeterOptions
from dancebench.sweep.definition import case_identity, identity_from_record, identity_key

SHORT = clip_path("cmu_05_03_modern_dance_cc")  # 3.6 s of modern dance
SALSA = clip_path("cmu_60_05_salsa_lead")  # a stepping dance that really steps


def read(path: Path):
    return json.loads(Path(path).read_text(encoding="utf-8"))


def run_cli(out: Path, *options: str) -> dict:
    assert main(["run", *options, "--out", str(out), "--quiet"]) == 0
    return read(out / "metrics.json")


@pytest.fixture(scope="module")
def default_run(tmp_path_factory) -> dict:
    """`dancebench run` as shipped: the stepping dance, every engine, both modes."""
    return run_cli(tmp_path_factory.mktemp("default") / "run", "--mocap", str(SHORT))


@pytest.fixture(scope="module")
def failures(tmp_path_factory) -> dict:
    """The paper's dance (NAO falls at once: null measures) in MuJoCo, beside a MuJoCo that
    crashes after the fall (a result, with `stop_reason`), one that fails 100 poses into the
    kinematic run and before its first dynamic frame, one that cannot load its model, and
    DART not installed; written as a results folder like `dancebench run` does."""
    with pytest.MonkeyPatch.context() as patch:
        for name, engine in (("crashing", CrashingMuJoCo), ("faulty", FaultyMuJoCo),
                             ("unloadable", UnloadableMuJoCo)):  # fmt: skip
            patch.setitem(backends._classes, name, engine)
        patch.delitem(backends._classes, "dart", raising=False)
        patch.setitem(backends.unavailable, "dart", "ImportError: no dartpy here")
        result = run_benchmark(DanceInputs(SHORT, dance="paper"),
                               ["mujoco", "crashing", "faulty", "unloadable", "dart"])  # fmt: skip
    out = write_results(result, tmp_path_factory.mktemp("failures") / "run")
    return read(out / "metrics.json")


def refs_in(node) -> list[str]:
    """Every ``$ref`` in a schema."""
    if isinstance(node, dict):
        return ([node["$ref"]] if "$ref" in node else []) + [
            r for value in node.values() for r in refs_in(value)]
    if isinstance(node, list):
        return [r for value in node for r in refs_in(value)]
    return []


def test_the_shipped_schemas_are_valid_draft_2020_12_and_every_ref_resolves():
    from jsonschema import Draft202012Validator
    from referencing import Registry, Resource

    loaded = {name: schemas.load(name) for name in schemas.NAMES}
    registry = Registry().with_resources(
        (s["$id"], Resource.from_contents(s)) for s in loaded.values()
    )
    for name, schema in loaded.items():
        Draft202012Validator.check_schema(schema)
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        assert schema["$id"].endswith(f"/{name}.schema.json") and schema["title"]
        resolver = registry.resolver(base_uri=schema["$id"])
        for ref in refs_in(schema):  # a misspelt $defs name fails only where a document goes
            resolver.lookup(ref)
    assert len({s["$id"] for s in loaded.values()}) == len(loaded)


def test_the_default_run_is_valid(default_run):
    schemas.validate(default_run, "metrics")
    # what the variants below are about is really in it
    assert default_run["refinement"]["method"] == "stepping"
    assert set(default_run["backends"]) == {"pybullet", "mujoco", "dart"}
    assert all(set(b) == {"status", "reason", "kinematic", "dynamic"}
               for b in default_run["backends"].values())  # fmt: skip
    assert "report_s" in default_run["timings"]


def test_the_docs_example_validates_a_run(default_run, tmp_path, monkeypatch):
    """The "File formats" block of docs/results.md, as written, on a real metrics.json."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    block = re.search(r"```python\n(.*?)```", text.split("\n## File formats\n", 1)[1], re.S)
    (tmp_path / "results" / "run").mkdir(parents=True)
    (tmp_path / "results" / "run" / "metrics.json").write_text(json.dumps(default_run))
    monkeypatch.chdir(tmp_path)
    exec(compile(block.group(1), "docs/results.md", "exec"), {})


def test_failed_missing_and_fallen_engines_are_valid(failures):
    schemas.validate(failures, "metrics")
    per = failures["backends"]
    assert failures["refinement"] is None and failures["trajectory"]["steps"] is None
    assert per["mujoco"]["status"] == "ok" and per["mujoco"]["dynamic"]["pose"] is None
    assert per["mujoco"]["dynamic"]["balance"]["com_margin_min_mm"] is None
    assert per["crashing"]["status"] == "ok" and per["crashing"]["dynamic"]["stop_reason"]
    faulty = per["faulty"]
    assert faulty["status"] == "failed" and faulty["kinematic"]["error"]
    assert faulty["dynamic"]["frames"] == 0 and faulty["dynamic"]["balance"] == {"frames": 0}
    assert per["unloadable"] == {"status": "failed", "reason": per["unloadable"]["reason"]}
    assert per["dart"]["status"] == "unavailable" and set(per["dart"]) == {"status", "reason"}


@pytest.fixture(scope="module")
def keyposes_json(tmp_path_factory) -> dict:
    """`dancebench keyposes --json`, default options."""
    out = tmp_path_factory.mktemp("keyposes") / "table.json"
    assert main(["keyposes", "--mocap", str(SHORT), "--json", str(out)]) == 0
    return read(out)


def test_the_keyposes_json_is_valid_and_carries_its_schema_version(keyposes_json):
    schemas.validate(keyposes_json, "keyposes")
    assert keyposes_json["schema"] == schemas.supported_version("keyposes") == 1


def test_a_sweep_of_failed_cases_is_valid(tmp_path):
    """sweep.json and each failed case's error.json."""
    broken = tmp_path / "broken.bvh"
    broken.write_text("HIERARCHY\nnonsense\n")
    out = tmp_path / "sweep"
    assert main(["sweep", "--clips", str(broken), "--seeds", "0-1", "--mode", "kinematic",
                 "--backends", "mujoco", "--workers", "1", "--out", str(out),
                 "--quiet"]) == 1  # fmt: skip
    record = read(out / "sweep.json")
    schemas.validate(record, "sweep_results")
    assert record["definition"]["seeds"] == [0, 1] and len(record["cases"]) == 2
    for case in record["cases"]:
        error = read(out / case["folder"] / "error.json")
        schemas.validate(error, "sweep_error")
        assert error["key"] == case["key"] and error["error"].startswith("MocapFormatError")


def test_a_case_identity_is_what_its_metrics_inputs_give_back(tmp_path):
    """A sweep case is finished when the identity its metrics.json's `inputs` give back has
    the key of the identity in sweep.json. Every input file is named by name + SHA-256 in the
    one and as a file record in the other (a `meter_from` clip was left a file record, so a
    sweep with it never counted a case as finished and ran it again on every resume)."""
    beats, audio, rig = tmp_path / "beats.txt", tmp_path / "song.wav", tmp_path / "map.toml"
    for path in (beats, audio, rig):
        path.write_text(path.name)
    inputs = DanceInputs(SHORT, rig=str(rig), meter=MeterOptions(
        beats=str(beats), audio=str(audio), meter_from=str(SALSA)))  # fmt: skip
    written = json.loads(json.dumps(inputs_record(inputs, ["mujoco"], ["kinematic"])))
    planned = case_identity(inputs, ["mujoco"], ["kinematic"])
    assert identity_key(identity_from_record(written)) == identity_key(planned)


# --- what the schemas refuse: one real mistake in a real document ----------------------


def refused(document, name: str, change) -> str:
    """The one-line message of validating ``document`` after ``change`` (it must fail)."""
    broken = copy.deepcopy(document)
    change(broken)
    with pytest.raises(SchemaError) as caught:
        schemas.validate(broken, name, source=f"{name}.json")
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{name}.json: ")
    return message


def test_a_number_given_as_a_string_is_refused(default_run):
    def change(d):
        d["backends"]["mujoco"]["dynamic"]["balance"]["cop_margin_min_mm"] = "50.2"

    message = refused(default_run, "metrics", change)
    assert "backends.mujoco.dynamic.balance.cop_margin_min_mm: '50.2' is not of type" in message


def test_a_long_wrong_value_is_shortened_in_the_message(default_run):
    # reprlib.Repr() took no arguments before Python 3.12: this raised a TypeError on 3.11
    def change(d):
        d["backends"]["mujoco"]["dynamic"]["balance"]["cop_margin_min_mm"] = "5" * 200

    message = refused(default_run, "metrics", change)
    assert "cop_margin_min_mm: '5555" in message and "..." in message
    assert "5" * 60 not in message


def test_an_integer_field_with_a_fraction_is_refused(default_run):
    def change(d):
        d["trajectory"]["samples"] = 359.5

    assert "trajectory.samples: 359.5 is not of type 'integer'" in refused(
        default_run, "metrics", change)


def test_a_missing_required_field_is_refused(default_run):
    for path in (("motion", "fps"), ("backends", "dart", "status"),
                 ("backends", "pybullet", "dynamic", "balance", "fell"),
                 ("refinement", "zmp_margin_min_mm")):  # fmt: skip

        def change(d, path=path):
            parent = d
            for key in path[:-1]:
                parent = parent[key]
            del parent[path[-1]]

        message = refused(default_run, "metrics", change)
        assert f"{'.'.join(path)}: missing" in message


def test_a_newer_schema_version_is_refused_by_name(default_run, failures):
    for document in (default_run, failures):
        message = refused(document, "metrics", lambda d: d.__setitem__("schema", 99))
        assert "schema: version 99 is newer than this dancebench reads (1)" in message
    assert "schema: 1 was expected, got 0" in refused(default_run, "metrics",
                                                      lambda d: d.__setitem__("schema", 0))


def test_an_unknown_status_or_method_is_refused(default_run, failures):
    def status(d):
        d["backends"]["mujoco"]["status"] = "okay"

    assert "backends.mujoco.status: 'okay' is not one of" in refused(default_run, "metrics",
                                                                      status)  # fmt: skip

    def method(d):
        d["refinement"]["method"] = "magic"

    assert "refinement.method: 'magic' is not one of" in refused(default_run, "metrics", method)

    def reason(d):  # a failed engine must say why
        d["backends"]["unloadable"]["reason"] = None

    assert "backends.unloadable.reason: None is not of type 'string'" in refused(
        failures, "metrics", reason)


def test_a_field_the_layout_does_not_have_is_refused(default_run):
    message = refused(default_run, "metrics",
                      lambda d: d["trajectory"].__setitem__("sample", 359))  # fmt: skip
    assert "trajectory.sample: not a field of this object" in message


def test_the_keyposes_schema_refuses_a_missing_column_version_or_dance(keyposes_json):
    assert "keyposes[0].danced: missing" in refused(
        keyposes_json, "keyposes", lambda d: d["keyposes"][0].pop("danced"))
    assert "keyposes.json: schema: missing" in refused(keyposes_json, "keyposes",
                                                  lambda d: d.pop("schema"))  # fmt: skip
    assert "schema: version 2 is newer" in refused(keyposes_json, "keyposes",
                                                   lambda d: d.__setitem__("schema", 2))
    assert "dance: 'salsa' is not one of" in refused(keyposes_json, "keyposes",
                                                     lambda d: d.__setitem__("dance", "salsa"))


def test_an_unknown_schema_name_is_a_dancebench_error():
    with pytest.raises(DanceBenchError, match="unknown schema 'metric'; known: metrics,"):
        schemas.load("metric")


# --- the slow set: the other dances, their key-poses, a sweep that finishes ------------


@pytest.mark.slow  # three runs and two key-pose tables, about a minute
def test_the_other_dances_and_their_keyposes_are_valid(tmp_path):
    standing = run_cli(tmp_path / "standing", "--mocap", str(SHORT), "--dance", "standing",
                       "--backends", "mujoco")  # fmt: skip
    schemas.validate(standing, "metrics")
    assert standing["refinement"]["method"] == "refined"
    balance = run_cli(tmp_path / "balance", "--mocap", str(SHORT), "--dance", "paper",
                      "--balance", "--backends", "mujoco", "--mode", "kinematic")  # fmt: skip
    schemas.validate(balance, "metrics")
    assert balance["refinement"]["method"] == "balance"
    stepping = run_cli(tmp_path / "salsa", "--mocap", str(SALSA), "--backends", "mujoco",
                       "--mode", "dynamic")  # fmt: skip
    schemas.validate(stepping, "metrics")
    assert stepping["trajectory"]["steps"]["list"]
    assert stepping["backends"]["mujoco"]["dynamic"]["steps"]["timing_error_ms_max"] is not None
    for options in (["--dance", "standing"],
                    ["--dance", "paper", "--balance", "--compare-ik"]):  # fmt: skip
        out = tmp_path / f"table{len(options)}.json"
        assert main(["keyposes", "--mocap", str(SHORT), *options, "--json", str(out)]) == 0
        schemas.validate(read(out), "keyposes")
    assert {"balance", "ik_comparison"} <= set(read(out))


@pytest.mark.slow  # a sweep: a case that finishes, one that fails
def test_a_sweep_with_a_finished_and_a_failed_case_is_valid(tmp_path):
    broken = tmp_path / "broken.bvh"
    broken.write_text("HIERARCHY\nnonsense\n")
    out = tmp_path / "sweep"
    assert main(["sweep", "--clips", f"{broken},{SHORT}", "--seeds", "0", "--mode",
                 "kinematic", "--backends", "mujoco", "--workers", "2", "--out", str(out),
                 "--quiet"]) == 1  # fmt: skip
    record = read(out / "sweep.json")
    schemas.validate(record, "sweep_results")
    states = {}
    for case in record["cases"]:
        folder = out / case["folder"]
        if (folder / "metrics.json").exists():
            metrics = read(folder / "metrics.json")
            schemas.validate(metrics, "metrics")
            assert identity_key(identity_from_record(metrics["inputs"])) == case["key"]
            states[case["folder"]] = "finished"
        else:
            schemas.validate(read(folder / "error.json"), "sweep_error")
            states[case["folder"]] = "failed"
    assert sorted(states.values()) == ["failed", "finished"]
