"""The musical meter: beat grids from a beat file or a BPM (:mod:`.beats`), metrical classes,
and the meter estimated from the motion (:mod:`.tempo`). Seconds."""
