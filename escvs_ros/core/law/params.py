# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The law's parameters, validated (:class:`EscVsParams`), and the options packed for the kernels."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from escvs_ros.core.law.layout import (
    CHANNEL_RESONANCE_MARGIN,
    E_MIN,
    MAX_BOUNDED_RATE,
    MAX_DELAY_COMP_S,
    MAX_GAIN_POWER,
    MAX_LPF_STAGES,
    N_OPTIONS,
    O_ACTIVE,
    O_BRATE,
    O_BREF,
    O_DCOMP,
    O_DHESS,
    O_GPOW,
    O_GREF,
    O_GTAU,
    O_KP,
    O_LEAK,
    O_NSTAGES,
    O_PHASE,
    O_WL,
)
from escvs_ros.errors import ConfigError


def _vector(name: str, value: Any, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size == 0:
        raise ConfigError(f"{name} must not be empty", parameter=name)
    if n is not None and arr.size != n:
        raise ConfigError(f"{name} has length {arr.size}, expected {n} (one entry per axis)",
                          parameter=name)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} = {arr.tolist()} contains NaN or inf", parameter=name)
    return arr


def _channels(channels: Any, ratios: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(channel of each entry (int64), dither ratio of each channel)``."""
    raw = [] if channels is None else list(np.asarray(channels).reshape(-1).tolist())
    if not raw:
        chan = np.zeros(n, dtype=np.int64)
    else:
        if len(raw) != n:
            raise ConfigError(f"channels has length {len(raw)}, expected {n} (one channel per axis of C/A) "
                              "or empty", parameter="channels")
        if any(isinstance(g, bool) or not float(g).is_integer() or g < 0 for g in raw):
            raise ConfigError(f"channels = {raw}: entries must be integers >= 0", parameter="channels")
        chan = np.asarray([int(g) for g in raw], dtype=np.int64)
        used = set(chan.tolist())
        if used != set(range(len(used))):
            raise ConfigError(f"channels = {raw}: the channels must be numbered 0..m-1 with each used "
                              f"(missing: {sorted(set(range(max(used) + 1)) - used)})", parameter="channels")
    m = int(chan.max()) + 1
    rr = [] if ratios is None else list(np.asarray(ratios, dtype=np.float64).reshape(-1).tolist())
    if not rr:
        if m > 1:
            raise ConfigError(f"channel_ratios is empty but channels = {chan.tolist()} has {m} channels: "
                              f"give one dither ratio per channel (omega_g = omega * ratio_g)",
                              parameter="channel_ratios")
        rr = [1.0]
    if len(rr) != m:
        raise ConfigError(f"channel_ratios has length {len(rr)}, expected {m} (one per channel of "
                          f"channels = {chan.tolist()})", parameter="channel_ratios")
    r = np.asarray(rr, dtype=np.float64)
    if not np.all(np.isfinite(r)) or np.any(r <= 0.0):
        raise ConfigError(f"channel_ratios = {rr}: entries must be finite and > 0", parameter="channel_ratios")
    tol = CHANNEL_RESONANCE_MARGIN
    for a in range(m):
        for b in range(m):
            if a == b:
                continue
            if abs(r[a] - r[b]) <= tol * max(r[a], r[b]):
                raise ConfigError(f"channel_ratios = {rr}: channels {b} and {a} share a dither frequency "
                                  f"(ratios within {tol:.0%}); each channel needs its own",
                                  parameter="channel_ratios")
            if abs(r[a] - 2.0 * r[b]) <= tol * r[a]:
                raise ConfigError(f"channel_ratios = {rr}: ratio {r[a]:g} (channel {a}) is twice ratio "
                                  f"{r[b]:g} (channel {b}) within {tol:.0%}: J's second harmonic of channel "
                                  f"{b} would demodulate into channel {a}", parameter="channel_ratios")
            for c in range(b + 1, m):
                if c == a:
                    continue
                if abs(r[a] - r[b] - r[c]) <= tol * r[a]:
                    raise ConfigError(f"channel_ratios = {rr}: ratio {r[a]:g} (channel {a}) is the sum of "
                                      f"channels {b} and {c} within {tol:.0%}: their product in J would "
                                      f"demodulate into channel {a}", parameter="channel_ratios")
                if abs(2.0 * r[a] - r[b] - r[c]) <= tol * 2.0 * r[a]:
                    raise ConfigError(f"channel_ratios = {rr}: twice ratio {r[a]:g} (channel {a}) is the sum "
                                      f"of channels {b} and {c} within {tol:.0%}: a third-order product in J "
                                      f"would demodulate into channel {a}", parameter="channel_ratios")
    return chan, r


@dataclass(frozen=True)
class EscVsParams:
    """Parameters of the ESC-VS law.

    Attributes:
        C: Gain of uhat per axis (generalized acceleration per unit uhat), length n.
        A: Dither amplitude per axis; the dither acceleration is ``A * omega * cos(omega t)``.
        k: Learning gain (> 0).
        omega: Dither frequency [rad/s] (> 0).
        e: High-pass filter gain [1/s] (>= 0; 0 disables the filter, as in the paper's
            unfiltered law ``uhat' = k J omega cos``).
        h0: Initial filter state.
        uhat0: Initial control estimate.
        scale: Per-axis input scale B (physical command = B * u), default ones.
        uhat_limit: Bound on |uhat| (anti-windup), default inf.
        command_limit: Per-axis bound on |B * u|, default inf.
        hold_s: Hold compensation horizon [s]: the output is the law averaged over the coming
            hold interval of this length (normally one nominal period); 0 outputs u(t_k).

    Robust options (all off by default; off, the law is the paper's, bit for bit)::

        u      = C (uhat + kp z_n) + A omega cos(omega t) + bias
        uhat'  = k (J - e h) omega cos(omega t + demod_phase) - leak uhat
        z_1'   = wl (k (J - e h) omega cos(omega t + demod_phase) - z_1),   z_i' = wl (z_{i-1} - z_i)

    ``z_n`` is an n-stage low-pass of the demodulated signal, i.e. of uhat's rate: the
    proportional path adds ``kp * uhat'`` (kp in seconds), the ``s`` term the paper's
    averaged loop lacks (see :mod:`escvs_ros.offline.averaging`).

    Delay predictor (Oliveira-Krstic-type, for a known measurement delay D; docs/concepts/options.md "Delay
    predictor")::

        G      = k (J - e h) omega cos(omega (t - D_hat) + demod_phase)     (carrier delayed by D_hat)
        G_pred = G + H_hat w,    w ~ int_{t - D_hat}^{t} (uhat + kp z_n) dtau
        uhat'  = G_pred - leak uhat,   z_1' = wl (G_pred - z_1)

    In a damped plant the configuration moves at a rate proportional to ``uhat + kp z_n``
    (quasi-static), so ``H_hat w`` predicts how much the gradient estimate changes over the
    delay; ``H_hat`` (< 0 for a minimum) is ``-(k/2) A' hess(J) (-df/dqd)^-1 C``
    (:func:`escvs_ros.offline.averaging.predictor_hessian`).

    Attributes:
        kp: Proportional gain [s] (>= 0; 0 disables the path).
        lpf_stages: Stages n of the proportional path's low-pass (1..MAX_LPF_STAGES).
        lpf_cutoff: Cutoff wl of each stage [rad/s] (> 0).
        leak: Forgetting rate of uhat [1/s] (>= 0).
        demod_phase: Phase of the demodulation carrier relative to the dither [rad], in [-pi, pi].
        bias: Constant generalized input per axis (added to u), length n; default zeros.
        delay_comp_s: Delay predictor: estimate D_hat of the measurement delay [s]
            (0 <= D_hat <= MAX_DELAY_COMP_S; 0 disables the predictor).
        delay_comp_hessian: Delay predictor: Hessian estimate H_hat [1/s^2] (finite; used
            when delay_comp_s > 0; 0 leaves only the delayed carrier).
        options: The options packed for the kernel (layout ``O_*``), read-only.

    Gain schedule and normalised update (issue 17; off: ``gain_ref = 0``)::

        uhat'  = k g(X) (J - e h) omega cos(omega t + demod_phase) - leak uhat    (z_1 alike)
        g(X)   = (1 + |X| / gain_ref)^-gain_power
        X      = Jbar,  Jbar' = (J - Jbar) / gain_tau_s      (gain_tau_s > 0: normalised update)
        X      = J                                            (gain_tau_s = 0: schedule on J itself)

    With p = 1 and the mean this is the normalised update ``k' (J - e h) / (Jbar + eps)`` with
    ``k' = k gain_ref``, ``eps = gain_ref``, written so that k keeps its meaning near the optimum
    (g = 1 for J << gain_ref) and only the far field is scaled. g is held over each step at its
    value at the step's middle (Jbar or J, J linear over the step), so the step stays the exact
    closed form with a gain k g and the error stays O(dt^2); Jbar is integrated exactly for J
    linear over the step. Averaged, the gradient term
    is ``-(k/2) g(X) grad J . A`` (with X = J and e = 0: ``-(k/2) (g + J g') grad J . A``,
    :mod:`escvs_ros.offline.averaging`).

    Bounded update (Scheinker's bounded ES carried to the vibrational law; off:
    ``bounded_ref = 0``), with ``psi = (J - e h) / bounded_ref``::

        u      = C (uhat + kp z_n) + A omega cos(omega t - psi) + bias
        uhat'  = -k J_s omega sin(omega t + demod_phase - psi) - leak uhat,     J_s = bounded_ref

    The dither and the demodulation are both modulated by J in phase, the dither keeps its
    amplitude, and ``|uhat' + leak uhat| <= k J_s omega`` whatever J is. Averaged (second-order
    vibrational averaging, two quadrature inputs cos and sin with coefficient fields
    ``(A cos psi, k J_s sin psi)`` and ``(A sin psi, -k J_s cos psi)``), the brackets add up to
    ``k (cos^2 + sin^2) grad J . A``: at second order the averaged system is the paper's,
    ``uhat' = -(k/2) grad J . A``, at every J. For J << J_s the update is the paper's
    ``k J omega cos(omega t)`` plus a pure oscillation ``-k J_s omega sin(omega t)`` (a ripple of
    uhat of amplitude k J_s instead of the paper's k J). That ripple is in phase with the dither
    (the paper's is in quadrature), so at the next order it acts as an extra dither
    ``k J_s C / omega``: averaged, ``uhat' = -(k/2) grad J . (cos(phi) A + k J_s C / omega)``
    with phi the demodulation phase (:func:`escvs_ros.offline.averaging.averaged_gains`); J_s
    must keep ``k J_s |C| << omega |A|`` unless the loop is damped for the larger gain (kp,
    leak), and with phi = pi the extra term opposes the descent.

    The averaging also needs psi slow against the dither, ``|psi'| = |d(J - e h)/dt| / J_s <<
    omega``. Far from the optimum J changes fast and J_s is small: where ``|psi'|`` reaches omega
    the dither's phase ``omega t - psi`` stands still and ``A omega cos(.)`` is a push held for as
    long (measured on the quadcopter's region: ``|psi'|`` of 190 rad/s at the start against omega
    = 47 rad/s, body rates of 2.5 rad/s within 50 ms, then a tumble); a J that steps after a gap
    jumps psi alike. ``bounded_rate`` rho > 0 limits the phase's rate,
    ``psi' = clip((J - e h) / J_s - psi, +-rho omega dt) / dt`` per step
    (:func:`escvs_ros.core.law.robust.bounded_phase`), so the dither always advances at
    ``(1 - rho) omega .. (1 + rho) omega``; where the limit acts psi lags J and the step carries
    no gradient, where it does not the update is the one above (the averaged system is
    unchanged).

    Attributes:
        gain_ref: Gain schedule's reference J_ref [unit of J] (>= 0; 0 disables the schedule).
        gain_power: Exponent p of the schedule (0 < p <= MAX_GAIN_POWER).
        gain_tau_s: Time constant of the mean Jbar [s] (>= 0; 0 schedules on the J sample).
        bounded_ref: J_s of the bounded update [unit of J] (>= 0; 0 disables it).
        bounded_rate: Phase-rate limit rho of the bounded update, a fraction of each channel's dither
            frequency (0 <= rho <= MAX_BOUNDED_RATE; 0: no limit; > 0 needs ``bounded_ref > 0``).

    Channels (one estimate and one dither frequency per group of entries,
    :func:`law_step_channels`)::

        u_i     = C_i (uhat_g + kp z_g) + A_i omega_g cos(omega_g t) + bias_i,   g = channels[i]
        uhat_g' = k (J - e h) omega_g cos(omega_g t + demod_phase) - leak uhat_g,   omega_g = omega r_g

    Every option applies to each channel. Averaged, channel g follows the gradient along its own
    entries, ``uhat_g' = -(k/2) grad J . A_g``, so the equilibria are the isolated stationary
    points of J instead of the (n_free - 1)-dimensional set ``grad J . A = 0`` of the single
    estimate. The averaging needs the frequencies free of the low-order resonances of J
    (Ariyur and Krstic's conditions for multi-parameter extremum seeking): ``r_a != r_b``,
    ``r_a != 2 r_b``, ``r_a != r_b + r_c`` and ``2 r_a != r_b + r_c``, each checked with a
    1 % margin (:data:`~escvs_ros.core.law.layout.CHANNEL_RESONANCE_MARGIN`).

    Attributes:
        channels: Channel of each entry, length n, integers 0..m-1 each used; None or empty:
            all 0, the paper's single estimate.
        channel_ratios: Dither frequency of each channel as a multiple of ``omega``, length m
            (> 0); None or empty: [1.0] (one channel only).
        n_channels: Number of channels m.
        omegas: Dither frequency of each channel, ``omega * channel_ratios`` [rad/s].
        channel_C, channel_A, channel_bias: (m, n) arrays, row g = C, A, bias on the entries
            of channel g and 0 elsewhere (the kernel's layout).
        channel_index: ``channels`` as an int64 array.
    """

    C: np.ndarray
    A: np.ndarray
    k: float
    omega: float
    e: float = 0.0
    h0: float = 0.0
    uhat0: float = 0.0
    scale: np.ndarray | None = None
    uhat_limit: float = math.inf
    command_limit: np.ndarray | None = None
    hold_s: float = 0.0
    kp: float = 0.0
    lpf_stages: int = 1
    lpf_cutoff: float = 1.0
    leak: float = 0.0
    demod_phase: float = 0.0
    bias: np.ndarray | None = None
    delay_comp_s: float = 0.0
    delay_comp_hessian: float = 0.0
    channels: Any = None
    channel_ratios: Any = None
    gain_ref: float = 0.0
    gain_power: float = 1.0
    gain_tau_s: float = 0.0
    bounded_ref: float = 0.0
    bounded_rate: float = 0.0
    n: int = field(init=False)
    options: np.ndarray = field(init=False, repr=False)
    n_channels: int = field(init=False)
    omegas: np.ndarray = field(init=False, repr=False)
    channel_C: np.ndarray = field(init=False, repr=False)
    channel_A: np.ndarray = field(init=False, repr=False)
    channel_bias: np.ndarray = field(init=False, repr=False)
    channel_index: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = _vector("C", self.C)
        n = c.size
        a = _vector("A", self.A, n)
        scale = np.ones(n) if self.scale is None else _vector("input_scale", self.scale, n)
        if self.command_limit is None:
            lim = np.full(n, math.inf)
        else:
            lim = np.asarray(self.command_limit, dtype=np.float64).reshape(-1)
            if lim.size != n or np.any(np.isnan(lim)) or np.any(lim <= 0):
                raise ConfigError(f"command_limit = {lim.tolist()}: need {n} values > 0 (inf allowed)",
                                  parameter="command_limit")
        for name in ("k", "omega"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} = {v!r}: must be finite and > 0", parameter=name)
        e = float(self.e)
        if not (math.isfinite(e) and (e == 0.0 or e >= E_MIN)):
            raise ConfigError(f"e = {e!r}: must be 0 (no filter) or finite and >= {E_MIN} 1/s "
                              "(a slower filter is no filter, and the closed form loses precision)",
                              parameter="e")
        for name in ("h0", "uhat0"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ConfigError(f"{name} = {v!r}: must be finite", parameter=name)
        ul = float(self.uhat_limit)
        if not (ul > 0) or math.isnan(ul):
            raise ConfigError(f"uhat_limit = {ul!r}: must be > 0 (inf for no limit)", parameter="uhat_limit")
        hs = float(self.hold_s)
        if not (math.isfinite(hs) and hs >= 0.0):
            raise ConfigError(f"hold_s = {hs!r}: must be finite and >= 0", parameter="hold_s")
        object.__setattr__(self, "hold_s", hs)
        if abs(float(self.uhat0)) > ul:
            raise ConfigError(f"uhat0 = {self.uhat0!r} exceeds uhat_limit = {ul!r}", parameter="uhat0")
        for name, arr in (("C", c), ("A", a), ("scale", scale), ("command_limit", lim)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "k", float(self.k))
        object.__setattr__(self, "omega", float(self.omega))
        object.__setattr__(self, "e", e)
        object.__setattr__(self, "h0", float(self.h0))
        object.__setattr__(self, "uhat0", float(self.uhat0))
        object.__setattr__(self, "uhat_limit", ul)
        object.__setattr__(self, "n", n)
        kp = float(self.kp)
        if not (math.isfinite(kp) and kp >= 0.0):
            raise ConfigError(f"kp = {kp!r}: must be finite and >= 0 (0: no proportional path)", parameter="kp")
        ns = self.lpf_stages
        if isinstance(ns, bool) or int(ns) != ns or not (1 <= int(ns) <= MAX_LPF_STAGES):
            raise ConfigError(f"lpf_stages = {ns!r}: must be an integer in [1, {MAX_LPF_STAGES}]",
                              parameter="lpf_stages")
        wl = float(self.lpf_cutoff)
        if not (math.isfinite(wl) and wl > 0.0):
            raise ConfigError(f"lpf_cutoff = {wl!r}: must be finite and > 0 rad/s", parameter="lpf_cutoff")
        leak = float(self.leak)
        if not (math.isfinite(leak) and leak >= 0.0):
            raise ConfigError(f"leak = {leak!r}: must be finite and >= 0 1/s", parameter="leak")
        ph = float(self.demod_phase)
        if not (math.isfinite(ph) and abs(ph) <= math.pi):
            raise ConfigError(f"demod_phase = {ph!r}: must be in [-pi, pi] rad", parameter="demod_phase")
        bias = np.zeros(n) if self.bias is None or np.asarray(self.bias).size == 0 else _vector("bias", self.bias, n)
        bias.setflags(write=False)
        dc = float(self.delay_comp_s)
        if not (math.isfinite(dc) and 0.0 <= dc <= MAX_DELAY_COMP_S):
            raise ConfigError(f"delay_comp_s = {dc!r}: must be in [0, {MAX_DELAY_COMP_S:g}] s (0: no predictor)",
                              parameter="delay_comp_s")
        dh = float(self.delay_comp_hessian)
        if not math.isfinite(dh):
            raise ConfigError(f"delay_comp_hessian = {dh!r}: must be finite (1/s^2)",
                              parameter="delay_comp_hessian")
        gref = float(self.gain_ref)
        if not (math.isfinite(gref) and gref >= 0.0):
            raise ConfigError(f"gain_ref = {gref!r}: must be finite and >= 0 (unit of J; 0: no gain schedule)",
                              parameter="gain_ref")
        gpow = float(self.gain_power)
        if not (math.isfinite(gpow) and 0.0 < gpow <= MAX_GAIN_POWER):
            raise ConfigError(f"gain_power = {gpow!r}: must be in (0, {MAX_GAIN_POWER:g}]", parameter="gain_power")
        gtau = float(self.gain_tau_s)
        if not (math.isfinite(gtau) and gtau >= 0.0):
            raise ConfigError(f"gain_tau_s = {gtau!r}: must be finite and >= 0 s (0: schedule on the J sample)",
                              parameter="gain_tau_s")
        bref = float(self.bounded_ref)
        if not (math.isfinite(bref) and bref >= 0.0):
            raise ConfigError(f"bounded_ref = {bref!r}: must be finite and >= 0 (unit of J; 0: the paper's "
                              "unbounded update)", parameter="bounded_ref")
        brate = float(self.bounded_rate)
        if not (math.isfinite(brate) and 0.0 <= brate <= MAX_BOUNDED_RATE):
            raise ConfigError(f"bounded_rate = {brate!r}: must be in [0, {MAX_BOUNDED_RATE:g}] (a fraction of "
                              "the dither frequency; 0: no phase-rate limit)", parameter="bounded_rate")
        if brate > 0.0 and bref == 0.0:
            raise ConfigError(f"bounded_rate = {brate!r}: limits the bounded update's phase, which is off "
                              "(bounded_ref = 0); set bounded_ref > 0 or bounded_rate = 0", parameter="bounded_rate")
        active = (kp != 0.0 or leak != 0.0 or ph != 0.0 or bool(np.any(bias != 0.0)) or dc > 0.0
                  or gref > 0.0 or bref > 0.0)
        opts = np.zeros(N_OPTIONS)
        if active:
            opts[O_KP] = kp
            opts[O_NSTAGES] = float(int(ns))
            opts[O_WL] = wl
            opts[O_LEAK] = leak
            opts[O_PHASE] = ph
            opts[O_ACTIVE] = 1.0
            if dc > 0.0:
                opts[O_DCOMP] = dc
                opts[O_DHESS] = dh
            if gref > 0.0:
                opts[O_GREF] = gref
                opts[O_GPOW] = gpow
                opts[O_GTAU] = gtau
            opts[O_BREF] = bref
            opts[O_BRATE] = brate
        opts.setflags(write=False)
        for name, val in (("kp", kp), ("lpf_stages", int(ns)), ("lpf_cutoff", wl), ("leak", leak),
                          ("demod_phase", ph), ("bias", bias), ("delay_comp_s", dc),
                          ("delay_comp_hessian", dh), ("gain_ref", gref), ("gain_power", gpow),
                          ("gain_tau_s", gtau), ("bounded_ref", bref), ("bounded_rate", brate),
                          ("options", opts)):
            object.__setattr__(self, name, val)
        chan, ratios = _channels(self.channels, self.channel_ratios, n)
        m = ratios.size
        omegas = float(self.omega) * ratios
        cc = np.zeros((m, n))
        ca = np.zeros((m, n))
        cb = np.zeros((m, n))
        for i in range(n):
            cc[chan[i], i] = c[i]
            ca[chan[i], i] = a[i]
            cb[chan[i], i] = bias[i]
        for arr in (omegas, cc, ca, cb, chan):
            arr.setflags(write=False)
        object.__setattr__(self, "channels", tuple(int(g) for g in chan))
        object.__setattr__(self, "channel_ratios", tuple(float(r) for r in ratios))
        for name, val in (("n_channels", m), ("omegas", omegas), ("channel_C", cc), ("channel_A", ca),
                          ("channel_bias", cb), ("channel_index", chan)):
            object.__setattr__(self, name, val)

    @property
    def omega_max(self) -> float:
        """Highest dither frequency over the channels [rad/s]."""
        return float(np.max(self.omegas))

    @property
    def robust(self) -> bool:
        """True if any robust option is on (else the law is the paper's)."""
        return bool(self.options[O_ACTIVE])

    @property
    def dither_period_s(self) -> float:
        """Dither period 2 pi / omega [s]."""
        return 2.0 * math.pi / self.omega
