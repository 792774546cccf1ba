"""Package discovery for hdabench's mapped layout (configuration lives in pyproject.toml).

The top level shows the pipeline (``hdabench/``, ``loaders/``, ``baselines/``, ``metrics/``,
``leaderboard/``), but everything installs inside the one namespace ``hdabench.*``. Every
package under each folder is found by :func:`setuptools.find_packages` and mapped to its
folder, so a new subpackage can never be left out of the wheel (a hand-kept list once
dropped ``hdabench.synth`` and ``hdabench.render``); ``tests/test_packaging.py`` checks the
built wheel against the checkout.
"""

from __future__ import annotations

from setuptools import find_packages, setup

# installed namespace -> folder in the repository
MAPPED = {
    "hdabench": "hdabench",
    "hdabench.loaders": "loaders",
    "hdabench.baselines": "baselines",
    "hdabench.metrics": "metrics",
    "hdabench.leaderboard": "leaderboard",
}


def _packages() -> tuple[list[str], dict[str, str]]:
    packages: list[str] = []
    package_dir: dict[str, str] = {}
    for name, folder in MAPPED.items():
        packages.append(name)
        package_dir[name] = folder
        for sub in find_packages(folder, exclude=["*.tests", "*.tests.*"]):
            packages.append(f"{name}.{sub}")
            package_dir[f"{name}.{sub}"] = f"{folder}/{sub.replace('.', '/')}"
    return sorted(set(packages)), package_dir


PACKAGES, PACKAGE_DIR = _packages()
setup(packages=PACKAGES, package_dir=PACKAGE_DIR)
