"""Maps the design card's top-level folders onto the one import package, ``dancebench``.

core/ is ``dancebench``; backends/ and robots/ are ``dancebench.backends`` and
``dancebench.robots``. Everything else about the distribution is in pyproject.toml.
"""

from setuptools import find_packages, setup

FOLDERS = {"dancebench": "core", "dancebench.backends": "backends", "dancebench.robots": "robots"}

packages = []
for package, folder in FOLDERS.items():
    packages += [package, *(f"{package}.{sub}" for sub in find_packages(folder))]

setup(packages=packages, package_dir=FOLDERS)
