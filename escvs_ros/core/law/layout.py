# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Layout of the law's state and options vectors, its flags and its bounds.

The compiled kernels read these as compile-time constants, so every kernel's cache key depends
on this file (:data:`escvs_ros.core.law.KERNEL_MODULES`).
"""

from __future__ import annotations

# Layout of the law's state vector (float64 array).
S_INIT = 0      # 1.0 once the first sample has been taken
S_T0 = 1        # start time of the law [s] (dither phase reference)
S_TPREV = 2     # time of the previous step [s]
S_JPREV = 3     # previous J sample used (finite)
S_UHAT = 4      # control estimate uhat
S_H = 5         # high-pass filter state h
S_N_NONFINITE = 6   # count of non-finite J samples rejected
S_N_CLAMP = 7       # count of steps with uhat clamped (anti-windup)
S_N_SAT = 8         # count of steps with a saturated command
S_N_BACKWARD = 9    # count of steps with time going backwards (ignored)
S_PHASE = 10        # dither phase of the last output [rad], wrapped to [0, 2 pi)
#: Maximum number of stages of the proportional path's low-pass filter.
MAX_LPF_STAGES = 4
S_Z = 11            # low-pass filter stages z_1..z_n of the proportional path (MAX_LPF_STAGES slots)
S_ZTMP = S_Z + MAX_LPF_STAGES   # scratch for the hold-compensated output (MAX_LPF_STAGES slots)
S_W = S_ZTMP + MAX_LPF_STAGES   # delay predictor: w ~ integral of (uhat + kp z_n) over the last delay_comp_s
S_JBAR = S_W + 1    # gain schedule: slow first-order mean of J (seeded with the first J sample)
S_PSI = S_JBAR + 1  # bounded update: its phase psi [rad] ((J - e h) / J_s, rate-limited with O_BRATE > 0)
STATE_SIZE = S_PSI + 1

# Layout of the options vector (EscVsParams.options); all zero = the paper's law.
O_KP = 0            # proportional gain kp [s] (0: no proportional path)
O_NSTAGES = 1       # number of low-pass stages n (1..MAX_LPF_STAGES)
O_WL = 2            # low-pass cutoff wl [rad/s]
O_LEAK = 3          # leak (forgetting) of uhat [1/s]
O_PHASE = 4         # demodulation phase [rad]
O_ACTIVE = 5        # 1.0 if any option (incl. a nonzero bias) is on, else 0.0
O_DCOMP = 6         # delay compensation: estimate of the measurement delay D_hat [s] (0: off)
O_DHESS = 7         # delay compensation: Hessian estimate H_hat of the predictor [1/s^2]
O_GREF = 8          # gain schedule: reference J_ref [unit of J] (0: off); k_eff = k (1 + |X|/J_ref)^-p
O_GPOW = 9          # gain schedule: exponent p (> 0)
O_GTAU = 10         # gain schedule: time constant of the mean X = Jbar [s] (0: X = the J sample itself)
O_BREF = 11         # bounded (Scheinker-type) update: J_s [unit of J] (0: off)
O_BRATE = 12        # bounded update: largest |psi'| as a fraction rho of the dither frequency (0: no limit)
N_OPTIONS = 13

#: Largest phase-rate limit of the bounded update (``bounded_rate``, a fraction of the dither frequency):
#: below 1, so the dither's phase omega t - psi always advances (at a rate of at least (1 - rho) omega).
MAX_BOUNDED_RATE = 0.95

#: Largest delay estimate of the delay predictor [s].
MAX_DELAY_COMP_S = 10.0

#: Largest exponent of the gain schedule (p = 1: normalised, p = 1/2: unit-gradient for a quadratic J).
MAX_GAIN_POWER = 2.0

#: Smallest nonzero high-pass filter gain [1/s] (time constant 1000 s).
E_MIN = 1e-3

# Flags returned by a step.
FLAG_NONFINITE_J = 1
FLAG_UHAT_CLAMPED = 2
FLAG_SATURATED = 4
FLAG_TIME_BACKWARDS = 8
FLAG_NOT_STARTED = 16

#: Relative margin of the channel frequencies' resonance checks (``channel_ratios`` of
#: :class:`~escvs_ros.core.law.EscVsParams`). It catches (near-)exact resonances only: a
#: near-resonance leaves a beat at the frequency difference, which averages out only if it is well
#: above the loop's bandwidth (a property of the plant, not checked here).
CHANNEL_RESONANCE_MARGIN = 0.01
