# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Configuration of the generic ESC-VS controller (ROS-free).

The parameter schema below is the single source of truth: the ROS node
``escvs_controller`` declares exactly these parameters (with descriptors built from the
specs) and the offline simulator reads the same section of the same params file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from escvs_ros.core.health import HealthThresholds
from escvs_ros.core.law import MAX_BOUNDED_RATE, MAX_DELAY_COMP_S, MAX_GAIN_POWER, MAX_LPF_STAGES, EscVsParams
from escvs_ros.core.safety import RESUME_PHASES, RESUME_POLICIES, TIMEOUT_ACTIONS, GapPolicy
from escvs_ros.errors import ConfigError
from escvs_ros.schemas.params import ParamSpec, Schema, same_length, topic_check
from escvs_ros.schemas.process import PROCESS_SPECS

NODE_NAME = "escvs_controller"
#: Command messages: WrenchStamped, Vector3Stamped, std_msgs/Float64MultiArray (ros2_control).
COMMAND_TYPES = ("wrench", "vector3", "float64_multi_array")

#: Wrench components a controller axis can drive; ``none`` computes the entry but publishes nothing.
AXIS_NAMES = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z", "none")

#: Minimum timer samples per dither period. The plant sees the dither through a zero-order
#: hold: with N samples per period the held sinusoid lags by pi/N rad and its fundamental is
#: attenuated by sinc(1/N); the averaged gradient estimate scales with cos(pi/N). N = 10 keeps
#: that factor above 0.95 (lag 18 deg); below it the averaging argument no longer applies.
MIN_SAMPLES_PER_DITHER_PERIOD = 10


def _positive(v: float) -> str | None:
    return None if v > 0 else "must be > 0"


