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


@pytest.fixture
def tiny_membrane_setup():
    """``tiny_membrane_setup(**changes)``: a Membrane_setup run small enough for a test,
    24 × 8 atoms, two stages of 20 steps and 40 final steps, a frame every 10."""
    from aseleaf.figures import membrane_setup as ms

    def make(**changes):
        kw = dict(nx=24, ny=8, scale=1 / 6, stages=2, stage_steps=20, final_steps=40,
                  traj_interval=10,
                  waves=(2, 1))
        return ms.Setup(**{**kw, **changes})

    return make
