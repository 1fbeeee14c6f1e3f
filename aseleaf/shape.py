"""Map a strip's material points onto a moving frame: Eq. `uform2` with q = 0.

A strip solution (analytic, Secs. V–VIII, or Euler–Lagrange, Sec. XI) is a
centre line l(θ) and a frame r̂1, r̂2, r̂3 along it. A material point (x, y, z)
of the strip, with y = 0 on the centre line and z = 0 on the mid-plane, sits at

    u = l(θ) + r̂2(θ) y + r̂3(θ) z,   θ = x / R

(the paper's numerical convention dx = R dθ, √g_xx = 1 − y/R).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .errors import InputError

#: frame(θ_m) -> (l_m3, r2_m3, r3_m3): centre line and frame vectors at angles θ_m.
Frame = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def frame_positions(
    material_i3: np.ndarray,
    R: float,
    frame: Frame,
    theta_period: float | None = None,
    wavelength: float | None = None,
) -> np.ndarray:
    """Positions u_i = l(θ_i) + r̂2 y_i + r̂3 z_i for material points (x_i, y_i, z_i).

    With ``theta_period`` Θ and ``wavelength`` λ the frame is taken as periodic
    in θ with period Θ and the centre line advances by λ x̂ per period, so
    ``frame`` need only be known on [0, Θ).

    Parameters
    ----------
    material_i3 : numpy.ndarray
        (N, 3) material positions; θ_i = x_i/R.
    R : float
        The bending radius: material length per radian of θ.
    frame : callable
        θ_m ↦ (l_m3, r2_m3, r3_m3), the centre line and frame vectors (for one:
        :func:`aseleaf.analytic.oscillating_frame`).
    theta_period, wavelength : float, optional
        Θ and λ of a periodic frame, both or neither.

    Returns
    -------
    numpy.ndarray
        (N, 3) positions.

    Raises
    ------
    InputError
        For a bad shape, R ≤ 0, or a period without its wavelength.
    """
    X = np.asarray(material_i3, dtype=float)
    if X.ndim != 2 or X.shape[1] != 3:
        raise InputError(f"material positions must have shape (N, 3), got {X.shape}")
    if not R > 0:
        raise InputError(f"R must be positive, got {R!r}")
    theta_i = X[:, 0] / R
    shift_i = np.zeros_like(theta_i)
    if theta_period is not None:
        if wavelength is None:
            raise InputError("a periodic frame needs its wavelength as well as theta_period")
        turns_i = np.floor(theta_i / theta_period)
        theta_i = theta_i - turns_i * theta_period
        shift_i = turns_i * wavelength
    l_i3, r2_i3, r3_i3 = frame(theta_i)
    u_i3 = l_i3 + r2_i3 * X[:, 1:2] + r3_i3 * X[:, 2:3]
    u_i3[:, 0] += shift_i
    return u_i3
