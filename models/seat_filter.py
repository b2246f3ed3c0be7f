"""The SalientSeat unit: one step function, composed of the stages of models/README.md §4.

One CasADi definition of ``x_next, y = step(x, u, p, c)`` (and ``x0, c = init(p)``) from which
the FMU's C is generated and against which the FMU is tested. Per internal step of 5 ms the
step runs, in order, one function per stage:

1. :func:`safety`: each input channel must be finite and in range (joint angles within the
   joint range plus ``q_margin``, the inclinometer's reading ``q[1]`` also plus
   ``q1_reading_margin``, ``|F| ≤ F_max``, ``|omega_seat| ≤ omega_seat_max``) and the inputs
   must not be frozen (all bit-identical at the communication points of ``stale_time``:
   internal steps that reuse the inputs of one communication step, ``x["held"]``, neither add to
   nor reset the count), nor the IMU rate a glitch (a jump beyond its measured noise,
   :func:`models.seat.imu_noise.is_glitch`). A bad channel is replaced by its last good value;
   when the bad spell lasts beyond ``hold_time`` the command fades to zero over ``fade_time``,
   and ramps back at the same rate when good input returns.
2. :func:`signal_path`: the inputs are brought to the bucket-force estimate's instant
   (``F_lag``, :func:`aligned_inputs`: on the seat command's path the force's lag undone and
   every input delayed by an all-pass of the same delay, and each force component through
   its own optional low-pass, ``F_lowpass_x_hz``, ``F_lowpass_y_hz``, opened as far as that
   component's 4–10 Hz content stands above its noise, :mod:`models.seat.force_gate`; on the
   identification's the joint angles and the IMU rate through the same lag); the study's
   Butterworth low-pass (``buttord`` from ``cond_pass_hz``/``cond_stop_hz``, 3 dB / 25 dB)
   runs forward only on q, F and omega_seat; the nine-point stencil runs with a 4-sample delay
   per differentiation; every signal is delayed to the time base of ``ddq`` (8 samples behind
   the low-passed signals). Total latency at low frequency: ``F_lag`` + the low-pass's DC group
   delay + 8 samples (output ``latency``). Then :func:`base_motion`: joint 1's rate and
   acceleration from the IMU, its angle from the pendulum inclinometer corrected by them and
   blended with the integrated rate (:mod:`models.seat.base_pitch`).
3. :func:`decomposition`: ``tau``, ``tau_ex``, joint 1's 3n + 1 driving sources ``d_c`` and
   the mass matrix of the conditioned state (models/README.md §3); then :func:`ground`: the
   ground's ``k_b``, ``c_b`` in use, identified while running with ``base_identify``
   (:mod:`models.seat.identification`) from a second signal path (stage 2 behind the low-pass
   ``identify_cond_pass_hz``/``identify_cond_stop_hz``, and its own decomposition); the
   hand-over while the estimate moves reaches the seat command as late as the seat path's
   latency exceeds that path's. ``base_identify`` is fixed, so the step is two branches
   (:func:`step_branches`): a told ground's has neither that second path nor the least squares.
4. :func:`seat_transfer`: ``H(s) = s² / (I_b s² + c_b s + k_b)`` as the base's own equation
   integrated by the trapezoidal rule, with ``I_b = M_11`` at the current pose (or the
   parameter ``I_b`` when it is positive): ``alpha_sel = H[−Σ w_c d_c]`` and
   ``alpha_total = H[−Σ d_c]``; with ``coupled`` the bucket force's source goes through the
   small-motion model of the compliant machine on the tracks' one-sided contact instead,
   handed over to the IMU path where the soil drives the machine beyond that model's range
   (:mod:`models.seat.coupled`) and while the identified ground still moves fast
   (:func:`models.seat.identification.unsettled_share`).
5. :func:`selection`: ``source_mode`` 0 uses ``alpha_sel``; 1 uses the IMU path ``alpha_imu``
   (derivative of the conditioned IMU pitch rate). Either then passes the optional 4–5 Hz
   band-stop (``bandstop``) and the optional 2nd-order low-pass (``post_lowpass_hz`` > 0),
   which with ``F_noise`` > 0 (or ``F_noise_measured``) opens as far as the bucket force's
   4–10 Hz content stands above that noise (:mod:`models.seat.force_gate`, output
   ``post_open``; the gate itself runs before stage 2, on the checked force).
6. :func:`seat_command`: acceleration limited to ``alpha_max``, integrated with washout
   high-pass (``washout_hz``) to ``seat_omega`` (limited to ``omega_max``) and ``seat_theta``
   (limited to ``theta_max``).

Then :func:`guarded_outputs` replaces any non-finite output by 0 and sets ``status`` (the bits
of :data:`STATUS_BITS`), and :func:`guarded_state` resets a state that is not finite to 0 and
flushes a filter state below ``FLUSH_BELOW`` in magnitude to 0, so a long silent input never
drives the filters into denormal numbers (the copies of the last inputs are kept as they are, so
frozen tiny inputs still read as stale).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from models.conditioning.online import (
    BIQUAD,
    IDENTITY,
    LOWPASS_SECTIONS,
    MAX_ORDER,
    bandstop2,
    biquad_steady_state,
    biquad_step,
    biquad_step_from,
    butterworth_corner,
    butterworth_dc_group_delay,
    butterworth_lowpass2,
    butterworth_lowpass_sections,
    buttord_order,
    cascade_steady_state,
    cascade_step,
    first_order_allpass,
    first_order_lag,
    lag_undone_allpass,
    nine_point_causal,
)
from models.conditioning.sizing import PASS_RIPPLE_DB, STOP_ATTENUATION_DB
from models.conditioning.stencil import STENCIL, STENCIL_DELAY
from models.fmu.step_model import StepBranches, StepModel, Variable
from models.machine import Machine
from models.machine_parameters import chain_vector, joint_names
from models.mechanics.decomposition import decomposition_expressions, source_names
from models.sampling import STEP_SIZE
from models.seat import base_pitch, force_gate, identification
from models.seat import coupled as coupled_model
from models.seat.pendulum_form import PendulumSignals
from models.seat.variables import (
    MAX_F_LAG,
    SETTLING_REPORTED,
    STATUS_BEYOND_RANGE,
    STATUS_CONDITIONING_ADJUSTED,
    STATUS_FADING,
    STATUS_GLITCH,
    STATUS_GROUND_SETTLING,
    STATUS_INTERNAL,
    STATUS_LIMITED,
    STATUS_NONFINITE,
    STATUS_OUT_OF_RANGE,
    STATUS_STALE,
    design_parameters,
    seat_inputs,
    seat_ordered_pairs,
    seat_outputs,
    seat_parameters,
    seat_terminals,
)
from models.vector_layout import VectorLayout, VectorView

#: Stop edge per pass edge when the given stop edge is not above the pass edge (the paper's 3:1).
STOP_PER_PASS = 3.0
#: Samples of delay from a low-passed signal to the common (``ddq``) time base: two stencils.
ALIGN_DELAY = 2 * STENCIL_DELAY
#: Highest gain of the lead that undoes the bucket force's lag on the seat command's path
#: (``F_lag_restore``), reached far above the lag's corner: it bounds how much of the force
#: estimate's noise there the lead lifts.
F_LAG_LEAD_MAX = 8.0
#: The hand-over's share while the identified ground moves reaches the seat command's signal
#: path as late as that path's latency exceeds the identification's (:func:`ground`), through a
#: delay line sampled every ``HANDOVER_TICK`` steps (20 ms: the share is smoothed over
#: 0.1 s), ``HANDOVER_TICKS`` long (1 s).
HANDOVER_TICK = 4
HANDOVER_TICKS = 50

#: States smaller than this are flushed to zero: decaying filter states never become denormal
#: (which would slow the step on most processors); physically they are zero long before.
FLUSH_BELOW = 1e-200
#: Largest magnitude treated as finite (comparisons with NaN are false, so |x| ≤ this also
#: rejects NaN without relying on x == x).
FINITE_LIMIT = 1e300
#: An input is finite when its magnitude is at most the largest double (NaN compares false);
#: a finite value beyond its channel's range (1e300 too) is out of range, not non-finite.
FINITE_MAX = float(np.finfo(float).max)
#: An output of a filter chain (accelerations, torques) beyond this magnitude is taken for an
#: unstable filter (status bit 64): far beyond what a stable one gives on inputs within their
#: ranges.
GROWTH_LIMIT = 1e30


# ---------------------------------------------------------------- state and constants


def signal_path_layout(n: int) -> VectorLayout:
    """The state of one conditioned signal path (:func:`conditioning`, :func:`base_motion`):
    the low-pass of every channel, the stencils' and the alignment's delay lines, the base
    pitch's blend. The unit runs two: the seat command's and the ground identification's."""
    layout = VectorLayout()
    layout.add("lowpass", (n + 3) * 2 * LOWPASS_SECTIONS)
    layout.add("q_hist", n * (STENCIL - 1))
    layout.add("dq_hist", (n - 1) * (STENCIL - 1))  # joints 2..n: joint 1's from the IMU
    layout.add("F_hist", 2 * ALIGN_DELAY)
    layout.add("w_hist", STENCIL - 1)
    layout.add("a_imu_hist", STENCIL_DELAY)
    layout.add("pitch", base_pitch.STATE_SIZE)
    return layout


