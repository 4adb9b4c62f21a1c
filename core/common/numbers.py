"""Small number helpers for JSON-ready measures: metres to millimetres, shares of frames."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def mm(value) -> float | None:
    """A length [m] in millimetres rounded to 1 nm; None for None, NaN or infinity."""
    return None if value is None or not np.isfinite(value) else round(float(value) * 1e3, 6)


def finite_min_mm(values: np.ndarray):
    """Smallest finite margin [mm]; frames without a support polygon (-inf) are left to the
    outside fraction. None when no frame has one."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return mm(values.min()) if values.size else None


def fraction(mask: npt.ArrayLike) -> float | None:
    """Share of frames where ``mask`` holds; None without frames (e.g. fallen from the start,
    where 0 would read as perfect balance)."""
    mask = np.asarray(mask)
    return round(float(mask.mean()), 6) if mask.size else None
