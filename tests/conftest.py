"""Fixtures shared by the test folders: the checkout's root and a check that a PNG is a picture."""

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