def state_layout(n: int) -> VectorLayout:
    """The parts of the state ``x``: ``signals`` and ``ground_signals`` each hold one signal
    path (:func:`signal_path_layout`)."""
    layout = VectorLayout()
    layout.add("started", 1)
    layout.add("lag", (n + 1) * 2)
    layout.add("seat_lag", (n + 1) * 2)
    layout.add("restore", 2 * 2)
    layout.add("F_lowpass", 2 * 2)
    layout.add("signals", signal_path_layout(n).size)
    layout.add("ground_signals", signal_path_layout(n).size)
    layout.add("seat_sel", 3)
    layout.add("seat_total", 3)
    layout.add("coupled", coupled_model.state_size(n))
    layout.add("beyond", 1)
    layout.add("ground", identification.STATE_SIZE)
    layout.add("handover_line", HANDOVER_TICKS)
    layout.add("handover_tick", 1)
    layout.add("post", 4)
    layout.add("gate", force_gate.STATE_SIZE)
    layout.add("command", 2)
    layout.add("good", n + 3)
    layout.add("previous", n + 3)
    layout.add("bad_time", 1)
    layout.add("stale_time", 1)
    layout.add("gain", 1)
    layout.add("held", 1)
    layout.add("held_time", 1)
    layout.add("glitch", 1)
    layout.add("rate_run", 1)
    return layout


#: Parts of the state that copy inputs: reset when not finite, never flushed (module docstring).
INPUT_MEMORIES = ("good", "previous")


def constants_layout() -> VectorLayout:
    """The parts of the derived constants ``c`` that ``init`` computes."""
    layout = VectorLayout()
    layout.add("lowpass", LOWPASS_SECTIONS * BIQUAD)
    layout.add("ground_lowpass", LOWPASS_SECTIONS * BIQUAD)
    layout.add("bandstop", BIQUAD)
    layout.add("post", BIQUAD)
    layout.add("lag", BIQUAD)
    layout.add("seat_lag", BIQUAD)
    layout.add("restore", BIQUAD)
    layout.add("F_lowpass_x", BIQUAD)
    layout.add("F_lowpass_y", BIQUAD)
    layout.add("identify", identification.CONSTANTS_SIZE)
    layout.add("order")
    layout.add("latency")
    layout.add("handover_delay")
    layout.add("adjusted")
    layout.add("stable")
    return layout


def _sections_stable(lowpass: ca.SX, ground_lowpass: ca.SX, *single: ca.SX) -> ca.SX:
    """1 when every biquad of the chains and the ``single`` sections has its poles inside the
    unit circle (the stability triangle of its denominator ``1 + a1 z⁻¹ + a2 z⁻²``)."""
    sections = [chain[i * BIQUAD : (i + 1) * BIQUAD] for chain in (lowpass, ground_lowpass)
                for i in range(LOWPASS_SECTIONS)]
    sections += list(single)
    return _all([ca.logic_and(ca.fabs(a[4]) < 1.0, ca.fabs(a[3]) < 1.0 + a[4])
                 for a in sections])


def _weights(P: VectorView, n: int) -> ca.SX:
    """The weight vector in the order of :func:`models.mechanics.decomposition.source_names`."""
    names = ["w_ext"]
    for j in range(1, n + 1):
        names += [f"w_grav[{j}]", f"w_vel[{j}]", f"w_acc[{j}]"]
    assert len(names) == len(source_names(n))
    return P.vector(names)


