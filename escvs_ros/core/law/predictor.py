# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The delay predictor's window integral (``delay_comp_s``, :class:`escvs_ros.core.law.EscVsParams`)."""

from __future__ import annotations

import math

from numba import njit

from escvs_ros.core.law.robust import _foh_weight


@njit(cache=True, nogil=True)
def advance_predictor(w: float, ue0: float, ue1: float, d_hat: float, dt: float) -> float:
    """Exact step of the predictor's window integral ``w' = (2 / D_hat) (D_hat ue - w)``.

    ``w`` approximates ``int_{t - D_hat}^{t} ue(tau) dtau`` (ue = uhat + kp z_n, the estimate the
    law feeds through C) by the first-order Pade form ``D_hat / (1 + s D_hat / 2)`` of
    ``(1 - exp(-s D_hat)) / s``; ue is taken linear from ``ue0`` to ``ue1`` over the step (the
    same first-order hold as the low-pass chain, :func:`advance_lpf_chain`).
    """
    x = 2.0 * dt / d_hat
    decay = math.exp(-x)
    return decay * w + (1.0 - decay) * d_hat * ue0 + d_hat * (ue1 - ue0) * _foh_weight(x)
