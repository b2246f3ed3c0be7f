"""The post low-pass opened by the bucket force's content above its estimate's noise
(``models/seat/force_gate.py``, models/README.md §4.6).

The band-pass is held against its analog prototype and scipy's bilinear transform, its noise
gain against Parseval's integral; the share against a second implementation with scipy's
``lfilter`` (sample by sample, in the unit's step and through the FMU with a master that holds
each sample four steps), and against the closed form of a sinusoid in white noise. The design
that uses it is held against what the soil really did to the seat (``true_ddq1_soil``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy import integrate, signal

from harness.designs import DEFAULT_DESIGNS, select_design
from harness.scenario import load_scenario
from harness.signals import seat_input_columns
from harness.simulation.direct import run_direct, run_plant, run_seat
from harness.studies.bench import TRACES, Case, safe_case_row
from models.fmu.registry import unit_model
from models.machine import load_machine
from models.sampling import STEP_SIZE
from models.seat import force_gate
from tests.helpers.feel_reference import brute_feel
from tests.helpers.fmu_master import Master
from tests.helpers.fmu_support import build, run_slave
from tests.helpers.machines import write_site_scenario

FS = 1.0 / STEP_SIZE
SIGMA = 250.0
ADAPTIVE = {"source_mode": 0, "w_ext": 1.0, "coupled": 1, "F_lag": 0.01,
            "post_lowpass_hz": 3.0, "F_noise": SIGMA, "cond_pass_hz": 10.0,
            "cond_stop_hz": 20.0}


def _prewarped(hz: float) -> float:
    return 2.0 * FS * np.tan(np.pi * hz / FS)


def _scipy_band() -> tuple[np.ndarray, np.ndarray]:
    w1, w2 = _prewarped(force_gate.BAND_LOW_HZ), _prewarped(force_gate.BAND_HIGH_HZ)
    return signal.bilinear([w2 - w1, 0.0], [1.0, w2 - w1, w1 * w2], fs=FS)


def _reference_gain(band_powers: list, noise: float, steps: np.ndarray) -> np.ndarray:
    """The Wiener gain of the first-order average of ``band_powers``' sum over what white
    noise of ``noise`` on each of them puts there (``σ² m G`` each, ``G`` the sum of the
    band-pass's squared impulse response, by ``lfilter``)."""
    b, a = _scipy_band()
    alpha = STEP_SIZE / force_gate.AVERAGING_TIME
    average = signal.lfilter([alpha], [1.0, alpha - 1.0], sum(band_powers))
    impulse = signal.lfilter(b, a, np.r_[1.0, np.zeros(4000)])
    expected = len(band_powers) * noise ** 2 * steps * float(np.sum(impulse ** 2))
    snr = np.maximum(average / expected - 1.0, 0.0)
    return snr / (snr + force_gate.HALF_OPEN)


def _band_powers(fx: np.ndarray, fy: np.ndarray) -> list[np.ndarray]:
    """Each component band-passed from rest at its first sample, squared (scipy)."""
    b, a = _scipy_band()
    return [signal.lfilter(b, a, f - f[0]) ** 2 for f in (fx, fy)]


def reference_share(fx: np.ndarray, fy: np.ndarray, noise: float, steps: np.ndarray
                    ) -> np.ndarray:
    """The module's post share by scipy: both components' band power against ``2 σ² m G``."""
    return _reference_gain(_band_powers(fx, fy), noise, steps)


def reference_component_shares(fx: np.ndarray, fy: np.ndarray, noise: float,
                               steps: np.ndarray) -> list[np.ndarray]:
    """Each component's share by scipy: its own band power against ``σ² m G``."""
    return [_reference_gain([power], noise, steps) for power in _band_powers(fx, fy)]


def unit_shares(fx: np.ndarray, fy: np.ndarray, noise: float, held=None, spacing=None,
                measured: bool = False) -> np.ndarray:
    """``open_shares`` stepped sample by sample as the unit's step calls it (every input
    good): columns post, horizontal, vertical."""
    f = ca.SX.sym("f", 2)
    state = ca.SX.sym("s", force_gate.STATE_SIZE)
    started, held_sym, spacing_sym = ca.SX.sym("started"), ca.SX.sym("h"), ca.SX.sym("m")
    shares = force_gate.open_shares([f[0], f[1]], True, state, started > 0.5, noise, measured,
                                    spacing_sym, held_sym > 0.5, STEP_SIZE)
    step = ca.Function("gate", [f, state, started, held_sym, spacing_sym],
                       [ca.vertcat(shares.post, *shares.components), shares.state])
    held = np.zeros(fx.size) if held is None else held
    spacing = np.ones(fx.size) if spacing is None else spacing
    s = np.zeros(force_gate.STATE_SIZE)
    out = np.empty((fx.size, 3))
    for k in range(fx.size):
        value, s = step([fx[k], fy[k]], s, float(k > 0), held[k], spacing[k])
        out[k] = np.asarray(value).ravel()
    return out


def unit_share(fx: np.ndarray, fy: np.ndarray, noise: float, held=None, spacing=None,
               measured: bool = False) -> np.ndarray:
    """The post share of :func:`unit_shares`."""
    return unit_shares(fx, fy, noise, held, spacing, measured)[:, 0]


def test_the_band_pass_is_its_analog_prototype_at_the_warped_frequencies():
    coeffs = force_gate.band_coefficients(FS)
    b, a = coeffs[:3], np.r_[1.0, coeffs[3:]]
    f = np.array([0.5, 2.0, 4.0, 6.3, 10.0, 30.0, 90.0])
    _, digital = signal.freqz(b, a, worN=f, fs=FS)
    w1, w2 = _prewarped(force_gate.BAND_LOW_HZ), _prewarped(force_gate.BAND_HIGH_HZ)
    s = 1j * _prewarped(f)
    analog = (w2 - w1) * s / (s * s + (w2 - w1) * s + w1 * w2)
    np.testing.assert_allclose(digital, analog, rtol=1e-10)
    sb, sa = _scipy_band()
    np.testing.assert_allclose(b, sb, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a, sa, rtol=1e-12, atol=1e-15)
    # half power at the edges, unit gain at their geometric mean (of the warped edges)
    _, edges = signal.freqz(b, a, worN=[force_gate.BAND_LOW_HZ, force_gate.BAND_HIGH_HZ],
                            fs=FS)
    np.testing.assert_allclose(np.abs(edges), np.sqrt(0.5), rtol=1e-10)
    centre = 2.0 * np.arctan(np.sqrt(w1 * w2) / (2.0 * FS)) * FS / (2.0 * np.pi)
    _, peak = signal.freqz(b, a, worN=[centre], fs=FS)
    assert abs(peak[0]) == pytest.approx(1.0, abs=1e-12)


def test_the_noise_gain_is_parseval_s_integral_of_the_band_pass():
    coeffs = force_gate.band_coefficients(FS)
    omega, response = signal.freqz(coeffs[:3], np.r_[1.0, coeffs[3:]], worN=200001)
    parseval = integrate.simpson(np.abs(response) ** 2, x=omega) / np.pi
    assert force_gate.noise_gain(coeffs) == pytest.approx(parseval, rel=1e-8)
    # and the variance of band-passed white noise, over a long record (1 % at 2e6 samples)
    rng = np.random.default_rng(3)
    filtered = signal.lfilter(coeffs[:3], np.r_[1.0, coeffs[3:]], rng.standard_normal(2000000))
    assert np.var(filtered) == pytest.approx(force_gate.noise_gain(coeffs), rel=0.01)


def _noise_and_burst(seed: int, n: int = 4000, amplitude: float = 400.0):
    """White noise of ``SIGMA`` on both components, and from 8 s to 14 s a 6 Hz sinusoid of
    ``amplitude`` on the vertical one."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * STEP_SIZE
    fx = 5000.0 + SIGMA * rng.standard_normal(n)
    fy = -8000.0 + SIGMA * rng.standard_normal(n)
    burst = (t >= 8.0) & (t < 14.0)
    fy = fy + np.where(burst, amplitude * np.sin(2 * np.pi * 6.0 * t), 0.0)
    return t, fx, fy, burst


def _held_four_steps(fx: np.ndarray, fy: np.ndarray):
    """The force as a master stepping 20 ms gives it (each sample held four internal steps):
    ``(fx, fy, held, spacing, steps)``, ``held`` 1 on the repeating steps, ``spacing`` the
    internal steps since the last new sample, ``steps`` the communication step's length the
    share expects (1 until the first step has ended)."""
    size = fx.size
    held = (np.arange(size) % 4 != 0).astype(float)
    spacing = np.where(held > 0, np.arange(size) % 4 + 1.0, 4.0)
    spacing[0] = 1.0
    steps = np.r_[np.ones(4), np.full(size - 4, 4.0)]
    return np.repeat(fx[::4], 4), np.repeat(fy[::4], 4), held, spacing, steps


def test_the_share_is_the_wiener_gain_of_the_band_s_excess_over_the_told_noise():
    t, fx, fy, burst = _noise_and_burst(seed=1)
    got = unit_share(fx, fy, SIGMA)
    np.testing.assert_allclose(got, reference_share(fx, fy, SIGMA, np.ones(t.size)),
                               rtol=1e-9, atol=1e-12)
    # noise alone: the average's fluctuation opens it a little, rarely (measured mean 0.046)
    quiet = (t > 3.0) & (t < 8.0)
    assert got[quiet].mean() < 0.08
    # the sinusoid: its power through the band-pass over twice the noise's is the snr
    coeffs = force_gate.band_coefficients(FS)
    _, h6 = signal.freqz(coeffs[:3], np.r_[1.0, coeffs[3:]], worN=[6.0], fs=FS)
    snr = (400.0 ** 2 / 2 * abs(h6[0]) ** 2) / (2 * SIGMA ** 2 * force_gate.noise_gain(coeffs))
    settled = burst & (t > 9.5)
    assert got[settled].mean() == pytest.approx(snr / (snr + force_gate.HALF_OPEN), rel=0.1)
    # told no noise: closed
    assert np.all(unit_share(fx, fy, 0.0) == 0.0)


def test_each_component_s_share_is_the_wiener_gain_of_its_own_band_s_excess():
    """The burst is on the vertical component only: its share opens as the closed form of
    the sinusoid over one component's noise (twice the post share's snr), the horizontal
    one's stays shut as on noise alone; both are scipy's reference sample by sample, also
    held four steps by a master."""
    t, fx, fy, burst = _noise_and_burst(seed=6)
    got = unit_shares(fx, fy, SIGMA)
    for column, expected in zip(got[:, 1:].T, reference_component_shares(fx, fy, SIGMA,
                                                                         np.ones(t.size)),
                                strict=True):
        np.testing.assert_allclose(column, expected, rtol=1e-9, atol=1e-12)
    coeffs = force_gate.band_coefficients(FS)
    _, h6 = signal.freqz(coeffs[:3], np.r_[1.0, coeffs[3:]], worN=[6.0], fs=FS)
    snr = (400.0 ** 2 / 2 * abs(h6[0]) ** 2) / (SIGMA ** 2 * force_gate.noise_gain(coeffs))
    settled = burst & (t > 9.5)
    assert got[settled, 2].mean() == pytest.approx(snr / (snr + force_gate.HALF_OPEN),
                                                   rel=0.1)
    assert got[settled, 2].mean() > got[settled, 0].mean() + 0.05  # measured 0.888, 0.799
    assert got[(t > 3.0), 1].mean() < 0.08
    fx_held, fy_held, held, spacing, steps = _held_four_steps(fx, fy)
    got_held = unit_shares(fx_held, fy_held, SIGMA, held, spacing)
    for column, expected in zip(got_held[:, 1:].T,
                                reference_component_shares(fx_held, fy_held, SIGMA, steps),
                                strict=True):
        np.testing.assert_allclose(column, expected, rtol=1e-9, atol=1e-12)


def test_a_master_s_held_samples_count_as_that_much_more_noise():
    """A master stepping 20 ms holds each sample four internal steps: in the band that is
    white noise four times as strong, which the share expects from the communication step's
    length (the spacing of its new sample)."""
    t, fx, fy, _ = _noise_and_burst(seed=2)
    fx_held, fy_held, held, spacing, steps = _held_four_steps(fx, fy)
    got = unit_share(fx_held, fy_held, SIGMA, held, spacing)
    np.testing.assert_allclose(got, reference_share(fx_held, fy_held, SIGMA, steps),
                               rtol=1e-9, atol=1e-12)
    quiet = (t > 3.0) & (t < 8.0)
    assert got[quiet].mean() < 0.08
    unscaled = reference_share(fx_held, fy_held, SIGMA, np.ones(t.size))
    # measured 0.006 (the held noise's band power is a little below m times the unheld's);
    # expecting one step's noise would have opened it to 0.53
    assert unscaled[quiet].mean() > 0.3


@pytest.mark.parametrize("told", [0.0, 0.5 * SIGMA, 2.0 * SIGMA])
def test_the_measured_noise_stands_for_the_told_one(told):
    """With ``F_noise_measured`` the share expects the noise the unit measures on the force's
    second differences: whatever is told (nothing, half, twice), after the 1 s warm-up it is
    the share of the right noise to within the measurement's spread (the running variance over
    10 s: a few per cent of the power), on noise alone and on the burst's closed form."""
    t, fx, fy, burst = _noise_and_burst(seed=4)
    got = unit_share(fx, fy, told, measured=True)
    right = reference_share(fx, fy, SIGMA, np.ones(t.size))
    warm = t > 2.0
    np.testing.assert_allclose(got[warm], right[warm], atol=0.08)
    quiet = (t > 3.0) & (t < 8.0)
    assert got[quiet].mean() < 0.08
    settled = burst & (t > 9.5)
    assert got[settled].mean() == pytest.approx(right[settled].mean(), abs=0.02)
    if told:  # as told, without measuring: half opens it on the noise, twice keeps it shut
        plain = unit_share(fx, fy, told)
        assert (plain[quiet].mean() > 0.5) == (told < SIGMA)
        assert (plain[settled].mean() < 0.6) == (told > SIGMA)