@dataclass(frozen=True)
class Lowpass:
    """A conditioning low-pass designed from its pass and stop edges (``buttord`` + ``butter``
    at 3 dB / 25 dB, :mod:`models.conditioning.online`)."""

    order: ca.SX
    corner: ca.SX
    """The analog corner (rad/s) of the bilinear design."""
    sections: ca.SX
    adjusted: ca.SX
    """The order was capped at ``MAX_ORDER``, or the stop edge was not above the pass edge
    and ``STOP_PER_PASS`` times the pass edge was used."""
    latency: ca.SX
    """Its signal path's latency at low frequency: the low-pass's DC group delay, the two
    stencils' delay and the force lag ``f_lag``."""


def lowpass_design(pass_hz, stop_hz, f_lag, h: float) -> Lowpass:
    """The conditioning low-pass of a signal path sampled every ``h`` from its edges (Hz) and the
    force lag ``f_lag`` (s) that the path's latency includes."""
    fs = 1.0 / h
    inconsistent = stop_hz <= pass_hz * (1.0 + 1e-9)
    stop_hz = ca.if_else(inconsistent, ca.fmin(STOP_PER_PASS * pass_hz, 0.495 * fs), stop_hz)
    order = buttord_order(pass_hz, stop_hz, fs, PASS_RIPPLE_DB, STOP_ATTENUATION_DB)
    adjusted = ca.logic_or(inconsistent, order > MAX_ORDER)
    order = ca.fmax(1.0, ca.fmin(order, MAX_ORDER))
    corner = butterworth_corner(order, pass_hz, fs, PASS_RIPPLE_DB)
    latency = butterworth_dc_group_delay(order, corner) + ALIGN_DELAY * h + f_lag
    return Lowpass(order, corner, butterworth_lowpass_sections(order, corner, fs), adjusted,
                   latency)


def _init_function(params: tuple[Variable, ...], n: int, layout: VectorLayout) -> ca.Function:
    fs = 1.0 / STEP_SIZE
    p = ca.SX.sym("p", len(params))
    P = VectorLayout.of_names(v.name for v in params).view(p)
    f_lag = ca.fmin(ca.fmax(P["F_lag"], 0.0), MAX_F_LAG)
    restore = P["F_lag_restore"] > 0.5
    lag = first_order_lag(f_lag, fs)
    seat = lowpass_design(P["cond_pass_hz"], P["cond_stop_hz"], f_lag, STEP_SIZE)
    under = lowpass_design(P["identify_cond_pass_hz"], P["identify_cond_stop_hz"], f_lag,
                           STEP_SIZE)
    identify = P["base_identify"] > 0.5
    bandstop = bandstop2(P["bandstop_low_hz"], P["bandstop_high_hz"], fs, P["bandstop"])
    post = butterworth_lowpass2(P["post_lowpass_hz"], fs)
    force_x = butterworth_lowpass2(P["F_lowpass_x_hz"], fs)
    force_y = butterworth_lowpass2(P["F_lowpass_y_hz"], fs)
    c = constants_layout().assemble({
        "lowpass": seat.sections,
        "ground_lowpass": under.sections,
        "bandstop": bandstop,
        "post": post,
        "lag": lag,
        "seat_lag": ca.if_else(restore, first_order_allpass(f_lag, fs), lag),
        "restore": ca.if_else(restore, lag_undone_allpass(f_lag, F_LAG_LEAD_MAX, fs),
                              ca.DM(IDENTITY)),
        "F_lowpass_x": force_x,
        "F_lowpass_y": force_y,
        "identify": identification.constants(P, under.latency, STEP_SIZE, under.order,
                                             under.corner, f_lag),
        "order": seat.order,
        "latency": seat.latency,
        "handover_delay": handover_delay(seat.latency - under.latency, STEP_SIZE),
        "adjusted": ca.logic_or(seat.adjusted, ca.logic_and(identify, under.adjusted)),
        "stable": _sections_stable(seat.sections, under.sections, bandstop, post, force_x,
                                   force_y),
    })
    q_mid = 0.5 * (P.vector(joint_names("q_min", n)) + P.vector(joint_names("q_max", n)))
    x0 = layout.assemble({"good": ca.vertcat(q_mid, ca.SX.zeros(3)), "gain": 1.0,
                          "ground": identification.initial_state()})
    return ca.Function("init", [p], [x0, c], ["p"], ["x0", "c"])


# ---------------------------------------------------------------- helpers


def _all(conditions: list) -> ca.SX:
    """Logical AND of a list of conditions."""
    out = conditions[0]
    for cond in conditions[1:]:
        out = ca.logic_and(out, cond)
    return out


def _clip(x, limit):
    return ca.fmin(ca.fmax(x, -limit), limit)


def _finite(value) -> ca.SX:
    """1 where ``|value| ≤ FINITE_LIMIT`` (false for NaN and ±inf)."""
    return ca.fabs(value) <= FINITE_LIMIT


def _history(stored: ca.SX, started, now: list, depth: int, rest: list):
    """Delay lines of ``depth`` past samples per signal (oldest first), filled with ``rest``
    at the first step. Returns the windows ``[*past, now]`` and the lines' next contents."""
    hist = ca.if_else(started, stored, ca.vertcat(*[ca.repmat(r, depth, 1) for r in rest]))
    windows, nexts = [], []
    for j, value in enumerate(now):
        past = [hist[j * depth + i] for i in range(depth)]
        windows.append([*past, value])
        nexts += [*past[1:], value]
    return windows, ca.vertcat(*nexts)


# ---------------------------------------------------------------- 1. safety


@dataclass(frozen=True)
class Safety:
    """The safety stage's verdict on one input sample."""

    finite: list
    """Per channel: the value is finite."""
    in_range: list
    """Per channel: the value lies in its plausible range."""
    stale: ca.SX
    """The inputs have been bit-identical for ``stale_time``."""
    all_good: ca.SX
    """Every channel is finite, in range, and the inputs are not stale."""
    clean: ca.SX
    """The inputs, a bad channel replaced by its last good value."""
    fading: ca.SX
    """Bad input has lasted beyond ``hold_time``, or the gain is not yet back at 1."""
    glitch: ca.SX
    """The IMU rate of this sample is held as a glitch."""
    rate_second: ca.SX
    """The raw IMU rate's second difference over the last three new samples."""
    held: ca.SX
    """This internal step reuses its communication step's inputs."""
    spacing: ca.SX
    """Internal steps since the previous new sample."""
    gain: ca.SX
    """The command's fade gain, 0…1."""
    memory: dict
    """Next values of the state parts ``good``, ``previous``, ``bad_time``, ``stale_time``,
    ``gain``, ``held``, ``held_time``, ``glitch`` (this sample's IMU rate was held as a
    glitch) and ``rate_run`` (good new IMU samples in a row, up to 2)."""


