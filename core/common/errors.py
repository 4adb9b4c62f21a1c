"""The one exception tree of dancebench.

Every error a user can provoke with bad input derives from :class:`DanceBenchError`; the CLI
turns it into one line on stderr and exit status 2. Messages name the file/field and what is
wrong, and where there is a choice, the valid alternatives.
"""


class DanceBenchError(Exception):
    """Base of every error dancebench raises on purpose."""


class MocapFormatError(DanceBenchError):
    """A motion-capture file is malformed (names the file, the line and the problem)."""


class SkeletonMapError(DanceBenchError):
    """A motion-capture skeleton cannot be mapped onto the body model."""


class BeatFileError(DanceBenchError):
    """A beat annotation file or meter option is empty, unsorted, negative or impossible."""


class MeterError(DanceBenchError):
    """The musical meter cannot be built or estimated from what was given."""


class RetargetError(DanceBenchError):
    """Key-pose synthesis, adaptation or retargeting got input it cannot work with."""


class RobotModelError(DanceBenchError):
    """The robot description is inconsistent or a requested frame/joint does not exist."""


class BackendError(DanceBenchError):
    """Base of engine-backend errors."""


class BackendNotFound(BackendError):
    """An unknown backend name, or a known one whose engine is not installed."""


class SimulationDiverged(BackendError):
    """An engine produced NaN/inf or exploding velocities."""


class EngineError(BackendError):
    """An engine call failed; the engine's own exception is chained as ``__cause__``."""


class ClipNotFound(DanceBenchError, FileNotFoundError):
    """A clip named by a path that does not exist and by no bundled clip's name."""


class TrajectoryError(DanceBenchError, ValueError):
    """A trajectory of the wrong shape, joints or values for a backend to play."""


class SchemaError(DanceBenchError, ValueError):
    """A JSON document that does not match its dancebench schema (:mod:`dancebench.schemas`;
    names the field path and what is wrong), or a schema name that does not exist."""
