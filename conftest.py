"""The whole suite's setting (tests/ and the notebooks nbval runs).

It never reads the user's run cache: SKELREPRO_CACHE points at a fresh temporary folder
for the whole session (the notebooks' kernels and the runner's inherit it), and the smoke
profile's output is emptied, so a warm cache cannot hide a cold-start failure. Tiers: ``pytest -m "not slow and not notebook"``
is the unit tier (about two minutes); CI runs everything.
"""
from __future__ import annotations

import os
import shutil
import tempfile

import pytest

_CACHE = tempfile.mkdtemp(prefix="skelrepro-test-cache-")
os.environ["SKELREPRO_CACHE"] = _CACHE
# the smoke profile's output (build/smoke: its store, tables, figures) starts empty too: a
# record or table left by an earlier run would hide what a cold start does. The first
# process empties it, before any worker (pytest-xdist) starts.
if "PYTEST_XDIST_WORKER" not in os.environ:
    shutil.rmtree(os.path.join(os.path.dirname(os.path.abspath(__file__)), "build", "smoke"), ignore_errors=True)


def pytest_sessionfinish(session, exitstatus):
    shutil.rmtree(_CACHE, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    """Every notebook cell nbval collects is of the ``notebook`` tier, and all of them run on
    one worker, in order (06 reads every other notebook's tables); a test marked
    ``after_notebooks`` joins them there, after the last; every test that reads the real
    data (the ``real_root`` fixture) is of the ``realdata`` tier."""
    after = [item for item in items if item.get_closest_marker("after_notebooks")]
    for item in items:
        if "real_root" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.realdata)
        if item.path.suffix == ".ipynb" or item in after:
            item.add_marker(pytest.mark.xdist_group("notebooks"))
        if item.path.suffix == ".ipynb":
            item.add_marker(pytest.mark.notebook)
    for item in after:
        items.remove(item)
    items.extend(after)