def safety(u: ca.SX, S: VectorView, P: VectorView, n: int, h: float) -> Safety:
    """Stage 1: check each channel, hold bad ones, count stale and bad time, fade."""
    channels = n + 3
    reach = ca.vertcat(P["q1_reading_margin"], *[0.0] * (n - 1))
    q_min = P.vector(joint_names("q_min", n)) - P["q_margin"] - reach
    q_max = P.vector(joint_names("q_max", n)) + P["q_margin"] + reach
    finite = [ca.fabs(u[i]) <= FINITE_MAX for i in range(channels)]
    lower = ca.vertcat(q_min, -P["F_max"], -P["F_max"], -P["omega_seat_max"])
    upper = ca.vertcat(q_max, P["F_max"], P["F_max"], P["omega_seat_max"])
    in_range = [ca.logic_and(u[i] >= lower[i], u[i] <= upper[i]) for i in range(channels)]
    held = S["held"] > 0.5  # the inputs of this communication step again: no new evidence
    # an IMU rate that jumps beyond what its measured noise allows is a glitch: held like a bad
    # sample (status bit 512), so that it never reaches the conditioning or the integrated pitch;
    # only after two good new samples (a jump that stays is a step, and is taken at the next
    # one; the rates compared start again after any bad sample)
    spacing = S["held_time"] / h + 1.0
    jump, rate_second = identification.rate_glitch(u[n + 2], S["ground"], spacing)
    glitch = ca.if_else(held, S["glitch"] > 0.5,
                        _all([S["started"] > 0.5, jump, S["rate_run"] >= 2]))
    unchanged = _all([S["started"] > 0.5] + [u[i] == S["previous"][i] for i in range(channels)])
    since_point = S["held_time"] + h
    stale_time = ca.if_else(held, S["stale_time"],
                            ca.if_else(unchanged, S["stale_time"] + since_point, 0.0))
    held_time = ca.if_else(held, since_point, 0.0)
    stale = ca.logic_and(P["stale_time"] > 0, stale_time >= P["stale_time"])
    good = [_all([finite[i], in_range[i], ca.logic_not(stale)]) for i in range(channels)]
    good[n + 2] = ca.logic_and(good[n + 2], ca.logic_not(glitch))
    all_good = _all(good)
    clean = ca.vertcat(*[ca.if_else(good[i], u[i], S["good"][i]) for i in range(channels)])
    rate_run = ca.if_else(held, S["rate_run"],
                          ca.if_else(good[n + 2], ca.fmin(S["rate_run"] + 1.0, 2.0), 0.0))
    bad_time = ca.if_else(all_good, 0.0, S["bad_time"] + h)
    fading = bad_time > P["hold_time"]
    rate = h / P["fade_time"]
    gain = ca.if_else(fading, ca.fmax(0.0, S["gain"] - rate), ca.fmin(1.0, S["gain"] + rate))
    fading = ca.logic_or(fading, gain < 1.0)  # until the command is fully back
    previous = ca.vertcat(*[ca.if_else(finite[i], u[i], S["previous"][i])
                            for i in range(channels)])
    return Safety(finite, in_range, stale, all_good, clean, fading, glitch, rate_second, held,
                  spacing, gain, {
        "good": clean, "previous": previous, "bad_time": bad_time, "stale_time": stale_time,
        "gain": gain, "held": 0.0, "held_time": held_time, "glitch": glitch,
        "rate_run": rate_run,
    })


# ---------------------------------------------------------------- 2. conditioning


@dataclass(frozen=True)
class Conditioned:
    """The conditioned signals on one signal path's common time base, and its filters' next
    states."""

    q: ca.SX
    dq: ca.SX
    ddq: ca.SX
    F: ca.SX
    omega: ca.SX
    """The IMU's pitch rate."""
    alpha_imu: ca.SX
    reading: ca.SX
    """The inclinometer's conditioned reading (``q[0]`` before :func:`base_motion` puts the
    base's pitch there)."""
    state: dict
    """Next values of the signal path's parts (:func:`signal_path_layout`), or, from
    :func:`signal_path`, of the state part that holds the path."""


def _filtered(signals: list, channels: list[int], coeffs: ca.SX, stored: ca.SX, started):
    """``signals`` with the ``channels`` through the unit-DC-gain biquad ``coeffs`` (each from
    its ``stored`` state, or resting at its input at the first sample), and the next states."""
    out = list(signals)
    following = []
    for k, i in enumerate(channels):
        out[i], s = biquad_step_from(coeffs, stored[2 * k : 2 * k + 2], signals[i], started,
                                     biquad_steady_state)
        following.append(s)
    return out, ca.vertcat(*following)


def aligned_inputs(clean: ca.SX, shares: tuple[ca.SX, ca.SX], S: VectorView, C: VectorView,
                   started, n: int, identify: bool):
    """Stage 2a: the inputs brought to the bucket force's instant (``F_lag``, models/README.md
    §4.2), once per signal path; returns ``(seat, ground, state)``.

    The identification's path (with ``identify``; else ``ground`` is None and its state held)
    puts the joint angles and the IMU rate through the force's first-order lag (state
    ``lag``). The seat command's path does the same without
    ``F_lag_restore``; with it, they pass the all-pass of the same delay (``seat_lag``) and the
    force passes the lag undone, then that all-pass (``restore``). On the seat command's path
    each force component then passes its own low-pass (``F_lowpass_x_hz``, ``F_lowpass_y_hz``),
    its complement with the component's share ``shares`` (models/README.md §4.7)."""
    joints = [*range(n), n + 2]
    signals = [clean[i] for i in range(n + 3)]
    ground, lag_next = (_filtered(signals, joints, C["lag"], S["lag"], started) if identify
                        else (None, S["lag"]))
    seat, seat_lag_next = _filtered(signals, joints, C["seat_lag"], S["seat_lag"], started)
    seat, restore_next = _filtered(seat, [n, n + 1], C["restore"], S["restore"], started)
    opened = []
    for i, (name, share) in enumerate(zip(("F_lowpass_x", "F_lowpass_y"), shares, strict=True)):
        force = seat[n + i]
        low, s = biquad_step_from(C[name], S["F_lowpass"][2 * i : 2 * i + 2], force, started,
                                  biquad_steady_state)
        seat[n + i] = force_gate.opened(force, low, share)
        opened.append(s)
    return seat, ground, {"lag": lag_next, "seat_lag": seat_lag_next, "restore": restore_next,
                          "F_lowpass": ca.vertcat(*opened)}


