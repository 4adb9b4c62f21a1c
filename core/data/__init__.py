"""The motion-capture clips bundled with dancebench (CMU dance captures; see README.md, LICENSE)."""

from pathlib import Path

DATA_DIR = Path(__file__).parent
DEFAULT_CLIP = "cmu_60_05_salsa_lead.bvh"


def default_clip() -> Path:
    """Path of the default clip, the salsa lead dancer (CMU trial 60_05)."""
    return DATA_DIR / DEFAULT_CLIP


def clips() -> tuple[Path, ...]:
    """Paths of every bundled BVH clip, sorted by file name."""
    return tuple(sorted(DATA_DIR.glob("*.bvh")))
