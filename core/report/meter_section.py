"""The report's meter section: where the beats came from, and how sure the choice was.

For a meter estimated from the motion (or from a partner's clip), the candidate tempi the
beat level was chosen from, with their probabilities and the evidence that weighed most,
then the meter panel (:mod:`dancebench.report.meter_plot`).
"""

from __future__ import annotations

from dancebench.report.document import Heading, Image, Paragraph, table
from dancebench.report.headline import fmt

MAX_ROWS = 6  #: candidates listed (the most probable); the count says how many
#: the evidence shown per candidate: (metrics field, column title)
SHOWN = (("velocity_power", "velocity line [log]"), ("landing_lock", "landings on the beat"),
         ("waist_lock", "waist on beat or bar"), ("accent_f", "body stops on the grid"))

#: keyed by metrics.json's meter "source", which may be missing (None)
_SOURCES: dict[str | None, str] = {
    "estimated": "estimated from the motion",
    "clip": "estimated from the motion of another clip of the recording",
    "audio": "tracked in the music",
    "file": "read from the beat file",
    "bpm": "given as --bpm",
}


def meter_section(metrics: dict, plots) -> list:
    meter = metrics.get("meter") or {}
    source = meter.get("source")
    words = (f"The beats were {_SOURCES.get(source, source)}: {fmt(meter.get('bpm'))} bpm, "
             f"{meter.get('beats_per_bar')} beats a bar, confidence "
             f"{fmt(meter.get('confidence'))}.")  # fmt: skip
    if meter.get("from_clip"):
        words += f" The other clip: `{meter['from_clip']}`."
    candidates = meter.get("candidates") or []
    blocks: list = [Heading(2, "The meter")]
    if candidates:
        words += (" The tempo is the most probable of the candidate beat levels below (the "
                  "motion's strongest periodicities and their octave and triple relations), "
                  "scored on the evidence of what a beat is in dance: the steps, the waist's "
                  "bounce, the body's accents and a prior over dance tempi. Its probability is "
                  "the confidence, calibrated on synthetic dances of known tempo: a confidence "
                  "of 0.5 or more was right at least 90 % of the time on dances the calibration "
                  "had not seen.")  # fmt: skip
        rows = [(fmt(c["bpm"]), c["relation"], fmt(c["probability"]),
                 *[fmt((c.get("evidence") or {}).get(k)) for k, _ in SHOWN], c["made_from"])
                for c in candidates[:MAX_ROWS]]  # fmt: skip
        blocks += [Paragraph(words),
                   table(("bpm", "to chosen", "probability", *[t for _, t in SHOWN],
                          "made from"), rows, "rlr" + "r" * len(SHOWN) + "l")]  # fmt: skip
        if len(candidates) > MAX_ROWS:
            blocks.append(Paragraph(f"{len(candidates) - MAX_ROWS} less probable candidates "
                                    "are in metrics.json `meter.candidates`."))  # fmt: skip
    else:
        blocks.append(Paragraph(words))
    if "meter" in plots.plots:
        plot = plots.plots["meter"]
        blocks.append(Image(plot.name, plot.title, plot.caption))
    else:
        blocks.append(Paragraph(f"*No figure: {plots.missing.get('meter', 'not drawn')}.*"))
    return blocks
