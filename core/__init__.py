"""dancebench: human dance motion capture retargeted onto NAO and measured in three engines.

The subpackages are the pipeline's stages, in the order a dance goes through them; each
imports only the stages before it and the shared utilities (``tests/test_layout.py`` checks):

1. :mod:`.common` - the small utilities every stage shares (errors, atomic writes, progress,
   rotations, balance geometry, number formatting);
2. :mod:`.mocap` - motion capture in: BVH, forward kinematics, rig maps, the body model;
3. :mod:`.meter` - the musical meter: beats, bars, metrical classes, tempo estimation;
4. :mod:`.keyposes` - the representation and key-poses of the paper's sec. 3.1-3.2: TGA
   spheres, key-pose synthesis (eq. 1), adaptation to NAO (eqs. 2-5);
5. :mod:`.retarget` - retargeting (eqs. 6-15), joint limits, eq. 16, the beat-synchronous
   trajectory (sec. 3.3) and its engine-free balance;
6. :mod:`.refine` - beyond the paper: optimised retargeting, balance, self-collision repair;
7. :mod:`.measures` - what a backend's recording says: similarity, limits, collisions,
   balance, cross-engine agreement;
8. :mod:`.run` - a dance prepared and played through the backends (``prepare_dance``,
   ``run_benchmark``), provenance, baselines;
9. :mod:`.report` - the results folder and the report a person reads;
10. :mod:`.sweep` - many runs, in parallel, resumable, summarised;
11. :mod:`.commands` and :mod:`.cli` - the command line; :mod:`.api` - the Python API
    (``load_clip``, ``make_dance``, ``play``, ``write_report``, re-exported here lazily).

Beside them, below every stage: :mod:`.robots` (NAO as data, its kinematics) and
:mod:`.backends` (PyBullet, MuJoCo and DART behind one interface; imports only
:mod:`.common` and :mod:`.robots`). :mod:`.data` holds the bundled clips.

Frames: every position is in metres, in a right-handed z-up frame. Angles are radians.
Times are seconds.
"""

from importlib.metadata import PackageNotFoundError as _NotInstalled
from importlib.metadata import version as _version

try:
    __version__ = _version("dancebench")
except _NotInstalled:  # a source tree used without installing it
    __version__ = "0+unknown"

#: The Python API (:mod:`dancebench.api`), loaded on first use: ``import dancebench`` stays
#: light (no numpy, no engine) until one of these is touched.
_API = ("load_clip", "make_dance", "play", "write_report")
__all__ = [*_API, "DanceBenchError", "__version__"]


def __getattr__(name: str):
    if name in _API:
        from dancebench import api

        return getattr(api, name)
    if name == "DanceBenchError":
        from dancebench.common.errors import DanceBenchError

        return DanceBenchError
    raise AttributeError(f"module 'dancebench' has no attribute {name!r}")