def conditioning(aligned: list, clean: ca.SX, S: VectorView, sections: ca.SX, started, n: int,
                 h: float) -> Conditioned:
    """Stage 2b: forward low-pass (the cascade ``sections``), stencils with their delay, one
    common time base; ``S`` is the signal path's state (:func:`signal_path_layout`).

    At the first sample every filter and delay line rests at the first clean input.
    """
    channels = n + 3
    per = 2 * LOWPASS_SECTIONS
    rest = ca.vertcat(*[cascade_steady_state(sections, clean[i]) for i in range(channels)])
    lowpass = ca.if_else(started, S["lowpass"], rest)
    smooth, lowpass_next = [], []
    for i in range(channels):
        y, s = cascade_step(sections, lowpass[i * per : (i + 1) * per], aligned[i])
        smooth.append(y)
        lowpass_next.append(s)
    q_s, F_s, w_s = smooth[:n], smooth[n : n + 2], smooth[n + 2]

    q_win, q_hist = _history(S["q_hist"], started, q_s, STENCIL - 1,
                             [clean[k] for k in range(n)])
    # joints 2..n differentiated twice; joint 1's rate and acceleration come from the IMU
    # (base_motion), so its entries here are placeholders
    dq_now = [nine_point_causal(w, h) for w in q_win[1:]]
    dq_win, dq_hist = _history(S["dq_hist"], started, dq_now, STENCIL - 1, [0.0] * (n - 1))
    ddq = ca.vertcat(0.0, *[nine_point_causal(w, h) for w in dq_win])
    dq = ca.vertcat(0.0, *[w[STENCIL_DELAY] for w in dq_win])
    q = ca.vertcat(*[w[0] for w in q_win])
    F_win, F_hist = _history(S["F_hist"], started, F_s, ALIGN_DELAY, [clean[n], clean[n + 1]])
    F = ca.vertcat(*[w[0] for w in F_win])
    w_win, w_hist = _history(S["w_hist"], started, [w_s], STENCIL - 1, [clean[n + 2]])
    a_imu_now = nine_point_causal(w_win[0], h)
    a_win, a_hist = _history(S["a_imu_hist"], started, [a_imu_now], STENCIL_DELAY, [0.0])
    return Conditioned(q, dq, ddq, F, w_win[0][0], a_win[0][0], q[0], {
        "lowpass": ca.vertcat(*lowpass_next), "q_hist": q_hist, "dq_hist": dq_hist,
        "F_hist": F_hist, "w_hist": w_hist, "a_imu_hist": a_hist,
    })


def base_motion(signals: Conditioned, S: VectorView, P: VectorView, started,
                h: float) -> Conditioned:
    """Stage 2c: joint 1's angle, rate and acceleration from the seat's sensors: the
    inclinometer's tilt blended with the integrated IMU rate, the IMU's rate and its derivative
    (:mod:`models.seat.base_pitch`), in place of the inclinometer's reading and its
    derivatives; ``S`` is the signal path's state."""
    pitch = base_pitch.base_pitch(signals.q[0], signals.omega, signals.alpha_imu, S["pitch"],
                                  started, P, h)

    def with_base(joints: ca.SX, base) -> ca.SX:
        return ca.vertcat(base, *[joints[k] for k in range(1, joints.numel())])

    return replace(signals, q=with_base(signals.q, pitch.theta),
                   dq=with_base(signals.dq, pitch.omega),
                   ddq=with_base(signals.ddq, pitch.alpha),
                   state=signals.state | {"pitch": pitch.state})


def signal_path(aligned: list, clean: ca.SX, S: VectorView, part: str, sections: ca.SX,
                P: VectorView, started, n: int, h: float) -> Conditioned:
    """Stages 2b and 2c on the signal path held in the state part ``part``, through the
    low-pass ``sections``: the seat command's (``signals``, at ``cond_pass_hz``) or the
    ground identification's (``ground_signals``, at ``identify_cond_pass_hz``)."""
    layout = signal_path_layout(n)
    path = layout.view(S[part])
    signals = base_motion(conditioning(aligned, clean, path, sections, started, n, h), path, P,
                          started, h)
    return replace(signals, state={part: layout.assemble(signals.state)})


# ---------------------------------------------------------------- 3. decomposition


@dataclass(frozen=True)
class Decomposed:
    """The decomposition of the conditioned state (models/README.md §3)."""

    tau: ca.SX
    tau_ex: ca.SX
    sources: ca.SX
    """Joint 1's 3n + 1 driving sources, in the order of ``source_names``."""
    M: ca.SX
    """The mass matrix (n × n)."""
    M11_rates: ca.SX
    """``(Ṁ₁₁, M̈₁₁)`` along the conditioned motion (the pendulum form's small terms)."""


def decomposition(signals: Conditioned, P: VectorView, n: int) -> Decomposed:
    """Stage 3: the decomposition's expressions at the conditioned state."""
    e = decomposition_expressions(n)
    chain = chain_vector(lambda name: P[name], n)
    symbols = ca.vertcat(e.q, e.dq, e.ddq, e.F, e.params.p)
    values = ca.vertcat(signals.q, signals.dq, signals.ddq, signals.F, chain)
    inertia = e.M[0, 0]
    slope = ca.jacobian(inertia, e.q)
    rate = slope @ e.dq
    accel = ca.jacobian(rate, e.q) @ e.dq + slope @ e.ddq
    tau, tau_ex, sources, M, rates = ca.substitute(
        [e.tau, e.tau_ex, e.sources, e.M, ca.vertcat(rate, accel)], [symbols], [values])
    return Decomposed(tau, tau_ex, sources, M, rates)


# ---------------------------------------------------------------- 3b. the ground


@dataclass(frozen=True)
class Ground:
    """The ground under the tracks in use on this step."""

    k_b: ca.SX
    c_b: ca.SX
    unsettled: ca.SX
    """The share of the soil's part handed to the IMU while the identified ground moves (0
    when identification is off)."""
    state: dict
    """Next values of ``ground``, ``handover_line`` and ``handover_tick``."""