CONTROLLER_SCHEMA = Schema(
    node=NODE_NAME,
    specs=(
        ParamSpec("C", "double_array", None,
                  "gain of uhat per axis: generalized acceleration per unit uhat "
                  "(1/s^2 or m/s^2 per unit uhat; paper's c_i = c'_i / b_i)", dynamic=True),
        ParamSpec("A", "double_array", None,
                  "dither amplitude per axis; dither acceleration = A * omega * cos(omega t) "
                  "(rad/s or m/s per axis)", dynamic=True),
        ParamSpec("k", "double", None, "learning gain k (> 0)", min=0.0, dynamic=True,
                  check=lambda v: None if v > 0 else "must be > 0"),
        ParamSpec("omega", "double", None, "dither frequency omega [rad/s] (> 0)", min=0.0,
                  check=lambda v: None if v > 0 else "must be > 0"),
        ParamSpec("e", "double", 0.0, "high-pass filter gain e [1/s]; 0 disables the filter, else >= 1e-3",
                  min=0.0, dynamic=True),
        ParamSpec("h0", "double", 0.0, "initial high-pass filter state h(0) (unit of J * s); "
                  "a run-time change applies at the next ~/reset", dynamic=True),
        ParamSpec("uhat0", "double", 0.0, "initial control estimate uhat(0); a run-time change "
                  "applies at the next ~/reset", dynamic=True),
        ParamSpec("axes", "string_array", None,
                  "wrench component driven by each entry of C/A: force.x|y|z, torque.x|y|z, "
                  "or none (computed, not published)", choices=AXIS_NAMES),
        ParamSpec("input_scale", "double_array", [], "per-axis input scale B: command = B * u "
                  "(inertia [kg m^2] or mass [kg]); empty = all ones", allow_empty=True),
        ParamSpec("rate_hz", "double", 1000.0, "controller timer rate [Hz]; in lockstep and offline the "
                  "controller steps once per plant step and this must equal 1/dt; also the hold "
                  "compensation horizon 1/rate_hz; a run-time change re-creates the timer",
                  min=1.0, max=1.0e6, dynamic=True),
        ParamSpec("hold_compensation", "bool", True,
                  "publish the law averaged over the coming hold interval (1/rate_hz) instead "
                  "of its point value: removes the zero-order hold's half-period lag (see escvs_ros.core.law)",
                  dynamic=True),
        ParamSpec("trigger", "string", "timer",
                  "what starts a control step: 'timer' (rate_hz on the node clock) or "
                  "'measurement' (each J message; deterministic lockstep simulation)",
                  choices=("timer", "measurement")),
        ParamSpec("command_type", "string", "wrench",
                  "published message: 'wrench' (geometry_msgs/WrenchStamped), 'vector3' "
                  "(geometry_msgs/Vector3Stamped, torque axes only) or 'float64_multi_array' "
                  "(std_msgs/Float64MultiArray, one entry per joint of 'joints', like a ros2_control "
                  "forward_command_controller's commands; no stamp)", choices=COMMAND_TYPES),
        ParamSpec("joints", "string_array", [],
                  "command_type float64_multi_array: joint name of each published entry (axis not "
                  "'none'), in the order of the array; the forward_command_controller's 'joints' list",
                  allow_empty=True),
        ParamSpec("frame_id", "string", "base_link", "frame_id of the published command"),
        ParamSpec("j_topic", "string", "J", "objective input topic (std_msgs/Float64)",
                  check=topic_check),
        ParamSpec("command_topic", "string", "command", "command output topic", check=topic_check),
        ParamSpec("uhat_limit", "double", math.inf, "bound on |uhat| (anti-windup); inf = none",
                  min=0.0, dynamic=True, check=lambda v: None if v > 0 else "must be > 0"),
        ParamSpec("command_limit", "double_array", [], "per-axis bound on |command| "
                  "(N or N m); empty = none", allow_empty=True, min=0.0, dynamic=True),
        # ---- robust options (escvs_ros/core/law/, EscVsParams); all off by default = the paper's law
        ParamSpec("kp", "double", 0.0,
                  "proportional path gain kp [s]: u = C*(uhat + kp*z) + dither + bias, z an "
                  "lpf_stages-stage low-pass of the demodulated signal (uhat's rate); 0 = off",
                  min=0.0, max=1.0e4, dynamic=True),
        ParamSpec("lpf_stages", "integer", 3,
                  "stages of the proportional path's low-pass filter (1..4); used when kp > 0",
                  min=1, max=MAX_LPF_STAGES),
        ParamSpec("lpf_cutoff", "double", 0.5,
                  "cutoff of each stage of the proportional path's low-pass [rad/s]; used when kp > 0",
                  min=1.0e-4, max=1.0e4, dynamic=True),
        ParamSpec("leak", "double", 0.0,
                  "forgetting rate of uhat [1/s]: uhat' = k*(J - e*h)*omega*cos(...) - leak*uhat; 0 = off",
                  min=0.0, max=1.0e3, dynamic=True),
        ParamSpec("demod_phase", "double", 0.0,
                  "phase of the demodulation carrier cos(omega t + demod_phase) relative to the "
                  "dither [rad]; 0 = the paper's law", min=-math.pi, max=math.pi, dynamic=True),
        ParamSpec("bias", "double_array", [],
                  "constant generalized input per axis added to u (unit of u per axis, e.g. an "
                  "angular acceleration that holds a spin); empty = zeros", allow_empty=True, dynamic=True),
        ParamSpec("delay_comp_s", "double", 0.0,
                  "delay predictor: estimate D_hat of the measurement delay of J [s]; the carrier is "
                  "delayed by D_hat and the gradient estimate predicted over D_hat: "
                  "G_pred = G + delay_comp_hessian * int_{t-D_hat}^{t} (uhat + kp*z); 0 = off",
                  min=0.0, max=MAX_DELAY_COMP_S, dynamic=True),
        ParamSpec("delay_comp_hessian", "double", 0.0,
                  "delay predictor: Hessian estimate H_hat [1/s^2] (negative for a minimum: "
                  "-(k/2) A' hess(J) (-df/dqd)^-1 C, see docs/concepts/options.md 'Delay predictor'); used when "
                  "delay_comp_s > 0", min=-1.0e9, max=1.0e9, dynamic=True),
        ParamSpec("gain_ref", "double", 0.0,
                  "gain schedule on J: k_eff = k*(1 + |X|/gain_ref)^-gain_power with X = J (gain_tau_s = 0) "
                  "or its slow mean Jbar (gain_tau_s > 0: the normalised update k*gain_ref*(J - e*h)/(Jbar "
                  "+ gain_ref) for power 1); unit of J; 0 = off", min=0.0, max=1.0e12, dynamic=True),
        ParamSpec("gain_power", "double", 1.0,
                  "exponent p of the gain schedule (1: normalised; 0.5: unit gradient for a quadratic J); "
                  "used when gain_ref > 0", min=1.0e-3, max=MAX_GAIN_POWER, dynamic=True,
                  check=lambda v: None if v > 0 else "must be > 0"),
        ParamSpec("gain_tau_s", "double", 0.0,
                  "time constant of the slow mean Jbar of J the gain schedule uses [s] (Jbar' = (J - Jbar)/tau, "
                  "seeded with the latest J when switched on); 0 = schedule on the J sample itself; "
                  "used when gain_ref > 0", min=0.0, max=1.0e6, dynamic=True),
        ParamSpec("bounded_ref", "double", 0.0,
                  "bounded (Scheinker-type) update: J_s [unit of J]; u = C*uhat + A*omega*cos(omega t - psi), "
                  "uhat' = -k*J_s*omega*sin(omega t - psi), psi = (J - e*h)/J_s: |uhat'| <= k*J_s*omega at any J, "
                  "averaged the paper's gradient law; 0 = off. Structural (it re-phases the dither): not "
                  "changeable at run time", min=0.0, max=1.0e12),
        ParamSpec("bounded_rate", "double", 0.0,
                  "bounded update: largest rate of its phase psi as a fraction rho of each channel's dither "
                  "frequency, |psi'| <= rho*omega_g, so the dither's phase omega t - psi always advances (a far-field "
                  "transient or a J step after a gap otherwise stands it still: a held push of A*omega); psi lags J "
                  "where the limit acts; 0 = no limit; needs bounded_ref > 0", min=0.0, max=MAX_BOUNDED_RATE,
                  dynamic=True),
        ParamSpec("channels", "integer_array", [],
                  "channel of each entry of C/A (0..m-1, each used): each channel has its own "
                  "estimate uhat_g and dither frequency omega*channel_ratios[g]; entries driven by one "
                  "actuator share a channel; empty = one channel, the paper's single estimate",
                  allow_empty=True),
        ParamSpec("channel_ratios", "double_array", [],
                  "dither frequency of each channel as a multiple of omega (> 0, distinct, no ratio "
                  "twice another or the sum of two others, no two ratios summing to twice a third; "
                  "1 % margin); empty = [1.0] (one channel)",
                  allow_empty=True),
        # ---- safety (escvs_ros/core/safety.py)
        ParamSpec("j_timeout_s", "double", 0.5,
                  "input timeout [s, node clock]: after this long without a good (finite, in-order) "
                  "J the controller publishes its safe output (timeout_action); must be >= 2/rate_hz",
                  min=1.0e-3, max=3600.0, dynamic=True),
        ParamSpec("timeout_action", "string", "zero",
                  "safe output while J is stale: 'zero' (zero command) or 'hold_estimate' "
                  "(B*C*uhat with uhat frozen, no dither, saturated; only for quasi-static uhat)",
                  choices=TIMEOUT_ACTIONS, dynamic=True),
        ParamSpec("max_step_s", "double", 0.1,
                  "longest interval the law integrates in one step [s, node clock]: two outputs "
                  "further apart (late timer, stalled process, sim-time jump) are a gap, across "
                  "which the law resumes (resume_policy) instead of integrating; >= 2/rate_hz",
                  min=1.0e-3, max=3600.0, dynamic=True),
        ParamSpec("resume_policy", "string", "keep",
                  "after a gap (J stale, re-enable, or max_step_s exceeded): 'keep' uhat and the "
                  "filters, 'decay' them by exp(-gap/resume_decay_s), or 'reseed' the law (uhat0, "
                  "h0, phase 0)", choices=RESUME_POLICIES, dynamic=True),
        ParamSpec("resume_decay_s", "double", 1.0,
                  "resume_policy 'decay': time constant of the forgetting over a gap [s]",
                  min=1.0e-3, max=1.0e6, dynamic=True),
        ParamSpec("resume_rephase", "bool", True,
                  "after a gap, continue the dither's phase from the last step before it (no phase "
                  "jump of omega*gap; keeps uhat's oscillation in phase with the dither)", dynamic=True),
        ParamSpec("resume_phase", "string", "last_step",
                  "resume_rephase: continue from the law's 'last_step' before the gap, or from its "
                  "last step with a new J ('last_j'; with timeout_action zero, once no new J came for "
                  "max_step_s, even while J is held, each axis's dither winds down to whole periods "
                  "since that step, then zero, and the next new J resumes the law: the plant keeps "
                  "one dither velocity whether it applied the gap's outputs (J dropout) or not "
                  "(stalled plant))",
                  choices=RESUME_PHASES, dynamic=True),
        ParamSpec("j_queue_depth", "integer", 10,
                  "timer trigger: history depth (keep_last, best effort) of the J subscription. A controller that "
                  "was stalled or starved takes at most this many queued J, the newest, instead of "
                  "working through a backlog of old samples as if they were fresh (1000 queued J are "
                  "1 s of measurement delay, and a delay D turns the demodulated gradient by omega*D). "
                  "The measurement trigger keeps 1000 (every J is a step). Structural: not changeable "
                  "at run time", min=1, max=1000),
        ParamSpec("start_enabled", "bool", True,
                  "start enabled; when false the controller publishes zero commands until "
                  "~/enable (std_srvs/SetBool) is called with true"),
        ParamSpec("start_command_subscribers", "integer", 0,
                  "start gate: subscribe J and start the step timer only once the command output has this "
                  "many matched subscriptions (0: at once). With start_state_subscribers, a recorder that "
                  "subscribes a topic when it discovers its publisher holds every output from the first; "
                  "escvs-run sets both in real time. Checked every 20 ms on the steady clock; the plain "
                  "node only (the lifecycle node starts at activate)", min=0, max=1000),
        ParamSpec("start_state_subscribers", "integer", 0,
                  "start gate: as start_command_subscribers, for ~/state and ~/state_batch together", min=0, max=1000),
        ParamSpec("state_batch", "integer", 0,
                  "also publish ~/state in batches of N outputs on ~/state_batch "
                  "(std_msgs/Float64MultiArray, one row [sec, nanosec, ~/state fields...] per "
                  "control step, each step once; flushed after 0.1 s at the latest); 0 = off. "
                  "A lossless low-rate feed for probes and recorders", min=0, max=100000),
        # ---- health on /diagnostics (escvs_ros/core/health.py)
        ParamSpec("diagnostics_period_s", "double", 1.0,
                  "period of the /diagnostics status [s, steady clock]", min=0.05, max=60.0,
                  dynamic=True),
        ParamSpec("diag_rate_warn_fraction", "double", 0.8,
                  "WARN when the achieved step rate is below this fraction of rate_hz",
                  min=0.0, max=1.0, dynamic=True),
        ParamSpec("diag_rate_error_fraction", "double", 0.5,
                  "ERROR when the achieved step rate is below this fraction of rate_hz "
                  "(<= diag_rate_warn_fraction)", min=0.0, max=1.0, dynamic=True),
        ParamSpec("diag_jitter_warn_s", "double", 0.005,
                  "WARN when the p99 of |step period - 1/rate_hz| exceeds this [s]",
                  min=0.0, max=60.0, dynamic=True),
        ParamSpec("diag_jitter_error_s", "double", 0.05,
                  "ERROR when the p99 of |step period - 1/rate_hz| exceeds this [s] "
                  "(>= diag_jitter_warn_s)", min=0.0, max=60.0, dynamic=True),
        ParamSpec("diag_j_age_warn_s", "double", 0.1,
                  "WARN when the J age exceeds this [s] (ERROR once stale: j_timeout_s)",
                  min=0.0, max=3600.0, dynamic=True),
        ParamSpec("diag_saturation_warn_fraction", "double", 0.1,
                  "WARN when the command is saturated (or uhat clamped) in more than this fraction "
                  "of the steps of a diagnostics window", min=0.0, max=1.0, dynamic=True),
        *PROCESS_SPECS,
    ),
)


