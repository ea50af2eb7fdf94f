"""The ESC-VS law (one scalar estimate ``uhat``, one dither), ROS-free.

Continuous law (paper, eqs. control, law_hat, adaptive_control_estimate_hpf)::

    u(t)    = C * uhat(t) + A * omega * cos(omega * t)
    uhat'   = k * (J - e*h) * omega * cos(omega * t)
    h'      = -e*h + J                      (high-pass filter; e = 0 disables it: uhat' = k*J*omega*cos)

``t`` is the time since the law was started (first step or :meth:`EscVsLaw.reset`), so the
dither phase does not depend on the clock's epoch.

Discretisation
--------------
The law sees J only as samples J_k at the step times t_k. Between two steps it takes J
linearly interpolated between J_{k-1} and J_k (first-order hold) and integrates ``h`` and
``uhat`` over [t_{k-1}, t_k] *exactly* for that J, in closed form (see
:func:`advance_law`). Consequences:

* the dither phase is exact for any step length, so missed timer ticks or a jittery rate cost
  nothing but the interpolation of J;
* the only error against the continuous law driven by a continuous J(t) is the linear
  interpolation of J: local error O(dt^2 * max|J''|), i.e. O(dt^2) globally for smooth J
  (tested against a fine-step solution in ``test/test_law.py``);
* the integration uses the measured step ``t_k - t_{k-1}``, never a nominal period.

Output and the actuator's hold
------------------------------
The plant holds each command until the next one (zero-order hold), as a real actuator does.
A held point sample ``u(t_k)`` lags the continuous law by half a hold period; in ESC-VS that
lag is not harmless: the large uhat oscillation (amplitude ~ k J) fed through C comes back in
J with a phase error omega*T/2 and demodulates into a spurious drift of uhat of order
``k^2 J (grad J . C) T / 4``, independent of omega and at 1 kHz larger than the gradient term
itself for the paper's quadcopter. With ``hold_s = T > 0`` (default: one nominal period,
``hold_compensation`` parameter) the output is instead the continuous law's average over the
coming hold interval [t_k, t_k + T]: the dither term is averaged exactly,
``A (sin(omega (t+T)) - sin(omega t)) / T``, and uhat is taken at the interval midpoint
(integrated exactly with J held at J_k), so the held command matches the continuous law to
O(T^2). Only this prediction horizon uses the nominal period; the integration always uses
the measured step. ``hold_s = 0`` outputs the point value u(t_k).

All numeric kernels are numba-compiled functions that the offline simulator calls inside its
own compiled loop and that the ROS controller calls through :class:`EscVsLaw`: one
implementation, used offline and online.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .errors import ConfigError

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
STATE_SIZE = 11

#: Smallest nonzero high-pass filter gain [1/s] (time constant 1000 s).
E_MIN = 1e-3

# Flags returned by a step.
FLAG_NONFINITE_J = 1
FLAG_UHAT_CLAMPED = 2
FLAG_SATURATED = 4
FLAG_TIME_BACKWARDS = 8
FLAG_NOT_STARTED = 16


@njit(cache=True, nogil=True)
def dither_integrals(phi0: float, omega: float, e: float, dt: float) -> tuple[float, float]:
    """Closed-form integrals of the dither over one step.

    Returns ``(I_e, I_r)`` with, for tau in [0, dt]::

        I_e = int exp(-e tau) cos(phi0 + omega tau) dtau
        I_r = int r(tau) cos(phi0 + omega tau) dtau,  r(tau) = (1 - exp(-e tau)) / e  (= tau for e = 0)
    """
    phi1 = phi0 + omega * dt
    s0 = math.sin(phi0)
    s1 = math.sin(phi1)
    ic = (s1 - s0) / omega
    if e == 0.0:
        i_tau = dt * s1 / omega + (math.cos(phi1) - math.cos(phi0)) / (omega * omega)
        return ic, i_tau
    # Re[ exp(i phi0) (exp((-e + i omega) dt) - 1) / (-e + i omega) ]
    decay = math.exp(-e * dt)
    num_re = decay * math.cos(phi1) - math.cos(phi0)
    num_im = decay * math.sin(phi1) - math.sin(phi0)
    den = e * e + omega * omega
    # (num_re + i num_im) / (-e + i omega) = (num_re + i num_im)(-e - i omega) / den
    ie = (-e * num_re + omega * num_im) / den
    return ie, (ic - ie) / e


@njit(cache=True, nogil=True)
def advance_law(uhat: float, h: float, j0: float, j1: float, t0_rel: float, dt: float,
                k: float, omega: float, e: float) -> tuple[float, float]:
    """Integrate (uhat, h) exactly over one step of length ``dt`` for J linear from j0 to j1.

    With J(tau) = j0 + s tau, the filter output g = J - e h obeys g' = s - e g, so
    ``g(tau) = (j0 - e h0) exp(-e tau) + s r(tau)`` and
    ``uhat1 = uhat0 + k omega [ (j0 - e h0) I_e + s I_r ]``.

    Args:
        uhat, h: state at the start of the step.
        j0, j1: J samples at the start and the end of the step.
        t0_rel: time of the start of the step since the law's start [s].
        dt: step length [s], > 0.
        k, omega, e: learning gain, dither frequency [rad/s], filter gain [1/s] (0: no filter).
    """
    s = (j1 - j0) / dt
    ie, ir = dither_integrals(omega * t0_rel, omega, e, dt)
    uhat1 = uhat + k * omega * ((j0 - e * h) * ie + s * ir)
    if e == 0.0:
        return uhat1, h
    em = -math.expm1(-e * dt)          # 1 - exp(-e dt)
    h1 = h * (1.0 - em) + j0 * em / e + s * (dt - em / e) / e
    return uhat1, h1


@njit(cache=True, nogil=True)
def law_step(state: np.ndarray, t: float, j: float, k: float, omega: float, e: float,
             uhat_limit: float, c: np.ndarray, a: np.ndarray, scale: np.ndarray,
             cmd_limit: np.ndarray, hold: float, u_out: np.ndarray, cmd_out: np.ndarray) -> int:
    """One controller step at time ``t`` [s] with the latest measurement ``j``.

    Updates ``state`` in place and writes the generalized input ``u`` (C uhat + A omega cos,
    averaged over the coming hold interval of ``hold`` seconds when ``hold > 0``) into
    ``u_out`` and the physical command ``clip(scale * u, +-cmd_limit)`` into ``cmd_out``.

    * A non-finite ``j`` is never used: the previous good sample is held (flag, counter).
      Before the first good sample the output is zero (FLAG_NOT_STARTED).
    * ``t`` equal to the previous step time: the sample replaces the previous one, no integration.
    * ``t`` before the previous step time: ignored (flag, counter); output at the previous time.
    * ``|uhat|`` is clamped to ``uhat_limit`` (integrator clamping anti-windup).

    Returns:
        Bit flags (FLAG_*).
    """
    flags = 0
    n = c.shape[0]
    if not math.isfinite(j):
        flags |= FLAG_NONFINITE_J
        state[S_N_NONFINITE] += 1.0
        if state[S_INIT] == 0.0:
            for i in range(n):
                u_out[i] = 0.0
                cmd_out[i] = 0.0
            return flags | FLAG_NOT_STARTED
        j = state[S_JPREV]
    if state[S_INIT] == 0.0:
        state[S_INIT] = 1.0
        state[S_T0] = t
        state[S_TPREV] = t
        state[S_JPREV] = j
    else:
        dt = t - state[S_TPREV]
        if dt > 0.0:
            uhat1, h1 = advance_law(state[S_UHAT], state[S_H], state[S_JPREV], j,
                                    state[S_TPREV] - state[S_T0], dt, k, omega, e)
            state[S_UHAT] = uhat1
            state[S_H] = h1
            state[S_TPREV] = t
            state[S_JPREV] = j
        elif dt == 0.0:
            state[S_JPREV] = j
        else:
            flags |= FLAG_TIME_BACKWARDS
            state[S_N_BACKWARD] += 1.0
            t = state[S_TPREV]
    uh = state[S_UHAT]
    if uh > uhat_limit:
        state[S_UHAT] = uhat_limit
        flags |= FLAG_UHAT_CLAMPED
    elif uh < -uhat_limit:
        state[S_UHAT] = -uhat_limit
        flags |= FLAG_UHAT_CLAMPED
    if flags & FLAG_UHAT_CLAMPED:
        state[S_N_CLAMP] += 1.0
    uh = state[S_UHAT]
    t_rel = t - state[S_T0]
    phase = omega * t_rel
    state[S_PHASE] = phase % (2.0 * math.pi)
    if hold > 0.0:
        # average of the continuous law over [t, t + hold] (J held at its latest sample)
        uh, _h = advance_law(uh, state[S_H], state[S_JPREV], state[S_JPREV], t_rel, 0.5 * hold,
                             k, omega, e)
        if uh > uhat_limit:
            uh = uhat_limit
        elif uh < -uhat_limit:
            uh = -uhat_limit
        dither = (math.sin(phase + omega * hold) - math.sin(phase)) / hold
    else:
        dither = omega * math.cos(phase)
    sat = False
    for i in range(n):
        ui = c[i] * uh + a[i] * dither
        u_out[i] = ui
        ci = scale[i] * ui
        lim = cmd_limit[i]
        if ci > lim:
            ci = lim
            sat = True
        elif ci < -lim:
            ci = -lim
            sat = True
        cmd_out[i] = ci
    if sat:
        flags |= FLAG_SATURATED
        state[S_N_SAT] += 1.0
    return flags


def _vector(name: str, value, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size == 0:
        raise ConfigError(f"{name} must not be empty", parameter=name)
    if n is not None and arr.size != n:
        raise ConfigError(f"{name} has length {arr.size}, expected {n} (one entry per axis)",
                          parameter=name)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} = {arr.tolist()} contains NaN or inf", parameter=name)
    return arr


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
    n: int = field(init=False)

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
        for name, v in (("C", c), ("A", a), ("scale", scale), ("command_limit", lim)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)
        object.__setattr__(self, "k", float(self.k))
        object.__setattr__(self, "omega", float(self.omega))
        object.__setattr__(self, "e", e)
        object.__setattr__(self, "h0", float(self.h0))
        object.__setattr__(self, "uhat0", float(self.uhat0))
        object.__setattr__(self, "uhat_limit", ul)
        object.__setattr__(self, "n", n)

    @property
    def dither_period_s(self) -> float:
        """Dither period 2 pi / omega [s]."""
        return 2.0 * math.pi / self.omega


class EscVsLaw:
    """Stateful ESC-VS law; the caller owns the loop and the clock.

    Example::

        law = EscVsLaw(EscVsParams(C=[20.5, 31.6, 14.2], A=[6.7e-4, 1e-3, 6.5e-4], k=3.95, omega=25.0, e=4.0))
        u = law.step(t_s, J)          # generalized input, one entry per axis
        tau = law.command             # B * u, saturated
    """

    def __init__(self, params: EscVsParams) -> None:
        self._params = params
        self._state = np.zeros(STATE_SIZE)
        self._u = np.zeros(params.n)
        self._cmd = np.zeros(params.n)
        self.last_flags = 0
        self.reset()

    @property
    def params(self) -> EscVsParams:
        """Current parameters."""
        return self._params

    def set_params(self, params: EscVsParams) -> None:
        """Swap parameters between steps (same number of axes); the state is kept."""
        if params.n != self._params.n:
            raise ConfigError(f"cannot change the number of axes at run time ({self._params.n} -> {params.n})",
                              parameter="C")
        self._params = params
        lim = params.uhat_limit
        self._state[S_UHAT] = min(max(self._state[S_UHAT], -lim), lim)

    def reset(self) -> None:
        """Return uhat, h and the dither phase to their initial values (next step restarts time)."""
        self._state[:] = 0.0
        self._state[S_UHAT] = self._params.uhat0
        self._state[S_H] = self._params.h0
        self._u[:] = 0.0
        self._cmd[:] = 0.0
        self.last_flags = 0

    def resume(self, t_s: float, J: float) -> None:
        """Restart the J hold at ``t_s`` after an input gap, without integrating over the gap.

        Called by the controller when J comes back after a timeout (or when it is re-enabled):
        the next :meth:`step` integrates from ``t_s`` on, not from the last step before the
        gap with J interpolated linearly across it (that would feed seconds of invented J
        into uhat). Kept: ``uhat`` (the learned estimate), the dither phase reference
        (``omega * (t - t0)`` stays a function of the clock) and the counters. With the
        high-pass filter on (``e > 0``), ``h`` is re-seeded to ``J / e``, its steady state for
        a constant J, so the jump of J across the gap does not enter the filtered J
        (``J - e h = 0`` at ``t_s``) and does not kick uhat. ``t_s`` may be before the last
        step (a stale episode after the clock went back). A non-finite ``J`` keeps the
        previous sample; before the first step there is nothing to restart (the next step
        starts the law).

        This is a new entry point; :func:`law_step` and its numerics are unchanged.
        """
        s = self._state
        if s[S_INIT] == 0.0:
            return
        s[S_TPREV] = float(t_s)
        j = float(J)
        if math.isfinite(j):
            s[S_JPREV] = j
            if self._params.e > 0.0:
                s[S_H] = j / self._params.e

    def step(self, t_s: float, J: float) -> np.ndarray:
        """Advance to time ``t_s`` [s] with the latest measurement ``J``; return u (a copy)."""
        p = self._params
        self.last_flags = int(law_step(self._state, float(t_s), float(J), p.k, p.omega, p.e,
                                       p.uhat_limit, p.C, p.A, p.scale, p.command_limit,
                                       p.hold_s, self._u, self._cmd))
        return self._u.copy()

    @property
    def u(self) -> np.ndarray:
        """Generalized input of the last step."""
        return self._u.copy()

    @property
    def command(self) -> np.ndarray:
        """Physical command of the last step: clip(B * u, +-command_limit)."""
        return self._cmd.copy()

    @property
    def uhat(self) -> float:
        """Control estimate."""
        return float(self._state[S_UHAT])

    @property
    def h(self) -> float:
        """High-pass filter state."""
        return float(self._state[S_H])

    @property
    def j_used(self) -> float:
        """The J sample used in the last step (after NaN hold)."""
        return float(self._state[S_JPREV])

    @property
    def j_filtered(self) -> float:
        """J after the high-pass filter, ``J - e h`` (equals J when the filter is off)."""
        return float(self._state[S_JPREV] - self._params.e * self._state[S_H])

    @property
    def phase_rad(self) -> float:
        """Dither phase of the last output, wrapped to [0, 2 pi)."""
        return float(self._state[S_PHASE])

    @property
    def started(self) -> bool:
        """True once a finite J sample has been taken."""
        return bool(self._state[S_INIT])

    @property
    def t_prev_s(self) -> float:
        """Time of the last step that was integrated [s] (0 before the first step)."""
        return float(self._state[S_TPREV])

    @property
    def counters(self) -> dict[str, int]:
        """Event counters since the last reset."""
        s = self._state
        return {"nonfinite_j": int(s[S_N_NONFINITE]), "uhat_clamped": int(s[S_N_CLAMP]),
                "saturated": int(s[S_N_SAT]), "time_backwards": int(s[S_N_BACKWARD])}

    @property
    def raw_state(self) -> np.ndarray:
        """The kernel state vector (read-only view), for the offline simulator and tests."""
        v = self._state.view()
        v.setflags(write=False)
        return v