def ground(checks: Safety, signals: Conditioned, model: Decomposed, u: ca.SX, S: VectorView,
           C: VectorView, P: VectorView, started, n: int, h: float, identify: bool) -> Ground:
    """Stage 3b: the ground's ``k_b``, ``c_b``: with ``identify`` (``base_identify``) identified
    from the identification's own signal path (``signals``, ``model``: :func:`signal_path` at
    ``identify_cond_pass_hz``; :mod:`models.seat.identification`), its hand-over's share while
    the estimate moves reaching the seat command's path ``c["handover_delay"]`` ticks late, as
    late as that path's signals (:func:`_ticked_delay`); else the parameters, and only the IMU
    rate's noise is measured, on the seat command's path (``signals``, ``model``), for the
    glitch check."""
    fresh = ca.logic_not(checks.held)
    rate = identification.RateSample(
        raw=checks.clean[n + 2], second=checks.rate_second, fresh=fresh,
        spacing=checks.spacing, restart=ca.logic_and(S["rate_run"] < 0.5, fresh))
    # an internal step that reuses its communication step's inputs repeats them by design
    imu_repeats = ca.logic_and(ca.logic_and(started, fresh), u[n + 2] == S["previous"][n + 2])
    inputs_good = ca.logic_and(checks.all_good, ca.logic_not(imu_repeats))
    kern = coupled_model.kern_share(model.tau[0], signals.F[1], P, n)
    if not identify:
        told = identification.told_ground_state(S["ground"], rate, inputs_good, kern, started,
                                                h)
        return Ground(P["k_b"], P["c_b"], ca.SX(0.0), {
            "ground": told, "handover_line": S["handover_line"],
            "handover_tick": S["handover_tick"]})
    moment = coupled_model.linear_ground_moment(model.tau[0], signals.F[1], P, n)
    inertia = model.M[0, 0]
    measured = identification.BaseMeasurement(
        theta=signals.q[0], omega=signals.omega, moment=moment,
        M11=inertia, raw_reading=checks.clean[0], rate=rate,
        pendulum=PendulumSignals(
            reading=signals.reading, drive=moment - inertia * signals.ddq[0],
            alpha=signals.ddq[0], M11=inertia, M11_rate=model.M11_rates[0],
            M11_accel=model.M11_rates[1]))
    estimate = identification.identify_ground(S["ground"], measured, inputs_good, kern,
                                              started, P, C["identify"], h)
    unsettled, line = _ticked_delay(S["handover_line"], S["handover_tick"], started,
                                    estimate.unsettled, C["handover_delay"])
    return Ground(estimate.k_b, estimate.c_b, unsettled, {"ground": estimate.state} | line)


def handover_delay(lead, h: float):
    """The ticks of delay (0 … ``HANDOVER_TICKS``) whose mean, ``HANDOVER_TICK`` times
    the ticks less 1.5 steps (:func:`_ticked_delay`: a sample is 1 … ``HANDOVER_TICK`` steps
    older than its tick), is nearest the seat path's ``lead`` (s) of latency over the
    identification's; 0 when that path is not the slower."""
    ticks = ca.floor((lead / h + 1.5) / HANDOVER_TICK + 0.5)
    return ca.if_else(lead > 0, ca.fmin(ca.fmax(ticks, 0.0), HANDOVER_TICKS), 0.0)


def _ticked_delay(line: ca.SX, tick, started, now, delay) -> tuple[ca.SX, dict]:
    """``now`` as it was ``delay`` ticks ago (0 … ``HANDOVER_TICKS``, integer-valued; 0:
    ``now`` itself): the ``delay``-th newest sample of the delay ``line`` (oldest first, filled
    with ``now`` at the first step), which takes ``now`` after it is read on every
    ``HANDOVER_TICK``-th step (``tick`` counts the steps since the last take); returns it and
    the next ``handover_line`` and ``handover_tick``."""
    line = ca.if_else(started, line, ca.repmat(now, HANDOVER_TICKS, 1))
    tick = ca.if_else(started, tick, 0.0)
    value = now
    for back in range(1, HANDOVER_TICKS + 1):
        value = ca.if_else(delay == back, line[HANDOVER_TICKS - back], value)
    take = tick >= HANDOVER_TICK - 1
    shifted = ca.vertcat(line[1:], now)
    return value, {"handover_line": ca.if_else(take, shifted, line),
                   "handover_tick": ca.if_else(take, 0.0, tick + 1.0)}


# ---------------------------------------------------------------- 4. seat transfer


def base_transfer_step(state: ca.SX, d, inertia, k_b, c_b, h: float):
    """Trapezoidal step of ``I θ'' + c θ' + k θ = −d``; returns ``(alpha, state_next)``.

    ``state = (θ, ω, d_prev)``. Solving ``(1 − hA/2) s⁺ = (1 + hA/2) s + h/2 B (d_prev + d)``
    in closed form; ``alpha = (−d − c ω⁺ − k θ⁺) / I``.
    """
    theta, omega, d_prev = state[0], state[1], state[2]
    r = 0.5 * h
    forcing = -(d_prev + d) / inertia
    rhs_theta = theta + r * omega
    rhs_omega = omega + r * (-(k_b / inertia) * theta - (c_b / inertia) * omega) + r * forcing
    det = 1.0 + r * c_b / inertia + r * r * k_b / inertia
    omega_next = (rhs_omega - r * (k_b / inertia) * rhs_theta) / det
    theta_next = rhs_theta + r * omega_next
    alpha = (-d - c_b * omega_next - k_b * theta_next) / inertia
    return alpha, ca.vertcat(theta_next, omega_next, d)


@dataclass(frozen=True)
class Transfer:
    """The seat's pitch acceleration from the selected and from all sources."""

    alpha_sel: ca.SX
    alpha_total: ca.SX
    beyond: ca.SX
    """The coupled model is beyond its small-motion range on this step."""
    settling: ca.SX
    """The coupled model hands at least :data:`SETTLING_REPORTED` of the soil's part to the
    IMU because the identified ground moves."""
    state: dict
    """Next values of ``seat_sel``, ``seat_total``, ``coupled`` and ``beyond``."""


