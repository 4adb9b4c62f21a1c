"""The one import package, ``dancebench``, is ``src/dancebench``: a symlink to the design card's
core/, whose ``backends`` and ``robots`` are symlinks to the card's backends/ and robots/.

The files stay in core/, backends/ and robots/; the symlinks give them the folder shape of their
import names (``dancebench.refine`` is src/dancebench/refine/, that is core/refine/). So no
``package_dir`` mapping is needed beyond the src layout, and an editable install is a plain path
entry (src/ in a .pth file), which type checkers, IDEs and code browsers follow, rather than
setuptools' import-hook finder, which they cannot. Only ``dancebench`` is in src/, so nothing else
becomes importable. A wheel holds regular files, the same as with the mapping (the symlinks are
followed). Everything else about the distribution is in pyproject.toml.
"""

from setuptools import find_packages, setup

setup(packages=find_packages("src"), package_dir={"": "src"})
