"""The motion-capture clips bundled with dancebench (CMU dance captures; see README.md, LICENSE)."""

from pathlib import Path

DATA_DIR = Path(__file__).parent
DEFAULT_CLIP = "cmu_60_05_salsa_lead.bvh"


#: Each bundled clip's provenance (README.md here has the full chain): the CMU trial and its
#: description, the rig map that reads it, and the repository and commit it was copied from.
PROVENANCE = {
    "cmu_60_05_salsa_lead.bvh": {
        "cmu_trial": "60_05", "description": "salsa dance (lead)", "rig": "daz_cmu",
        "source": "github.com/beemsoft/webxr-handtracking-playground@c75be0627feb6cd30ed1e269a7b4"
                  "a32f26e99404:public/shared/bvh/60/60_05_scaled.bvh",
    },
    "cmu_61_05_salsa_follow.bvh": {
        "cmu_trial": "61_05", "description": "salsa dance (follow)", "rig": "daz_cmu",
        "source": "github.com/beemsoft/webxr-handtracking-playground@c75be0627feb6cd30ed1e269a7b4"
                  "a32f26e99404:public/shared/bvh/61/61_05_scaled.bvh",
    },
    "cmu_05_03_modern_dance_cc.bvh": {
        "cmu_trial": "05_03", "description": "dance - sideways arabesque, turn step, folding "
                                             "arms", "rig": "cc_base",
        "source": "github.com/DragonForgedTheArtist/IClone-CMU-Mocap@79529f962ade3274163af53cd921"
                  "79cee2ed9407:All_BVH/subjects/005/005_03.bvh",
    },
    "cmu_05_02_modern_dance_pirouette_cc.bvh": {
        "cmu_trial": "05_02", "description": "dance - expressive arms, pirouette",
        "rig": "cc_base",
        "source": "github.com/DragonForgedTheArtist/IClone-CMU-Mocap@79529f962ade3274163af53cd921"
                  "79cee2ed9407:All_BVH/subjects/005/005_02.bvh",
    },
}  # fmt: skip
LICENCE = "CMU Graphics Lab Motion Capture Database terms (see LICENSE here)"


def default_clip() -> Path:
    """Path of the default clip, the salsa lead dancer (CMU trial 60_05)."""
    return DATA_DIR / DEFAULT_CLIP


def clip_path(clip) -> Path:
    """``clip`` as a path: an existing file as it is, else the bundled clip of that name (file
    name or stem, e.g. ``"cmu_05_03_modern_dance_cc"``).

    Raises:
        ClipNotFound: neither (the message names the bundled clips).
    """
    from dancebench.common.errors import ClipNotFound

    path = Path(clip)
    if path.is_file():
        return path
    bundled = bundled_clip(str(clip))
    if bundled is not None:
        return bundled
    raise ClipNotFound(f"{clip}: no such clip (a BVH file, or a bundled clip: {clip_names()})")


def bundled_clip(name: str) -> Path | None:
    """The bundled clip called ``name`` (file name or stem, as ``dancebench clips`` lists
    them), if there is one."""
    for path in clips():
        if name in (path.name, path.stem):
            return path
    return None


def clip_names() -> str:
    """The bundled clips' stems, comma-separated (for messages)."""
    return ", ".join(p.stem for p in clips())


def clips() -> tuple[Path, ...]:
    """Paths of every bundled BVH clip, sorted by file name."""
    return tuple(sorted(DATA_DIR.glob("*.bvh")))