def test_the_measured_noise_counts_a_master_s_held_samples():
    """Held four steps, the measured variance is the one of white noise per internal step with
    the held record's power (``m σ²``, as the IMU's): the share is the one told the right noise
    and the step's length, and stays shut on the noise."""
    t, fx, fy, _ = _noise_and_burst(seed=5)
    fx_held, fy_held, held, spacing, steps = _held_four_steps(fx, fy)
    got = unit_share(fx_held, fy_held, 0.0, held, spacing, measured=True)
    right = reference_share(fx_held, fy_held, SIGMA, steps)
    warm = t > 2.0
    np.testing.assert_allclose(got[warm], right[warm], atol=0.08)
    quiet = (t > 3.0) & (t < 8.0)
    assert got[quiet].mean() < 0.08


@pytest.fixture(scope="module")
def clay_record() -> np.ndarray:
    machine = load_machine()
    run = run_direct(load_scenario("clay_hard_dig"), {"w_ext": 1.0})
    return run.signals[seat_input_columns(machine.n)].to_numpy()[:3000]


@pytest.mark.parametrize("stride", [1, 4])
def test_the_fmu_opens_as_the_reference_does_on_a_plant_record(clay_record, stride):
    """clay_hard_dig's sensor record through SalientSeat.fmu (FMI 2.0, fmpy) with the
    adaptive design, stepped every 5 ms and every 20 ms: ``post_open`` is the scipy
    reference's share of the forces the FMU was given."""
    model = unit_model("SalientSeat", load_machine())
    master = Master(model, build(model)[1], 2)
    master.initialize(parameters=ADAPTIVE)
    out = run_slave(master.slave, model, clay_record, stride=stride)
    master.close()
    got = out[:, [v.name for v in model.outputs].index("post_open")]
    inputs = [v.name for v in model.inputs]
    fx = np.repeat(clay_record[::stride, inputs.index("F_x")], stride)
    fy = np.repeat(clay_record[::stride, inputs.index("F_y")], stride)
    steps = np.r_[np.ones(stride), np.full(fx.size - stride, float(stride))]
    expected = reference_share(fx, fy, SIGMA, steps)[stride - 1 :: stride]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)
    assert got.max() > 0.9  # the dig opens it


