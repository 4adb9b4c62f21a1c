"""JSON Schemas (draft 2020-12) of the JSON files dancebench writes, shipped in the package.

- ``metrics``: a run's ``metrics.json`` (``dancebench run``, a sweep case,
  :func:`dancebench.play`'s ``metrics``);
- ``keyposes``: ``dancebench keyposes --json OUT``;
- ``sweep_results``: a sweep folder's ``sweep.json`` (its case folders hold a ``metrics.json``,
  or an ``error.json``: ``sweep_error``).

Each is ``<name>.schema.json`` in this folder; ``metrics``, ``keyposes`` and
``sweep_results`` carry the ``schema`` version they describe (1). :func:`load` reads one;
:func:`validate` checks a document with `jsonschema <https://python-jsonschema.readthedocs.io>`_
(``pip install 'jsonschema>=4.18'``; dancebench itself does not need it) and raises
:class:`~dancebench.common.errors.SchemaError`, one line naming the field path::

    from dancebench import schemas
    schemas.validate(json.loads(Path("results/run/metrics.json").read_text()), "metrics")
"""

from __future__ import annotations

import json
import re
from functools import cache
from importlib import resources

from dancebench.common.errors import DanceBenchError, SchemaError

#: the shipped schemas, by name (``<name>.schema.json``)
NAMES = ("metrics", "keyposes", "sweep_results", "sweep_error")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_LONGEST = 300  # characters of an error message, beyond which it is cut


def load(name: str) -> dict:
    """The schema ``name`` (one of :data:`NAMES`) as a fresh dict."""
    if name not in NAMES:
        raise SchemaError(f"unknown schema {name!r}; known: {', '.join(NAMES)}")
    text = resources.files(__name__).joinpath(f"{name}.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


def supported_version(name: str) -> int | None:
    """The ``schema`` version the schema ``name`` describes (None: it has no such field)."""
    version = load(name).get("properties", {}).get("schema", {}).get("const")
    return version if isinstance(version, int) else None


def validate(document, name: str, *, source: str | None = None) -> None:
    """Check ``document`` (parsed JSON) against the schema ``name``.

    Raises :class:`~dancebench.common.errors.SchemaError` with one line, ``[source: ]path:
    problem`` (``backends.mujoco.status: 'okay' is not one of ['ok', 'failed',
    'unavailable']``); a document whose ``schema`` version is newer than the schema's is
    named as such first. Needs ``jsonschema`` (a :class:`DanceBenchError` saying how to
    install it otherwise).
    """
    where = f"{source}: " if source else ""
    supported = supported_version(name)
    version = document.get("schema") if isinstance(document, dict) else None
    if (supported is not None and isinstance(version, int) and not isinstance(version, bool)
            and version > supported):  # fmt: skip
        raise SchemaError(f"{where}schema: version {version} is newer than this dancebench "
                          f"reads ({supported}); upgrade dancebench to read it")  # fmt: skip
    from jsonschema.exceptions import best_match

    error = best_match(_validator(name).iter_errors(document))
    if error is not None:
        path, problem = _describe(_within_alternatives(error, best_match))
        raise SchemaError(f"{where}{path}: {problem}")


@cache
def _validator(name: str):
    try:
        from jsonschema import Draft202012Validator
        from referencing import Registry, Resource
    except ImportError:
        raise DanceBenchError("validating against dancebench's schemas needs jsonschema: "
                              "pip install 'jsonschema>=4.18'") from None  # fmt: skip
    shipped = [load(n) for n in NAMES]
    registry = Registry().with_resources(
        (schema["$id"], Resource.from_contents(schema)) for schema in shipped
    )
    return Draft202012Validator(shipped[NAMES.index(name)], registry=registry)


def _path(parts) -> str:
    """``backends.mujoco.kinematic``, ``keyposes[0].adapted``, ``measures["pose.x"]``."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        elif _IDENTIFIER.match(str(part)):
            out += f".{part}" if out else str(part)
        else:
            out += f"[{json.dumps(str(part))}]"
    return out or "(the document)"


def _within_alternatives(error, best_match):
    """For an ``anyOf``/``oneOf`` the document fits none of (a field that may be null or an
    object, say), the best error inside the alternatives of the right JSON type: what is
    wrong with the object, not that it is not null."""
    while error.validator in ("anyOf", "oneOf") and error.context:
        fitting = [e for e in error.context if e.validator != "type" or e.relative_path]
        if not fitting:
            break
        error = best_match(fitting)
    return error


def _describe(error) -> tuple[str, str]:
    """The field path and the problem, one line each, of a jsonschema error."""
    parts = list(error.absolute_path)
    instance = error.instance
    if error.validator == "required" and isinstance(instance, dict):
        missing = [f for f in error.validator_value if f not in instance]
        if missing:
            return _path([*parts, missing[0]]), "missing (a required field)"
    if error.validator == "additionalProperties" and isinstance(instance, dict):
        known = set(error.schema.get("properties", {}))
        extra = sorted(k for k in instance if k not in known)
        if extra:
            return _path([*parts, extra[0]]), "not a field of this object (unexpected)"
    problem = error.message
    if error.validator == "const":
        problem += f", got {instance!r}"
    if error.validator in ("anyOf", "oneOf") and "description" in error.schema:
        problem += f" ({error.schema['description']})"
    if error.validator == "enum" and len(error.validator_value) > 8:
        what = error.schema.get("description", "see the schema")
        problem = f"{instance!r} is not one of the {len(error.validator_value)} allowed ({what})"
    shown = repr(instance)
    if problem.startswith(shown) and len(shown) > 60:
        import reprlib

        short = reprlib.Repr()  # Python 3.11's Repr takes no arguments (3.12 added them)
        short.maxstring = short.maxother = 40
        short.maxdict = short.maxlist = 3
        problem = short.repr(instance) + problem[len(shown):]
    problem = " ".join(problem.split())
    if len(problem) > _LONGEST:
        problem = problem[: _LONGEST - 3] + "..."
    return _path(parts), problem


__all__ = ["NAMES", "load", "supported_version", "validate"]
