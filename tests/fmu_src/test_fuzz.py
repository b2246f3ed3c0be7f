"""Fuzzing SalientSeat.fmu through fmpy's FMU2Slave, and the FMI 3.0 build
through FMU3Slave: the real binaries, never a mock.

Hypothesis draws

- **input sequences**: a stretch of the plant's own sensor signals (``shift_10min``, digging)
  with spells of NaN, ±Inf, denormals, ±1e±300, magnitudes beyond ``FINITE_LIMIT``, steps,
  noise, frozen (stale) inputs and per-sample mixtures of all of these on random channels;
- **parameter sets**: values within each parameter's documented ``[min, max]`` (edges, uniform,
  log-uniform) and one beyond it (or not finite), which the FMU must refuse at set time;
- **communication step sizes**: any size up to 40 internal steps, on and off the 5 ms grid
  (accepted), and invalid ones (refused with a message, nothing else changes).

Properties, derived independently of the C:

- the FMU's outputs equal ``StepModel.simulate`` (CasADi's own evaluation of the function the C
  is generated from) on the same bad inputs, bit for bit;
- every output is finite and ``|seat_theta| ≤ theta_max``, ``|seat_omega| ≤ omega_max``,
  ``|seat_alpha| ≤ alpha_max`` for the active limits;
- ``status`` bit 1 is set exactly at the steps with an input that is not finite (NaN, ±Inf),
  bit 2 exactly at the steps with a finite input outside its range (1e300 and beyond too), bit
  4 once the inputs have been bit-identical for ``stale_time``, bit 8 from when the bad spell
  outlasts ``hold_time`` until the command's gain, ramped down and back up by ``h/fade_time``
  a step, is 1 again (both checked away from the boundary step, where the C's summed time
  decides); bit 64 never (no bad input reaches the internals);
- recovery: from the first good sample on, status has none of the input bits 1, 2, 4, and bit
  8 clears within ``fade_time``; ``RECOVERY_TIME`` after it the seat command is within
  ``RECOVERY_TOL`` of its limit from a run that never saw the bad input;
- any step sizes: after every call the outputs are those of ``StepModel.simulate`` after the
  last grid point reached, each internal step fed the inputs set at its communication point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy import signal

from harness.studies.soak import shift_inputs
from models.fmu.model_description import GRID_TOLERANCE, MAX_COMMUNICATION_STEP
from models.fmu.registry import unit_model
from models.fmu.step_model import order_violations
from models.machine import load_machine
from models.seat.imu_noise import GLITCH_FLOOR
from models.seat.variables import (
    STATUS_CONDITIONING_ADJUSTED,
    STATUS_FADING,
    STATUS_GLITCH,
    STATUS_INTERNAL,
    STATUS_NONFINITE,
    STATUS_OUT_OF_RANGE,
    STATUS_STALE,
)
from tests.helpers.fmu_support import build, open_slave, vrs

H = 0.005
#: Length of every fuzzed input sequence (14 s); spells end by ``LAST_BAD``.
N = 2800
LAST_BAD = 800
#: After good input returns, the seat command re-converges to the clean run within
#: ``RECOVERY_TOL`` × its limit after ``RECOVERY_TIME``. The slowest part is the base pitch's
#: blend of the inclinometer with the integrated IMU rate (``pitch_blend_time`` = 2 s): a spell
#: on q1 or the IMU leaves a tilt error that fades over seconds, and the record's dig reads it
#: again through the gravity terms; the washout (a double pole at 2π·0.3 Hz) is faster. Worst
#: of a targeted sweep (steps of ±3 and ±4 × the channel's scale, 0.5–1.5 s, on every channel,
#: on q1, on the IMU, on the force; hold_time 0 and 0.2 s; both designs): seat_theta 4.5e-3 ×
#: its limit at 6 s, 1.6e-3 at 7.5 s, 1.0e-3 at 9 s.
RECOVERY_TIME = 9.0
RECOVERY_TOL = 2e-3
INPUT_BITS = STATUS_NONFINITE | STATUS_OUT_OF_RANGE | STATUS_STALE
ALL_INPUT_BITS = INPUT_BITS | STATUS_FADING
#: Example counts per FMI version keep the file within ~45 s on two cores.
SETTINGS = {"deadline": None, "suppress_health_check": [HealthCheck.too_slow]}


@pytest.fixture(scope="module")
def seat():
    return unit_model("SalientSeat", load_machine())


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def unzipped(seat, tmp_path_factory, request) -> tuple[int, Path]:
    """(FMI version, extracted FMU): every FMU test runs on the FMI 2.0 and the 3.0 build."""
    return request.param, build(seat, request.param)[1]


@pytest.fixture(scope="module")
def base():
    """Fourteen seconds of the plant's sensor signals: reach out, dig (bucket force), scoop,
    lift."""
    return shift_inputs()[600 : 600 + N].copy()


ALL_ONES = {f"w_{kind}[{j}]": 1.0 for kind in ("grav", "vel", "acc") for j in range(1, 5)}
#: The coupled path with its low-pass opened by the bucket force (models/README.md §4.6);
#: fuzzed for its safety, not for the filters' recovery time (below).
ADAPTIVE = {"coupled": 1.0, "F_lag": 0.01, "post_lowpass_hz": 3.0, "F_noise": 250.0,
            "F_noise_measured": 1.0}
#: The coupled path with each force component's own low-pass opened by that component.
SPLIT = {"coupled": 1.0, "F_lag": 0.01, "F_noise": 250.0, "F_noise_measured": 1.0,
         "F_lowpass_x_hz": 1.5, "F_lowpass_y_hz": 3.5}
DESIGNS = {"paper": {}, "all_ones": ALL_ONES, "adaptive": ADAPTIVE, "split": SPLIT}
#: The designs held to the filters' recovery time after a bad spell (the coupled ones are not:
#: their coupled path remembers a force spell as the machine would, see the test).
RECOVERING = {"paper", "all_ones"}


@pytest.fixture(scope="module")
def clean_runs(seat, base):
    """The reference without bad input, per design."""
    return {name: simulate(seat, base, seat.parameter_vector(p)) for name, p in DESIGNS.items()}


_MAPACCUM: dict[int, object] = {}


def simulate(seat, u: np.ndarray, p: np.ndarray | None = None) -> np.ndarray:
    """``StepModel.simulate`` with its ``mapaccum`` built once per length (building it costs
    more than running it); ``test_simulate_shortcut_is_step_model_simulate`` pins the two."""
    p = seat.default_parameters() if p is None else p
    stepper = _MAPACCUM.get(len(u))
    if stepper is None:
        stepper = _MAPACCUM[len(u)] = seat.step.mapaccum(len(u))
    x0, c = seat.init(p)
    _, y = stepper(x0, np.asarray(u, dtype=float).T, p, c)
    return np.asarray(y.full()).T


class Unit:
    """One FMU instance (FMI 2.0 through fmpy's FMU2Slave, 3.0 through FMU3Slave) driven with
    whole-vector calls; error messages are kept."""

    def __init__(self, seat, unzipped: tuple[int, Path],
                 parameters: dict[str, float] | None = None):
        self.seat = seat
        self.version, folder = unzipped
        self.errors: list[str] = []
        if self.version == 2:
            self.slave = open_slave(folder)
            self.fmu = self.slave.fmu
        else:
            description = read_model_description(str(folder))
            self.fmu = FMU3Slave(guid=description.guid, unzipDirectory=str(folder),
                                 modelIdentifier=description.coSimulation.modelIdentifier,
                                 instanceName="instance")

            def keep(_env, status, _category, message):
                if status >= 3:
                    self.errors.append(message.decode("utf-8", "replace") if message else "")

            self.fmu.instantiate(logMessage=keep)
        self.inputs = vrs(seat, [v.name for v in seat.inputs])
        self.real = [i for i, v in enumerate(seat.outputs) if v.type == "Real"]
        self.integer = [i for i, v in enumerate(seat.outputs) if v.type == "Integer"]
        names = [v.name for v in seat.outputs]
        self.real_vrs = vrs(seat, [names[i] for i in self.real])
        self.integer_vrs = vrs(seat, [names[i] for i in self.integer])
        self.start(parameters)

    def start(self, parameters: dict[str, float] | None = None,
              refused: tuple[str, float] | None = None) -> None:
        """Initialize (after a reset when already running); ``refused`` is set first and must
        fail with an error naming the variable."""
        self.k = 0
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        else:
            self.fmu.enterInitializationMode(startTime=0.0)
        if refused is not None:
            with pytest.raises(FMICallException):
                self.set_parameter(*refused)
            assert refused[0] in self.last_error(), self.last_error()
        for name, value in (parameters or {}).items():
            self.set_parameter(name, value)
        self.fmu.exitInitializationMode()

    def last_error(self) -> str:
        if self.version == 2:
            return self.slave.last_error()
        return self.errors[-1] if self.errors else ""

    def set_real(self, refs: list[int], values) -> None:
        values = [float(v) for v in values]
        (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(refs, values)

    def set_parameter(self, name: str, value: float) -> None:
        v = next(p for p in self.seat.parameters if p.name == name)
        vr = vrs(self.seat, [name])
        if v.type == "Integer":
            (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)(vr, [int(value)])
        elif v.type == "Boolean":
            self.fmu.setBoolean(vr, [bool(value)])
        else:
            self.set_real(vr, [value])

    def outputs(self) -> np.ndarray:
        y = np.empty(len(self.seat.outputs))
        if self.version == 2:
            y[self.real] = self.fmu.getReal(self.real_vrs)
            y[self.integer] = self.fmu.getInteger(self.integer_vrs)
        else:
            y[self.real] = self.fmu.getFloat64(self.real_vrs)
            y[self.integer] = self.fmu.getInt32(self.integer_vrs)
        return y

    def do_step(self, h: float) -> None:
        self.fmu.doStep(currentCommunicationPoint=self.k * H, communicationStepSize=h)

    def step(self, row: np.ndarray, internal_steps: int = 1) -> np.ndarray:
        self.set_real(self.inputs, row)
        self.do_step(internal_steps * H)
        self.k += internal_steps
        return self.outputs()

    def run(self, u: np.ndarray) -> np.ndarray:
        return np.array([self.step(row) for row in u])

    def close(self) -> None:
        self.fmu.freeInstance()


def run_fmu(seat, unzipped: tuple[int, Path], u: np.ndarray,
            parameters: dict[str, float] | None = None) -> np.ndarray:
    unit = Unit(seat, unzipped, parameters)
    try:
        return unit.run(u)
    finally:
        unit.close()


# ---------------------------------------------------------------------------------------------
# Independent derivations of the documented safety rules


def input_limits(seat, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper plausible value of each input channel (seat_filter's docstring)."""
    P = dict(zip([v.name for v in seat.parameters], p, strict=True))
    n = len(seat.inputs) - 3
    lower = [P[f"q_min[{k}]"] - P["q_margin"] for k in range(1, n + 1)]
    upper = [P[f"q_max[{k}]"] + P["q_margin"] for k in range(1, n + 1)]
    # the inclinometer's reading q[1] also carries the pendulum's horizontal acceleration
    lower[0] -= P["q1_reading_margin"]
    upper[0] += P["q1_reading_margin"]
    lower += [-P["F_max"], -P["F_max"], -P["omega_seat_max"]]
    upper += [P["F_max"], P["F_max"], P["omega_seat_max"]]
    return np.array(lower), np.array(upper)


def run_lengths(flags: np.ndarray) -> np.ndarray:
    """Length of the run of True ending at each sample (0 where False)."""
    out = np.zeros(len(flags), dtype=int)
    count = 0
    for k, flag in enumerate(flags):
        count = count + 1 if flag else 0
        out[k] = count
    return out


def expected_flags(seat, u: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """Per step: non-finite, out of range, and the unchanged-run length (stale detection)."""
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(u)
        lower, upper = input_limits(seat, p)
        out = finite & ((u < lower) | (u > upper))
    previous = np.zeros(u.shape[1])
    unchanged = np.zeros(len(u), dtype=bool)
    for k, row in enumerate(u):
        unchanged[k] = k > 0 and bool(np.all(row == previous))
        previous = np.where(finite[k], row, previous)
    return {"nonfinite": ~finite.all(axis=1), "range": out.any(axis=1),
            "unchanged_run": run_lengths(unchanged)}


def check_status(seat, u: np.ndarray, y: np.ndarray, p: np.ndarray) -> None:
    """``status`` explains every rejection (module docstring)."""
    P = dict(zip([v.name for v in seat.parameters], p, strict=True))
    status = y[:, [v.name for v in seat.outputs].index("status")].astype(int)
    flags = expected_flags(seat, u, p)
    np.testing.assert_array_equal((status & STATUS_NONFINITE) > 0, flags["nonfinite"])
    np.testing.assert_array_equal((status & STATUS_OUT_OF_RANGE) > 0, flags["range"])
    stale = (status & STATUS_STALE) > 0
    run = flags["unchanged_run"]
    if P["stale_time"] > 0:
        limit = P["stale_time"] / H
        assert stale[run >= limit + 1].all()
        assert not stale[run <= limit - 1].any()
    else:
        assert not stale.any()
    # a glitch (bit 512) is an IMU rate that jumps: never two new samples in a row, and each a
    # second difference of the raw rate beyond the least one that counts
    glitch = (status & STATUS_GLITCH) > 0
    flagged = np.flatnonzero(glitch)
    assert not np.any(np.diff(flagged) == 1)
    rate = u[:, -1]
    assert np.all(flagged >= 2)
    second = rate[flagged] - 2.0 * rate[flagged - 1] + rate[flagged - 2]
    assert np.all(np.abs(second) > GLITCH_FLOOR)
    bad_run = run_lengths(flags["nonfinite"] | flags["range"] | stale | glitch)
    fading = (status & STATUS_FADING) > 0
    surely, possibly = expected_fading(bad_run, P["hold_time"], P["fade_time"])
    assert fading[surely].all()
    assert not fading[~possibly].any()


def expected_fading(bad_run: np.ndarray, hold_time: float, fade_time: float):
    """(surely, possibly) showing the fading bit per step: the command fades once a bad run
    outlasts ``hold_time`` and shows it until the gain, down and back up by ``h/fade_time`` a
    step, is 1 again. The C sums the run's time, so the step where a run passes ``hold_time``
    is decided either way: ``surely`` starts fading a step late, ``possibly`` a step early."""
    rate = H / fade_time
    out = []
    for slack in (1e-9, -1e-9):
        fading = bad_run * H > hold_time * (1 + slack) + slack
        gain, shown = 1.0, np.zeros(len(bad_run), dtype=bool)
        for k, now in enumerate(fading):
            gain = max(0.0, gain - rate) if now else min(1.0, gain + rate)
            shown[k] = now or gain < 1.0
        out.append(shown)
    return out[0], out[1]


def check_outputs(seat, y: np.ndarray, p: np.ndarray) -> None:
    """Every output finite; the seat command within the active limits."""
    P = dict(zip([v.name for v in seat.parameters], p, strict=True))
    names = [v.name for v in seat.outputs]
    assert np.isfinite(y).all()
    for output, limit in (("seat_alpha", "alpha_max"), ("seat_omega", "omega_max"),
                          ("seat_theta", "theta_max")):
        assert np.max(np.abs(y[:, names.index(output)])) <= P[limit], output


# ---------------------------------------------------------------------------------------------
# Strategies

BAD_VALUES = {
    "nan": np.nan, "inf": np.inf, "-inf": -np.inf, "denormal": 5e-324, "-denormal": -2.5e-310,
    "1e300": 1e300, "-1e300": -1e300, "1e-300": 1e-300, "-1e-300": -1e-300,
    "beyond": 3e300, "-beyond": -1.7e308,
}
#: Offsets of a step, per channel kind (rad, N, rad/s): within and beyond the plausible ranges.
STEP_SCALE = np.array([0.3, 0.3, 0.3, 0.3, 3e5, 3e5, 3.0])
KINDS = (*BAD_VALUES, "step", "noise", "stale", "mixture")


@st.composite
def spells(draw):
    """One bad spell: (kind, channels, first sample, length, magnitude, seed)."""
    kind = draw(st.sampled_from(KINDS))
    channels = draw(st.lists(st.integers(0, 6), min_size=1, max_size=7, unique=True))
    first = draw(st.integers(200, LAST_BAD - 10))
    length = draw(st.integers(1, min(300, LAST_BAD - first)))
    magnitude = draw(st.floats(-4.0, 4.0))
    seed = draw(st.integers(0, 2**32 - 1))
    return kind, channels, first, length, magnitude, seed


def corrupt(base: np.ndarray, spell_list) -> np.ndarray:
    """``base`` with the spells applied, in order."""
    u = base.copy()
    pool = np.array(list(BAD_VALUES.values()))
    for kind, channels, first, length, magnitude, seed in spell_list:
        rows = slice(first, first + length)
        rng = np.random.default_rng(seed)
        if kind in BAD_VALUES:
            u[rows, channels] = BAD_VALUES[kind]
        elif kind == "step":
            u[rows, channels] += magnitude * STEP_SCALE[channels]
        elif kind == "noise":
            u[rows, channels] += (abs(magnitude) * STEP_SCALE[channels]
                                  * rng.standard_normal((length, len(channels))))
        elif kind == "stale":
            u[rows, :] = u[first]
        else:  # mixture: each sample of each chosen channel good, bad, stepped or noisy
            block = u[rows, channels]
            choice = rng.integers(0, 4, block.shape)
            block = np.where(choice == 0, rng.choice(pool, block.shape), block)
            block = np.where(choice == 1, block + magnitude * STEP_SCALE[channels], block)
            block = np.where(choice == 2, block + STEP_SCALE[channels]
                             * rng.standard_normal(block.shape), block)
            u[rows, channels] = block
    return u


# ---------------------------------------------------------------------------------------------
# Input fuzzing


def test_the_clean_record_is_good(seat, base, clean_runs):
    """The base stretch itself raises no input bit and moves the seat (else recovery is void)."""
    names = [v.name for v in seat.outputs]
    for y in clean_runs.values():
        assert not (y[:, names.index("status")].astype(int) & ALL_INPUT_BITS).any()
        assert np.ptp(y[:, names.index("seat_alpha")]) > 0.01
    assert not np.all(base[1:] == base[:-1], axis=1).any()


def test_simulate_shortcut_is_step_model_simulate(seat, base):
    u = corrupt(base, [("mixture", [0, 3, 5], 300, 200, 1.5, 7)])
    p = seat.parameter_vector(ALL_ONES)
    np.testing.assert_array_equal(simulate(seat, u, p), seat.simulate(u, p))


def test_every_kind_on_every_channel_sets_its_bit(seat, unzipped, base):
    """Deterministic sweep: each bad value kind on each channel alone, 5 samples apart."""
    u = base[:1200].copy()
    k = 50
    for value in BAD_VALUES.values():
        for channel in range(u.shape[1]):
            u[k, channel] = value
            k += 5
    assert k < 1200
    y = run_fmu(seat, unzipped, u)
    np.testing.assert_array_equal(y, seat.simulate(u))
    p = seat.default_parameters()
    check_outputs(seat, y, p)
    check_status(seat, u, y, p)
    status = y[:, [v.name for v in seat.outputs].index("status")].astype(int)
    assert (status & STATUS_NONFINITE).any() and (status & STATUS_OUT_OF_RANGE).any()
    assert not (status & STATUS_INTERNAL).any()


def test_inputs_frozen_below_the_flush_level_are_stale(seat, unzipped, base):
    """SalientSeat's documented rule: inputs bit-identical for ``stale_time`` are stale, even
    frozen below the denormal flush level (the flush spares the copies of the inputs)."""
    u = base[:400].copy()
    u[100:400, :] = 1e-300
    y = run_fmu(seat, unzipped, u)
    status = y[:, [v.name for v in seat.outputs].index("status")].astype(int)
    assert (status[250:] & STATUS_STALE).all()


#: The safety stage's own timing, drawn too (fade_time ≤ 1 s keeps the recovery bound).
SAFETY = st.fixed_dictionaries({
    "hold_time": st.floats(0.0, 0.6),
    "fade_time": st.floats(0.005, 1.0),
    "stale_time": st.one_of(st.just(0.0), st.floats(0.005, 1.0)),
})


@settings(max_examples=60, **SETTINGS)
@given(spell_list=st.lists(spells(), min_size=1, max_size=4),
       design=st.sampled_from(sorted(DESIGNS)), safety=SAFETY)
# found by the search when RECOVERY_TIME was 6 s: every channel stepped for 0.9 s
@example(spell_list=[("step", [0, 1, 2, 3, 4, 5, 6], 200, 178, -3.0, 0)], design="all_ones",
         safety={"hold_time": 0.0, "fade_time": 1.0, "stale_time": 0.0})
# noise on the force far beyond its told size opens the adaptive design's low-pass (and the
# split design's low-passes) while it lasts
@example(spell_list=[("noise", [4, 5], 200, 178, 4.0, 7)], design="adaptive",
         safety={"hold_time": 0.2, "fade_time": 1.0, "stale_time": 0.5})
@example(spell_list=[("noise", [4, 5], 200, 178, 4.0, 7)], design="split",
         safety={"hold_time": 0.2, "fade_time": 1.0, "stale_time": 0.5})
def test_bad_inputs_never_reach_the_outputs_and_the_filter_recovers(
        seat, unzipped, base, clean_runs, spell_list, design, safety):
    """The clean reference does not depend on ``safety``: the base record never repeats a row
    (``test_the_clean_record_is_good``), so with good input nothing is stale, bad or fading."""
    u = corrupt(base, spell_list)
    parameters = DESIGNS[design] | safety
    p = seat.parameter_vector(parameters)
    y = run_fmu(seat, unzipped, u, parameters)
    np.testing.assert_array_equal(y, simulate(seat, u, p))
    check_outputs(seat, y, p)
    check_status(seat, u, y, p)
    names = [v.name for v in seat.outputs]
    status = y[:, names.index("status")].astype(int)
    assert not (status & STATUS_INTERNAL).any()
    changed = np.flatnonzero(~np.all((u == base) | (np.isnan(u) & np.isnan(base)), axis=1))
    if len(changed) == 0:
        np.testing.assert_array_equal(y, clean_runs[design])
        return
    back = changed[-1] + 1
    assert not (status[back:] & INPUT_BITS).any()
    assert not (status[back + round(parameters["fade_time"] / H) + 2:] & STATUS_FADING).any()
    if design not in RECOVERING:
        # the coupled path remembers a force spell as the machine would: through its hand-over
        # beyond the small-motion range and its rocking mode (damping ratio 0.1 at 1.7 Hz, a
        # decay time of about 1 s), which outlast the record's recovery window (measured: a
        # 0.35 s step of 3 scales on F_y leaves 1.0e-3 rad/s 9 s later, the unfiltered
        # coupled design 0.96e-3). Its safety, above, is what this design is fuzzed for.
        return
    settled = back + round(RECOVERY_TIME / H)
    assert settled < N
    clean = clean_runs[design]
    for output, limit in (("seat_alpha", "alpha_max"), ("seat_omega", "omega_max"),
                          ("seat_theta", "theta_max")):
        j = names.index(output)
        error = np.max(np.abs(y[settled:, j] - clean[settled:, j]))
        assert error <= RECOVERY_TOL * p[[v.name for v in seat.parameters].index(limit)], (
            output, error)


# ---------------------------------------------------------------------------------------------
# Parameter fuzzing

P_STEPS = 300


def test_latency_is_finite_at_the_highest_conditioning_edges(seat, unzipped, base):
    """Edges at the top of their ranges (90 Hz pass, 99 Hz stop, near Nyquist): every output —
    latency included — stays finite and agrees with scipy. Edges the wrong way round (90 Hz
    and the default 3 Hz stop) are refused at the end of initialization, naming both."""
    edges = {"cond_pass_hz": 90.0, "cond_stop_hz": 99.0}
    y = run_fmu(seat, unzipped, base[:50], edges)
    np.testing.assert_array_equal(y, simulate(seat, base[:50], seat.parameter_vector(edges)))
    names = [v.name for v in seat.outputs]
    assert np.isfinite(y).all()
    # independent: scipy's buttord for the edges (capped at order 8, said by bit 32), and the
    # DC group delay of that Butterworth (+ the 8-sample alignment) within 0.5 %
    order, _ = signal.buttord(90.0, 99.0, 3.0, 25.0, fs=1 / H)
    adjusted = (y[:, names.index("status")].astype(int) & STATUS_CONDITIONING_ADJUSTED) > 0
    assert (adjusted == (order > 8)).all()
    order = min(order, 8)
    np.testing.assert_array_equal(y[:, names.index("cond_order")], order)
    b, a = signal.butter(order, 90.0, fs=1 / H)
    _, delay = signal.group_delay((b, a), w=[1e-3], fs=1 / H)
    np.testing.assert_allclose(y[:, names.index("latency")], delay[0] * H + 8 * H, rtol=5e-3)
    unit = Unit(seat, unzipped)
    try:
        unit.fmu.reset()
        with pytest.raises(FMICallException):
            unit.start({"cond_pass_hz": 90.0})
        assert "'cond_pass_hz' = 90 must be below 'cond_stop_hz' = 3" in unit.last_error()
    finally:
        unit.close()


def _tunable(seat):
    return [v for v in seat.parameters if v.min is not None and v.max is not None]


@st.composite
def value_within(draw, v):
    if v.type == "Integer":
        return float(draw(st.integers(int(v.min), int(v.max))))
    how = draw(st.sampled_from(("min", "max", "uniform", "log")))
    if how == "min":
        return float(v.min)
    if how == "max":
        return float(v.max)
    if how == "log" and v.min > 0:
        return float(np.exp(draw(st.floats(np.log(v.min), np.log(v.max)))))
    return draw(st.floats(v.min, v.max, allow_nan=False))


@st.composite
def parameter_sets(draw, seat):
    """A few parameters within their ranges (Booleans either way)."""
    table = [v for v in seat.parameters if v.type == "Boolean" or v.min is not None]
    chosen = draw(st.lists(st.sampled_from(table), min_size=1, max_size=6,
                           unique_by=lambda v: v.name))
    values = {}
    for v in chosen:
        values[v.name] = (float(draw(st.booleans())) if v.type == "Boolean"
                          else min(max(draw(value_within(v)), v.min), v.max))
    for pair in seat.ordered:  # a drawn pair out of order is refused: keep its defaults
        if order_violations(seat, {k: values[k] for k in pair if k in values}):
            for name in pair:
                values.pop(name, None)
    return values


@st.composite
def value_beyond(draw, seat):
    """One parameter with a value outside its range, or not finite."""
    v = draw(st.sampled_from(_tunable(seat)))
    if v.type == "Integer":
        return v, float(draw(st.sampled_from((v.min - 1, v.max + 1, v.max + 100))))
    span = max(v.max - v.min, 1.0)
    value = draw(st.one_of(
        st.floats(v.max, v.max + 10 * span, exclude_min=True),
        st.floats(v.min - 10 * span, v.min, exclude_max=True),
        st.sampled_from((np.nan, np.inf, -np.inf, 1e300, -1e300)),
    ))
    return v, float(value)


@settings(max_examples=80, **SETTINGS)
@given(data=st.data())
def test_parameters_within_range_run_and_beyond_are_refused_by_name(seat, unzipped, base, data):
    within = data.draw(parameter_sets(seat), label="within")
    beyond, bad_value = data.draw(value_beyond(seat), label="beyond")
    spell_list = data.draw(st.lists(spells(), max_size=1), label="spells")
    u = corrupt(base, spell_list)[:P_STEPS]
    unit = Unit(seat, unzipped)
    try:
        unit.fmu.reset()
        unit.start(within, refused=(beyond.name, bad_value))
        y = unit.run(u)
    finally:
        unit.close()
    p = seat.parameter_vector(within)
    np.testing.assert_array_equal(y, simulate(seat, u, p))
    check_outputs(seat, y, p)
    flags = expected_flags(seat, u, p)
    status = y[:, [v.name for v in seat.outputs].index("status")].astype(int)
    np.testing.assert_array_equal((status & STATUS_NONFINITE) > 0, flags["nonfinite"])
    np.testing.assert_array_equal((status & STATUS_OUT_OF_RANGE) > 0, flags["range"])


# ---------------------------------------------------------------------------------------------
# Communication step sizes

MAX_INTERNAL = 600
SIZES = st.one_of(
    st.integers(1, 40).map(lambda m: m * H),  # on the grid
    st.sampled_from((0.001, 0.002, 0.0025, 0.0033, 0.0075, 0.1)),  # what masters pick
    st.floats(1e-4, 40 * H),  # anything
)
BAD_SIZES = (-H, -1e-9, np.nan, np.inf, -np.inf, MAX_COMMUNICATION_STEP + H)


def fmu_grid_points(t: float) -> int:
    """The grid points k·5 ms (k >= 1) at or before t, counted as the documented rule says
    (within 1e-9 of a step plus four ulps of t), from a start time of 0."""
    slack = GRID_TOLERANCE + 4.0 * np.finfo(float).eps * abs(t) / H
    return max(0, int(np.floor(t / H + slack)))


@st.composite
def step_plan(draw):
    """Communication steps: ('ok', h) for a size to be taken, ('bad', h) for one refused."""
    plan, total = [], 0.0
    for _ in range(draw(st.integers(1, 25))):
        if draw(st.booleans()):
            h = draw(SIZES)
            if total + h > (MAX_INTERNAL - 1) * H:
                break
            plan.append(("ok", h))
            total += h
        else:
            plan.append(("bad", draw(st.sampled_from(BAD_SIZES))))
    return plan


@settings(max_examples=50, **SETTINGS)
@given(plan=step_plan())
def test_any_step_sizes_run_their_grid_points_and_bad_ones_change_nothing(
        seat, unzipped, base, plan):
    unit = Unit(seat, unzipped)
    fed, observed, reached = [], [], []
    t = 0.0
    try:
        start = y = unit.outputs()
        for point, (kind, h) in enumerate(plan):
            row = base[point]  # a new input row at every communication point
            unit.set_real(unit.inputs, row)
            if kind == "ok":
                unit.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
                fed += [row] * (fmu_grid_points(t + h) - len(fed))
                t += h
                y = unit.outputs()
                observed.append(y)
                reached.append(len(fed))
                continue
            with pytest.raises(FMICallException):
                unit.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            assert "communicationStepSize" in unit.last_error(), unit.last_error()
            np.testing.assert_array_equal(unit.outputs(), y)
        # the FMU's time did not move: a doStep at the expected point still works
        unit.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    finally:
        unit.close()
    if not observed:
        return
    u = np.array(fed + [base[0]] * (MAX_INTERNAL - len(fed)))
    reference = simulate(seat, u)
    expected = [reference[k - 1] if k else start for k in reached]
    np.testing.assert_array_equal(np.array(observed), np.array(expected))