def test_without_a_low_pass_to_open_the_noise_changes_nothing(clay_record):
    model = unit_model("SalientSeat", load_machine())
    u = clay_record[:1500]
    without = {k: v for k, v in ADAPTIVE.items() if k not in ("post_lowpass_hz", "F_noise")}
    plain = model.simulate(u, model.parameter_vector(without))
    told = model.simulate(u, model.parameter_vector(without | {"F_noise": SIGMA}))
    names = [v.name for v in model.outputs]
    keep = [i for i, name in enumerate(names) if name != "post_open"]
    np.testing.assert_array_equal(told[:, keep], plain[:, keep])
    assert told[:, names.index("post_open")].max() > 0.9


def _opened_force(f: np.ndarray, hz: float, share: np.ndarray) -> np.ndarray:
    """``low + share (f − low)``, ``low`` scipy's 2nd-order Butterworth at ``hz`` from rest at
    the first sample."""
    b, a = signal.butter(2, hz, fs=FS)
    low = signal.lfilter(b, a, f - f[0]) + f[0]
    return low + share * (f - low)


def test_the_seat_path_s_force_is_each_component_low_passed_and_opened_by_its_share(
        clay_record):
    """Each component's own low-pass (1.5 Hz and 3.5 Hz) opened by its own share, in the
    unit, is the unit without them fed the force scipy's reference low-passes and opens:
    every output but ``post_open`` agrees (measured to 5e-15 of each output's size) on
    clay_hard_dig's record, over which each share runs from shut to open (their means 0.48
    and 0.49)."""
    model = unit_model("SalientSeat", load_machine())
    u = clay_record[:2000]
    inputs = [v.name for v in model.inputs]
    ix, iy = inputs.index("F_x"), inputs.index("F_y")
    common = {"source_mode": 0, "w_ext": 1.0, "coupled": 1, "cond_pass_hz": 10.0,
              "cond_stop_hz": 20.0}
    split = model.simulate(u, model.parameter_vector(
        common | {"F_noise": SIGMA, "F_lowpass_x_hz": 1.5, "F_lowpass_y_hz": 3.5}))
    shares = reference_component_shares(u[:, ix], u[:, iy], SIGMA, np.ones(len(u)))
    fed = u.copy()
    fed[:, ix] = _opened_force(u[:, ix], 1.5, shares[0])
    fed[:, iy] = _opened_force(u[:, iy], 3.5, shares[1])
    plain = model.simulate(fed, model.parameter_vector(common))
    names = [v.name for v in model.outputs]
    for k, name in enumerate(names):
        if name != "post_open":
            scale = max(float(np.max(np.abs(plain[:, k]))), 1e-12)
            np.testing.assert_allclose(split[:, k], plain[:, k], rtol=0, atol=1e-12 * scale,
                                       err_msg=name)
    for share in shares:
        assert share.min() == 0.0 and share.max() > 0.99
    unopened = model.simulate(u, model.parameter_vector(common))
    assert not np.allclose(unopened[:, names.index("tau_ex[2]")],
                           split[:, names.index("tau_ex[2]")], rtol=1e-3)