def seat_transfer(model: Decomposed, signals: Conditioned, under: Ground, S: VectorView,
                  P: VectorView, started, n: int, h: float) -> Transfer:
    """Stage 4: ``alpha_sel = H[−Σ w_c d_c]`` and ``alpha_total = H[−Σ d_c]`` on the ground
    ``k_b``, ``c_b``; with ``coupled`` the bucket force's source goes through the compliant
    machine on the tracks' one-sided contact instead (:mod:`models.seat.coupled`), faded towards
    ``w_ext · alpha_imu`` for the share of the machine beyond the model's range that the soil
    causes (the run's share times one minus the twin's) and for the share the identified
    ground is still moving (``under.unsettled``), and the other selected sources through
    ``H``, all on the ground ``under``."""
    k_b, c_b = under.k_b, under.c_b
    inertia = ca.if_else(P["I_b"] > 0, P["I_b"], model.M[0, 0])
    coupled = P["coupled"] > 0.5
    weights = _weights(P, n)
    rigid = ca.vertcat(ca.if_else(coupled, 0.0, weights[0]), weights[1:])
    d_sel = ca.dot(rigid, model.sources)
    d_all = ca.sum1(model.sources)

    def at_rest_first(name: str, drive):
        return ca.if_else(started, S[name], ca.vertcat(-drive / k_b, 0.0, drive))

    alpha_rigid, sel_next = base_transfer_step(at_rest_first("seat_sel", d_sel), d_sel, inertia,
                                               k_b, c_b, h)
    alpha_total, total_next = base_transfer_step(at_rest_first("seat_total", d_all), d_all,
                                                 inertia, k_b, c_b, h)

    K, C = coupled_model.stiffness_damping(P, k_b, c_b, n)
    machine_state = ca.if_else(started, S["coupled"], coupled_model.rest_state(
        ca.if_else(coupled, -weights[0] * model.tau_ex, ca.SX.zeros(n))))
    residual = coupled_model.ground_residual(model.tau[0], signals.F[1], machine_state[n],
                                             machine_state[0], c_b, P, n)
    drive = ca.if_else(coupled, -weights[0] * model.tau_ex
                       + ca.vertcat(residual, *[0.0] * (n - 1)), ca.SX.zeros(n))
    alpha_machine, machine_next = coupled_model.coupled_step(machine_state, drive, model.M, K,
                                                             C, h)
    run_beyond = coupled_model.beyond_range(model.tau, signals.F[1], P, n)
    twin_beyond = coupled_model.beyond_range(model.tau - model.tau_ex, 0.0, P, n)
    target = run_beyond * (1.0 - twin_beyond)
    share = coupled_model.blend(ca.if_else(started, S["beyond"], target), target,
                                P["beyond_release"], h)
    imu_share = 1.0 - (1.0 - share) * (1.0 - under.unsettled)
    soil = (1.0 - imu_share) * alpha_machine + imu_share * weights[0] * signals.alpha_imu
    alpha_sel = ca.if_else(coupled, alpha_rigid + soil, alpha_rigid)
    settling = ca.logic_and(coupled, under.unsettled >= SETTLING_REPORTED)
    return Transfer(alpha_sel, alpha_total, ca.logic_and(coupled, target > 0), settling, {
        "seat_sel": sel_next, "seat_total": total_next, "coupled": machine_next,
        "beyond": share})


# ---------------------------------------------------------------- 5. selection


@dataclass(frozen=True)
class Selected:
    """The selected seat acceleration after the optional band-stop and low-pass."""

    alpha: ca.SX
    state: dict
    """Next value of ``post``."""


def selection(alpha_sel, alpha_imu, share, S: VectorView, C: VectorView, P: VectorView,
              started) -> Selected:
    """Stage 5: model or IMU source, then the optional band-stop and low-pass, the low-pass's
    complement passed with ``share``: as far as the bucket force's content stands above its
    noise (:mod:`models.seat.force_gate`)."""
    selected = ca.if_else(P["source_mode"] > 0.5, alpha_imu, alpha_sel)
    rest = ca.vertcat(biquad_steady_state(C["bandstop"], 0.0),
                      biquad_steady_state(C["post"], 0.0))
    post = ca.if_else(started, S["post"], rest)
    stopped, bandstop_next = biquad_step(C["bandstop"], post[0:2], selected)
    low, lowpass_next = biquad_step(C["post"], post[2:4], stopped)
    return Selected(force_gate.opened(stopped, low, share),
                    {"post": ca.vertcat(bandstop_next, lowpass_next)})


# ---------------------------------------------------------------- 6. seat command


@dataclass(frozen=True)
class Command:
    """The seat command within the seat's limits."""

    alpha: ca.SX
    omega: ca.SX
    theta: ca.SX
    limited: ca.SX
    """A limit was active on this step."""
    state: dict
    """Next value of ``command``."""


def seat_command(alpha, gain, S: VectorView, P: VectorView, started, h: float) -> Command:
    """Stage 6: fade and scale, acceleration limit, washout integration to rate and angle,
    limits."""
    wash = 2.0 * np.pi * P["washout_hz"]
    a_raw = gain * P["seat_scale"] * alpha
    a_cmd = _clip(a_raw, P["alpha_max"])
    omega_old = ca.if_else(started, S["command"][0], 0.0)
    theta_old = ca.if_else(started, S["command"][1], 0.0)
    omega_raw = omega_old + h * (a_cmd - wash * omega_old)
    omega_cmd = _clip(omega_raw, P["omega_max"])
    theta_raw = theta_old + h * (omega_cmd - wash * theta_old)
    theta_cmd = _clip(theta_raw, P["theta_max"])
    limited = ca.logic_or(ca.logic_or(ca.fabs(a_raw) > P["alpha_max"],
                                      ca.fabs(omega_raw) > P["omega_max"]),
                          ca.fabs(theta_raw) > P["theta_max"])
    return Command(a_cmd, omega_cmd, theta_cmd, limited,
                   {"command": ca.vertcat(omega_cmd, theta_cmd)})


# ---------------------------------------------------------------- outputs and state guard