@dataclass(frozen=True)
class ControllerConfig:
    """Validated controller configuration."""

    law: EscVsParams
    axes: tuple[str, ...]
    rate_hz: float
    trigger: str
    command_type: str
    frame_id: str
    j_topic: str
    command_topic: str
    values: Mapping[str, Any]
    j_timeout_s: float = 0.5
    timeout_action: str = "zero"
    #: Across a gap (escvs_ros.core.safety.GapPolicy).
    gap: GapPolicy = GapPolicy()
    start_enabled: bool = True
    #: Timer trigger: keep_last depth of the J subscription (``j_queue_depth``).
    j_queue_depth: int = 10
    diagnostics_period_s: float = 1.0
    health: HealthThresholds = HealthThresholds()
    #: command_type float64_multi_array: joint of each published entry, in array order.
    joints: tuple[str, ...] = ()

    @property
    def n(self) -> int:
        """Number of controller axes (entries of C and A)."""
        return self.law.n

    @property
    def published_axes(self) -> tuple[tuple[int, str], ...]:
        """(entry index, wrench component) of every published axis."""
        return tuple((i, a) for i, a in enumerate(self.axes) if a != "none")

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ControllerConfig:
        """Build from parameter values (a params-file section or a node's parameters).

        Raises:
            ConfigError: naming the parameter, the value and what is allowed.
        """
        v = CONTROLLER_SCHEMA.resolve(values)
        n = same_length(v, ["C", "A", "axes"], node=NODE_NAME)
        scale = v["input_scale"] or [1.0] * n
        if len(scale) != n:
            raise ConfigError(f"parameter '{NODE_NAME}.input_scale' has length {len(scale)}, "
                              f"expected {n} (one entry per axis of C/A) or empty", parameter="input_scale")
        if any((not math.isfinite(s)) or s == 0.0 for s in scale):
            raise ConfigError(f"parameter '{NODE_NAME}.input_scale' = {scale}: entries must be finite and nonzero",
                              parameter="input_scale")
        lim = v["command_limit"] or [math.inf] * n
        if len(lim) != n:
            raise ConfigError(f"parameter '{NODE_NAME}.command_limit' has length {len(lim)}, "
                              f"expected {n} or empty", parameter="command_limit")
        if any(x <= 0.0 for x in lim):
            raise ConfigError(f"parameter '{NODE_NAME}.command_limit' = {lim}: entries must be > 0",
                              parameter="command_limit")
        if v["bias"] and len(v["bias"]) != n:
            raise ConfigError(f"parameter '{NODE_NAME}.bias' has length {len(v['bias'])}, "
                              f"expected {n} (one entry per axis of C/A) or empty", parameter="bias")
        pub = [a for a in v["axes"] if a != "none"]
        if len(set(pub)) != len(pub):
            raise ConfigError(f"parameter '{NODE_NAME}.axes' = {v['axes']}: a wrench component is "
                              "driven by more than one axis", parameter="axes")
        if not pub:
            raise ConfigError(f"parameter '{NODE_NAME}.axes' = {v['axes']}: no axis is published",
                              parameter="axes")
        if v["command_type"] == "vector3" and any(not a.startswith("torque.") for a in pub):
            raise ConfigError(f"parameter '{NODE_NAME}.axes' = {v['axes']}: command_type 'vector3' "
                              "publishes torque only; use 'wrench' for force axes", parameter="axes")
        joints = list(v["joints"])
        if v["command_type"] == "float64_multi_array":
            if len(joints) != len(pub):
                raise ConfigError(f"parameter '{NODE_NAME}.joints' = {joints}: {len(joints)} joints for "
                                  f"{len(pub)} published entries (axes {v['axes']}): one joint per entry "
                                  "whose axis is not 'none'", parameter="joints")
            if len(set(joints)) != len(joints) or any(not j.strip() for j in joints):
                raise ConfigError(f"parameter '{NODE_NAME}.joints' = {joints}: joint names must be "
                                  "distinct and non-empty", parameter="joints")
        elif joints:
            raise ConfigError(f"parameter '{NODE_NAME}.joints' = {joints}: only used with command_type "
                              f"'float64_multi_array' (command_type is {v['command_type']!r})",
                              parameter="joints")
        # the law validates its own parameters (channels and their ratios among them) first; the
        # sampling check then takes its highest dither frequency
        law = EscVsParams(C=np.array(v["C"]), A=np.array(v["A"]), k=v["k"], omega=v["omega"],
                          e=v["e"], h0=v["h0"], uhat0=v["uhat0"], scale=np.array(scale),
                          uhat_limit=v["uhat_limit"], command_limit=np.array(lim),
                          hold_s=(1.0 / v["rate_hz"]) if v["hold_compensation"] else 0.0,
                          kp=v["kp"], lpf_stages=v["lpf_stages"], lpf_cutoff=v["lpf_cutoff"],
                          leak=v["leak"], demod_phase=v["demod_phase"], bias=np.array(v["bias"]),
                          delay_comp_s=v["delay_comp_s"], delay_comp_hessian=v["delay_comp_hessian"],
                          channels=v["channels"], channel_ratios=v["channel_ratios"],
                          gain_ref=v["gain_ref"], gain_power=v["gain_power"], gain_tau_s=v["gain_tau_s"],
                          bounded_ref=v["bounded_ref"], bounded_rate=v["bounded_rate"])
        omega_max = law.omega_max
        samples = v["rate_hz"] * 2.0 * math.pi / omega_max
        if samples < MIN_SAMPLES_PER_DITHER_PERIOD:
            which = (f"omega = {v['omega']!r} rad/s" if omega_max == v["omega"] else
                     f"highest channel frequency omega * max(channel_ratios) = {omega_max!r} rad/s")
            raise ConfigError(
                f"parameter '{NODE_NAME}.rate_hz' = {v['rate_hz']!r}: {samples:.1f} samples per dither "
                f"period ({which}); at least {MIN_SAMPLES_PER_DITHER_PERIOD} are "
                f"required, i.e. rate_hz >= {MIN_SAMPLES_PER_DITHER_PERIOD * omega_max / (2 * math.pi):.1f}",
                parameter="rate_hz")
        if v["j_timeout_s"] < 2.0 / v["rate_hz"]:
            raise ConfigError(
                f"parameter '{NODE_NAME}.j_timeout_s' = {v['j_timeout_s']!r}: shorter than two steps at "
                f"rate_hz = {v['rate_hz']!r}; allowed: >= {2.0 / v['rate_hz']!r} s", parameter="j_timeout_s")
        if v["max_step_s"] < 2.0 / v["rate_hz"]:
            raise ConfigError(
                f"parameter '{NODE_NAME}.max_step_s' = {v['max_step_s']!r}: shorter than two steps at "
                f"rate_hz = {v['rate_hz']!r}; allowed: >= {2.0 / v['rate_hz']!r} s", parameter="max_step_s")
        gap = GapPolicy(max_step_s=v["max_step_s"], resume_policy=v["resume_policy"],
                        resume_decay_s=v["resume_decay_s"], resume_rephase=v["resume_rephase"],
                        resume_phase=v["resume_phase"])
        if v["diag_rate_error_fraction"] > v["diag_rate_warn_fraction"]:
            raise ConfigError(
                f"parameter '{NODE_NAME}.diag_rate_error_fraction' = {v['diag_rate_error_fraction']!r} is "
                f"above diag_rate_warn_fraction = {v['diag_rate_warn_fraction']!r}; allowed: <= it",
                parameter="diag_rate_error_fraction")
        if v["diag_jitter_error_s"] < v["diag_jitter_warn_s"]:
            raise ConfigError(
                f"parameter '{NODE_NAME}.diag_jitter_error_s' = {v['diag_jitter_error_s']!r} is below "
                f"diag_jitter_warn_s = {v['diag_jitter_warn_s']!r}; allowed: >= it",
                parameter="diag_jitter_error_s")
        health = HealthThresholds(
            rate_warn_fraction=v["diag_rate_warn_fraction"], rate_error_fraction=v["diag_rate_error_fraction"],
            jitter_warn_s=v["diag_jitter_warn_s"], jitter_error_s=v["diag_jitter_error_s"],
            j_age_warn_s=v["diag_j_age_warn_s"], saturation_warn_fraction=v["diag_saturation_warn_fraction"])
        return cls(law=law, axes=tuple(v["axes"]), rate_hz=v["rate_hz"], trigger=v["trigger"],
                   command_type=v["command_type"], frame_id=v["frame_id"], j_topic=v["j_topic"],
                   command_topic=v["command_topic"], values=dict(v), j_timeout_s=v["j_timeout_s"],
                   timeout_action=v["timeout_action"], gap=gap, start_enabled=v["start_enabled"],
                   j_queue_depth=int(v["j_queue_depth"]),
                   diagnostics_period_s=v["diagnostics_period_s"], health=health,
                   joints=tuple(joints))