def _feel(scenario: str, design: str) -> float:
    row = safe_case_row(Case(scenario, design, (), "direct", (10.0, 20.0)), DEFAULT_DESIGNS)
    assert row["status"] == "ok", row.get("error")
    traces = row[TRACES]
    return brute_feel(traces["seat_alpha"].to_numpy(), traces["true_ddq1_soil"].to_numpy(),
                      traces["t"].to_numpy()).correlation


@pytest.mark.parametrize("scenario", ["clay_hard_dig", "fine_grading"])
def test_the_adaptive_design_keeps_more_of_the_soil_than_either_fixed_one(scenario):
    """Against what the soil did to the seat, at 10:20 Hz conditioning: clay_hard_dig's dig
    moves the seat at 4-7 Hz, which the soft design's 4 Hz low-pass takes away (measured
    0.921, the unfiltered design 0.978); fine grading's force is mostly its estimate's noise
    there, which the unfiltered design keeps (0.719, the soft one 0.901). The adaptive design
    is above both in each (0.984, 0.931) and at least 0.9."""
    adaptive = _feel(scenario, "selective_coupled_adaptive")
    others = [_feel(scenario, d) for d in ("selective_coupled", "selective_coupled_soft")]
    assert adaptive >= 0.9
    assert adaptive > max(others)


