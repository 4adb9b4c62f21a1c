"""The report of ``dancebench sensitivity``: a measure x engine x setting table with each
engine's spread, and the cross-engine differences that persist across settings."""

from __future__ import annotations

from dancebench.report.document import Block, Bullets, Heading, Paragraph, Table


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def sensitivity_blocks(document: dict) -> list[Block]:
    """Report blocks of a sensitivity document
    (:func:`dancebench.run.sensitivity.run_sensitivity`)."""
    from dancebench.run.sensitivity import MEASURES

    cases = document["cases"]
    inputs = document["inputs"]
    blocks: list[Block] = [
        Heading(1, "Engine-settings sensitivity"),
        Paragraph(f"Dance: {inputs['mocap']['name']}, seed {inputs['seed']}, retarget "
                  f"{inputs.get('retarget')}, balance {inputs.get('balance')}; dynamic mode. "
                  "Each engine under the fairness protocol (1 ms), at 0.5 and 2 ms, and with "
                  "its documented alternative contact settings."),  # fmt: skip
    ]
    failed = [f"{engine} {name}: {case['reason']}" for engine, of in cases.items()
              for name, case in of.items() if case["status"] != "ok"]  # fmt: skip
    if failed:
        blocks += [Heading(2, "Runs that did not finish"), Bullets(tuple(failed))]
    for engine, of_engine in cases.items():
        names = list(of_engine)
        header = ("measure", *names, "spread")
        rows = []
        for measure in MEASURES:
            values = [of_engine[n]["measures"].get(measure) for n in names]
            spread = document["spread"].get(measure, {}).get(engine, {})
            rows.append((measure, *map(_cell, values),
                         _cell(spread.get("spread", spread.get("true_fraction")))))  # fmt: skip
        blocks += [Heading(2, engine), Paragraph("Settings: " + "; ".join(
            f"{n} = dt {1e3 * of_engine[n]['timestep_s']:g} ms"
            + (f", {of_engine[n]['options']}" if of_engine[n]["options"] else "")
            for n in names) + "."), Table(header, tuple(rows))]  # fmt: skip
    persisting = document["persisting"]
    blocks.append(Heading(2, "Cross-engine differences that persist across settings"))
    if persisting:
        blocks.append(Bullets(tuple(
            f"{p['measure']}: {p['engines'][0]} vs {p['engines'][1]}"
            + (f", {p['higher']} higher by at least {p['gap']:.4g} under every setting"
               if p.get("gap") is not None else ", different under every setting")
            for p in persisting)))  # fmt: skip
    else:
        blocks.append(Paragraph("None: every difference between engines is within what the "
                                "settings alone move."))  # fmt: skip
    blocks.append(Paragraph("A difference persists when every setting of one engine gives a "
                            "value beyond every setting of the other (by more than the "
                            "measure's noise floor); any other difference between engines is "
                            "within what configuration alone moves."))  # fmt: skip
    return blocks