def guarded_outputs(values: list, derived: list, checks: Safety, command: Command,
                    transfer: Transfer, C: VectorView) -> ca.SX:
    """``y``: every value finite (else 0), with ``status`` between ``values`` and ``derived``.

    ``status`` bit 64 also reports an unstable filter: a filter chain's output beyond
    ``GROWTH_LIMIT`` (long before it overflows), or a section of ``c`` whose poles lie outside
    the unit circle (decided once, by ``init``: ``c["stable"]``)."""
    both = values + derived
    stable = C["stable"] > 0.5
    internal_bad = ca.logic_not(_all([ca.fabs(v) <= GROWTH_LIMIT for v in values]
                                     + [_finite(v) for v in derived] + [stable]))
    safe = [ca.if_else(_finite(v), v, 0.0) for v in both]
    any_nonfinite = ca.logic_not(_all(checks.finite))
    any_range = ca.logic_not(_all([ca.logic_or(ca.logic_not(f), r)
                                   for f, r in zip(checks.finite, checks.in_range,
                                                   strict=True)]))
    status = (STATUS_NONFINITE * any_nonfinite + STATUS_OUT_OF_RANGE * any_range
              + STATUS_STALE * checks.stale + STATUS_FADING * checks.fading
              + STATUS_LIMITED * command.limited
              + STATUS_CONDITIONING_ADJUSTED * (C["adjusted"] > 0.5)
              + STATUS_INTERNAL * internal_bad + STATUS_BEYOND_RANGE * transfer.beyond
              + STATUS_GROUND_SETTLING * transfer.settling + STATUS_GLITCH * checks.glitch)
    return ca.vertcat(*safe[: len(values)], status, *safe[len(values):])


def guarded_state(x_next: ca.SX, layout: VectorLayout) -> ca.SX:
    """``x_next`` with non-finite entries reset to 0 and tiny filter states flushed to 0."""
    memories = {i for name in INPUT_MEMORIES for i in range(layout.size)[layout.slices[name]]}
    return ca.vertcat(*[
        ca.if_else(ca.fabs(x_next[i]) <= FINITE_MAX, x_next[i], 0.0) if i in memories
        else ca.if_else(ca.logic_and(_finite(x_next[i]), ca.fabs(x_next[i]) >= FLUSH_BELOW),
                        x_next[i], 0.0)
        for i in range(layout.size)
    ])


# ---------------------------------------------------------------- the step


def _branch_function(params: tuple[Variable, ...], n: int, layout: VectorLayout, n_y: int,
                     identify: bool) -> ca.Function:
    """One step on an identified (``identify``) or a told ground."""
    h = STEP_SIZE
    x = layout.symbol("x")
    u = ca.SX.sym("u", n + 3)
    p = ca.SX.sym("p", len(params))
    derived = constants_layout()
    c = derived.symbol("c")
    C = derived.view(c)
    P = VectorLayout.of_names(v.name for v in params).view(p)
    S = layout.view(x)

    checks = safety(u, S, P, n, h)
    started = S["started"] > 0.5
    gate = force_gate.open_shares([checks.clean[n], checks.clean[n + 1]], checks.all_good,
                                  S["gate"], started, P["F_noise"],
                                  P["F_noise_measured"] > 0.5, checks.spacing, checks.held, h)
    aligned, ground_aligned, aligned_state = aligned_inputs(checks.clean, gate.components, S, C,
                                                            started, n, identify)
    signals = signal_path(aligned, checks.clean, S, "signals", C["lowpass"], P, started, n, h)
    model = decomposition(signals, P, n)
    if identify:
        # the ground's identification on its own signal path: its band needs the base's
        # rocking, which a seat conditioning as narrow as the study's (1 Hz) takes out
        ground_signals = signal_path(ground_aligned, checks.clean, S, "ground_signals",
                                     C["ground_lowpass"], P, started, n, h)
        under = ground(checks, ground_signals, decomposition(ground_signals, P, n), u, S, C, P,
                       started, n, h, identify)
        ground_state = ground_signals.state
    else:
        under = ground(checks, signals, model, u, S, C, P, started, n, h, identify)
        ground_state = {"ground_signals": S["ground_signals"]}
    transfer = seat_transfer(model, signals, under, S, P, started, n, h)
    chosen = selection(transfer.alpha_sel, signals.alpha_imu, gate.post, S, C, P, started)
    command = seat_command(chosen.alpha, checks.gain, S, P, started, h)

    values = [command.alpha, command.omega, command.theta,
              *[model.tau[k] for k in range(n)], *[model.tau_ex[k] for k in range(n)],
              transfer.alpha_total, signals.alpha_imu, chosen.alpha]
    y = guarded_outputs(values, [C["latency"], C["order"], under.k_b, under.c_b, gate.post],
                        checks, command, transfer, C)
    assert y.numel() == n_y

    x_next = layout.assemble({"started": 1.0} | aligned_state | signals.state
                             | ground_state | transfer.state | chosen.state
                             | command.state | checks.memory | under.state
                             | {"gate": gate.state})
    # cse: the stages share subexpressions (the ground's moment's share of the tracks' kern,
    # the machine's weight, the mass matrix's entries): evaluate each once
    name = "step_identified" if identify else "step_told"
    return ca.Function(name, [x, u, p, c], [guarded_state(x_next, layout), y],
                       ["x", "u", "p", "c"], ["x_next", "y"], {"cse": True})


def step_branches(params: tuple[Variable, ...], n: int, layout: VectorLayout,
                  n_y: int) -> StepBranches:
    """The unit's step on a told ground (``base_identify`` false) and on an identified one: the
    told branch has neither the identification's signal path nor its least squares, which it
    would evaluate only to throw away."""
    return StepBranches("base_identify", tuple(_branch_function(params, n, layout, n_y, identify)
                                               for identify in (False, True)))


def seat_filter_model(machine: Machine) -> StepModel:
    """The SalientSeat co-simulation unit for ``machine``'s topology, with its values as the
    parameter defaults (models/README.md §5)."""
    n = machine.n
    params = seat_parameters(machine) + design_parameters(machine)
    inputs = seat_inputs(n)
    outputs = seat_outputs(n)
    layout = state_layout(n)
    branches = step_branches(params, n, layout, len(outputs))
    return StepModel(
        identifier="SalientSeat",
        description="Selective motion-seat command from the excavator's joint angles, bucket"
        " force and seat IMU rate (partial-Lagrangian decomposition, motion-propagation"
        " sources, base transfer H(s))",
        step_size=STEP_SIZE,
        init=_init_function(params, n, layout),
        step=branches.step(params),
        inputs=inputs,
        outputs=outputs,
        parameters=params,
        ordered=seat_ordered_pairs(n),
        terminals=seat_terminals(n),
        held_input_flag=layout.slices["held"].start,
        branches=branches,
    )