def test_the_split_design_keeps_more_of_fine_grading_on_a_stiff_ground_and_finds_it(tmp_path):
    """Fine grading on a ground twice as stiff and as damped as the machine file's, each
    design told the site's ground: the base's rocking moves up in frequency, where the
    force estimate's noise is more of what the seat is driven by, and one low-pass after the
    model keeps less of the soil than each component's own before it (measured on the
    scenario's seed 0.797 against 0.857; over four noise seeds 0.760 against 0.849). Not
    told, ``selective_coupled_split_ground`` finds the ground and keeps the feel of the
    split design told it, within the issue's 0.02 (measured 0.0014; over eight seeds within
    0.01)."""
    site = load_scenario(write_site_scenario(tmp_path, 2.0, "fine_grading"))
    signals = run_plant(site).signals
    u = signals[seat_input_columns(site.machine.n)].to_numpy(dtype=float)
    unit = unit_model("SalientSeat", site.machine)
    conditioning = {"cond_pass_hz": 10.0, "cond_stop_hz": 20.0}
    told = conditioning | {"k_b": site.ground.k_b, "c_b": site.ground.c_b}

    def feel(design: str, settings: dict) -> float:
        seat = run_seat(site.machine, u, select_design(unit, design).parameters | settings)
        return brute_feel(seat["seat_alpha"].to_numpy(), signals["true_ddq1_soil"].to_numpy(),
                          signals["t"].to_numpy()).correlation

    split = feel("selective_coupled_split", told)
    assert split > feel("selective_coupled_adaptive", told) + 0.04
    assert feel("selective_coupled_split_ground", conditioning) >= split - 0.02
