"""Shared test helpers."""

import matplotlib.image
import numpy as np
import pytest


def _is_picture(path, min_colours=20):
    """A real PNG with more than a blank canvas in it: at least ``min_colours`` colours."""
    assert path.is_file() and path.stat().st_size > 5_000
    img = matplotlib.image.imread(path)
    assert img.ndim == 3 and min(img.shape[:2]) > 100
    colours = np.unique(np.round(img[..., :3] * 255).reshape(-1, 3), axis=0)
    return len(colours) >= min_colours


@pytest.fixture
def is_picture():
    """``is_picture(path, min_colours=20)``: see :func:`_is_picture`."""
    return _is_picture
