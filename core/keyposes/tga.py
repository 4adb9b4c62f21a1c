"""Topological Gesture Analysis (Naveda & Leman 2010) as the paper uses it.

TGA samples each joint's trajectory at the musical events of one metrical class (say, the
second quarter of beat 1 of every bar) and summarises the resulting point cloud as a sphere:
a centre and a radius. One sphere per joint and class is the dance's spatiotemporal
representation, from which key-poses are later drawn (paper, sec. 3.1-3.2).

Radius rule: ``radius = variability * rms``, where ``rms`` is the root-mean-square distance
of the class's points from their centre (the mean), i.e. ``sqrt(trace(covariance))``.
Why this rule:

- every sample counts, so it is stable with the ~10 bars a short clip gives per class,
  where a percentile of 10 distances would jump from sample to sample;
- it scales linearly with the points, which the paper's segment resizing (eq. 2:
  ``r' = r * redim``) assumes;
- ``variability`` is the knob the paper turns ("variability-4" in its Fig. 5, whose scale it
  does not define): 0 collapses every sphere to its centre, 1 is the measured spread, larger
  values allow more variation than the dancer showed. For points spread like a 3-D Gaussian,
  ``rms`` is ``sqrt(3)`` standard deviations per axis, and about 61 % of points lie inside.

Positions are metres in the body-centred frame (:func:`dancebench.mocap.body_model.to_body_frame`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dancebench.common.errors import MeterError


@dataclass(frozen=True)
class TGA:
    """Spherical distributions of joint positions per metrical class.

    Attributes:
        labels: Body-model labels, in the order of the second axis below.
        centres: Mean position [m], body frame. Shape (n_classes, n_labels, 3).
        radii: ``variability`` x RMS distance from the centre [m]. Shape (n_classes, n_labels).
        counts: Frames sampled for each class. Shape (n_classes,).
        variability: The radius multiplier used.
        support: The human's support per class, beside the spheres
            (:class:`dancebench.keyposes.support.MetricalSupport`), where it was measured.
    """

    labels: tuple[str, ...]
    centres: np.ndarray
    radii: np.ndarray
    counts: np.ndarray
    variability: float
    support: object = None

    @property
    def n_classes(self) -> int:
        return self.centres.shape[0]

    def sphere(self, metrical_class: int, label: str) -> tuple[np.ndarray, float]:
        """Centre (3,) [m] and radius [m] of one joint's sphere in one class."""
        j = self.labels.index(label)
        return self.centres[metrical_class, j], float(self.radii[metrical_class, j])


def build_tga(
    body_points: dict[str, np.ndarray],
    class_index: np.ndarray,
    n_classes: int,
    variability: float = 1.0,
) -> TGA:
    """Build the TGA spheres from body-frame points and per-frame metrical classes.

    Args:
        body_points: Label -> positions [m] in the body frame, each shape (frames, 3).
        class_index: Metrical class per frame, -1 for frames outside every class.
            Shape (frames,), from :func:`dancebench.meter.beats.metrical_classes`.
        n_classes: Number of classes.
        variability: Radius multiplier, >= 0 (see the module docstring).

    Raises:
        MeterError: mismatched shapes, a class index out of range, a bad variability, or a
            class that no frame falls in (the motion covers too few bars).
    """
    labels = tuple(body_points)
    points = np.stack([np.asarray(body_points[k], dtype=float) for k in labels], axis=1)
    class_index = np.asarray(class_index)
    if class_index.shape != points.shape[:1]:
        raise MeterError(
            f"class_index has shape {class_index.shape}, points have {points.shape[0]} frames"
        )
    if not (np.isfinite(variability) and variability >= 0):
        raise MeterError(f"variability must be a number >= 0, got {variability!r}")
    if class_index.size and (class_index.max() >= n_classes or class_index.min() < -1):
        raise MeterError(f"class indices must lie in -1..{n_classes - 1}")
    used = class_index >= 0
    classes, samples = class_index[used], points[used]
    counts = np.bincount(classes, minlength=n_classes)
    if (empty := np.flatnonzero(counts == 0)).size:
        raise MeterError(
            f"metrical class(es) {', '.join(map(str, empty))} of {n_classes} have no frames: "
            "the motion covers too few bars for this resolution"
        )
    sums = np.zeros((n_classes,) + points.shape[1:])
    np.add.at(sums, classes, samples)
    centres = sums / counts[:, None, None]
    squared = np.sum((samples - centres[classes]) ** 2, axis=2)  # (samples, labels)
    mean_squared = np.zeros((n_classes, len(labels)))
    np.add.at(mean_squared, classes, squared)
    radii = variability * np.sqrt(mean_squared / counts[:, None])
    for array in (centres, radii, counts):
        array.setflags(write=False)
    return TGA(labels, centres, radii, counts, float(variability))
