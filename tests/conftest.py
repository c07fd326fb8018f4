"""Fixtures shared by the test folders (the checkout's root, a check that a PNG is a picture) and
the order the test files run in."""

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread


@pytest.fixture(scope="session")
def repository() -> Path:
    """The root of the checkout (holds README.md, docs/, examples/)."""
    return Path(__file__).resolve().parents[1]


def _assert_real_png(path: Path, min_size_px: int = 300) -> np.ndarray:
    assert path.stat().st_size > 10_000, f"{path} is too small to be a figure"
    image = imread(path)
    assert image.shape[0] > min_size_px and image.shape[1] > min_size_px, image.shape
    # Not blank: many distinct colours and some dark (axes, text) pixels.
    pixels = image[..., :3].reshape(-1, 3)
    codes = np.round(pixels * 15).astype(int) @ np.array([256, 16, 1])
    assert np.unique(codes).size > 20, f"{path} has too few colours"
    assert np.mean(pixels.sum(axis=1) < 1.0) > 0.001, f"{path} has no dark pixels"
    return image


@pytest.fixture
def assert_real_png() -> Callable[..., np.ndarray]:
    """``assert_real_png(path)``: the file is a PNG of a drawn figure, not a blank one; returns
    its pixels."""
    return _assert_real_png


#: The slowest test files, slowest first (their share of the suite's time over both workers,
#: ``python -m pytest -q --durations=0``, 2026-12-25): they are collected first and the rest
#: after them in their own order, so that pytest-xdist's ``--dist loadfile``, which hands the
#: files out in collection order as workers come free (with ``--no-loadscope-reorder``, in
#: ``pyproject.toml``), does not start a long file last while the other worker has nothing left
#: to do. Two runs in a row, 2026-12-25: 413.8 s with xdist's own order (by number of tests),
#: 381.8 s with this one.
SLOWEST_FILES = (
    "tests/experiments/test_experiment_carry.py",
    "tests/experiments/test_experiment_contact.py",
    "tests/station/test_harness.py",
    "tests/station/test_periodic_runs.py",
    "tests/station/test_lcm_link.py",
    "tests/station/test_lcm_controller.py",
    "tests/experiments/test_experiment_lift.py",
    "tests/station/test_station.py",
    "tests/experiments/test_skills.py",
    "tests/station/test_loop.py",
    "tests/experiments/test_sweep.py",
    "tests/experiments/test_cli.py",
    "tests/station/test_faults.py",
    "tests/station/test_taught.py",
    "tests/station/test_lcm_shared_driver.py",
)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The files of ``SLOWEST_FILES`` first, in that order; the order within a file and of the
    other files is kept (the sort is stable)."""
    rank = {name: index for index, name in enumerate(SLOWEST_FILES)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))
