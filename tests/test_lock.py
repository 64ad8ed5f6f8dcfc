"""requirements.lock (pip-tools) agrees with pyproject.toml's ranges, and the venv with the lock.

A fresh clone installs from the lock (README, .ci/run), so a dependency added to,
removed from or narrowed in pyproject.toml without `bash requirements/refresh`
fails here.
"""

import os
import re
import tomllib
from importlib import metadata

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _pyproject_requirements() -> list[Requirement]:
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        project = tomllib.load(f)["project"]
    reqs = project["dependencies"] + project["optional-dependencies"]["dev"]
    return [Requirement(r) for r in reqs]


def _lock() -> tuple[dict[str, Version], set[str]]:
    """Pinned versions, and the names pip-compile says come straight from pyproject.toml."""
    pins, direct, current = {}, set(), None
    with open(os.path.join(ROOT, "requirements.lock")) as f:
        for line in f:
            m = re.match(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)", line)
            if m:
                current = canonicalize_name(m.group(1))
                pins[current] = Version(m.group(2))
            elif current and "tsloco (pyproject.toml)" in line:
                direct.add(current)
    return pins, direct


def test_lock_pins_every_dependency_within_its_range():
    pins, direct = _lock()
    reqs = _pyproject_requirements()
    names = {canonicalize_name(r.name) for r in reqs}
    missing = sorted(names - set(pins))
    assert not missing, f"in pyproject.toml but not in requirements.lock: {missing} (run bash requirements/refresh)"
    outside = [f"{r.name}=={pins[canonicalize_name(r.name)]} not in {r.specifier}" for r in reqs
               if not r.specifier.contains(pins[canonicalize_name(r.name)], prereleases=True)]
    assert not outside, f"requirements.lock outside pyproject.toml's ranges: {outside}"
    stale = sorted(direct - names)
    assert not stale, f"requirements.lock still pins removed dependencies: {stale} (run bash requirements/refresh)"


def test_installed_packages_are_the_locked_versions():
    pins, _ = _lock()
    wrong = []
    for name, version in pins.items():
        try:
            have = Version(metadata.version(name))
        except metadata.PackageNotFoundError:
            wrong.append(f"{name} not installed (lock: {version})")
            continue
        if have.public != version.public:  # torch 2.13.0+cpu is the lock's torch==2.13.0
            wrong.append(f"{name} {have} (lock: {version})")
    assert not wrong, f"this environment differs from requirements.lock: {wrong}"
