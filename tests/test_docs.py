"""The reference in docs/ matches the code (issue 27): every command's every option is in
docs/cli.md, every field the metrics schema knows (validated against real runs by
tests/test_schemas.py) is in docs/results.md, every engine alternative `sensitivity` plays is
in docs/cli.md, and every link between README and the docs lands on a file and a heading."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from dancebench.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def slug(title: str) -> str:
    """GitHub's anchor of a heading."""
    return re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")


def headings(page: Path) -> set[str]:
    out, code = set(), False
    for line in page.read_text().splitlines():
        if line.startswith("```"):
            code = not code
        elif not code and re.match(r"#{1,6} ", line):
            out.add(slug(line.split(" ", 1)[1]))
    return out


def commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sorted(sub.choices.items())


@pytest.mark.parametrize("name, command", commands(), ids=[n for n, _ in commands()])
def test_every_option_of_every_command_is_in_the_cli_reference(name, command):
    text = (DOCS / "cli.md").read_text()
    assert f"dancebench {name}" in text, f"docs/cli.md does not describe `dancebench {name}`"
    missing = [option for action in command._actions for option in action.option_strings
               if option.startswith("--") and option != "--help" and f"`{option}" not in text
               and f"{option} " not in text and f"{option}`" not in text]  # fmt: skip
    assert missing == [], f"docs/cli.md lacks {name}'s {', '.join(missing)}"


def _fields(node, depth: int, seen=None) -> set[str]:
    """The property names of a schema node down to ``depth`` levels, through $refs."""
    schema = json.loads((ROOT / "core" / "schemas" / "metrics.schema.json").read_text())
    defs = schema.get("$defs", {})
    seen = set() if seen is None else seen
    out: set[str] = set()

    def walk(n, d):
        if not isinstance(n, dict) or d < 0:
            return
        ref = n.get("$ref")
        if ref and ref not in seen:
            seen.add(ref)
            walk(defs[ref.rsplit("/", 1)[-1]], d)
            seen.discard(ref)
        for key in ("anyOf", "oneOf", "allOf"):
            for option in n.get(key, []):
                walk(option, d)
        for name, child in (n.get("properties") or {}).items():
            out.add(name)
            walk(child, d - 1)
        walk(n.get("items"), d)

    walk(node, depth)
    return out


def test_every_metrics_field_the_schema_knows_is_in_the_results_reference():
    schema = json.loads((ROOT / "core" / "schemas" / "metrics.schema.json").read_text())
    text = (DOCS / "results.md").read_text()
    fields = _fields(schema, 2)
    assert len(fields) > 60  # the walk reached the nested blocks
    named = {word for span in re.findall(r"`([^`]+)`", text) for word in re.findall(r"\w+", span)}
    missing = sorted(fields - named)
    assert missing == [], f"docs/results.md lacks the metrics fields {missing}"


def test_every_sensitivity_alternative_is_in_the_cli_reference():
    from dancebench.backends.fairness import ALTERNATIVES

    text = (DOCS / "cli.md").read_text()
    words = {"elliptic_cone": "elliptic cone", "noslip": "noslip",
             "implicitfast_integrator": "implicitfast integrator",
             "solver_iterations_200": "200 solver iterations", "erp_0.8": "contact ERP 0.8",
             "pgs_lcp": "PGS"}  # fmt: skip
    assert {n for a in ALTERNATIVES.values() for n in a} == set(words)
    for phrase in words.values():
        assert phrase in " ".join(text.split()), phrase


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_every_link_lands_on_a_file_and_a_heading(page):
    for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
        if target.startswith(("http://", "https://")):
            continue
        path, _, anchor = target.partition("#")
        where = (page.parent / path) if path else page
        assert where.exists(), f"{page.name}: link to a missing {target}"
        if anchor and where.suffix == ".md":
            assert anchor in headings(where), f"{page.name}: no heading #{anchor} in {path}"


def test_readme_keeps_the_quick_start_concepts_and_exit_status_and_links_every_page():
    readme = (ROOT / "README.md").read_text()
    for heading in ("## Quick start", "## What happens in a run", "| status | meaning |"):
        assert heading in readme
    for page in DOCS.glob("*.md"):
        assert f"(docs/{page.name})" in readme, f"README does not link docs/{page.name}"
    assert len(readme) < 40_000  # the reference lives in docs/
