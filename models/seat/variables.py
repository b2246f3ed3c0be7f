"""The SalientSeat unit's variable table (models/README.md §5): its parameters with their ranges,
inputs and outputs in the order of ``u`` and ``y``, the parameter pairs that must be ordered, the
FMI 3.0 terminals, and the bits of the ``status`` output.

The modelDescription, the generated C's value references and the unit's documentation tables
are all made from these; the step function (:mod:`models.seat_filter`) reads its parameters by
these names.
"""

from __future__ import annotations

from models.fmu.step_model import OrderedPair, Terminal, Variable
from models.fmu.step_model import parameter as _par
from models.machine import Machine
from models.machine_parameters import machine_variables
from models.seat import base_pitch, identification
from models.seat import coupled as coupled_model
from models.sensor_terminals import sensor_terminals

#: Longest bucket-force lag the joint path can be matched to (s).
MAX_F_LAG = 0.5

STATUS_NONFINITE = 1
STATUS_OUT_OF_RANGE = 2
STATUS_STALE = 4
STATUS_FADING = 8
STATUS_LIMITED = 16
STATUS_CONDITIONING_ADJUSTED = 32
STATUS_INTERNAL = 64
STATUS_BEYOND_RANGE = 128
STATUS_GROUND_SETTLING = 256
STATUS_GLITCH = 512
#: The share of the soil's part handed to the IMU while the identified ground moves from which
#: ``status`` reports it (bit 256).
SETTLING_REPORTED = 0.01
#: What each bit of the ``status`` output says, in bit order; the variable's description (and
#: so the FMU's documentation and models/README.md's variable table) is made from this table.
STATUS_BITS: tuple[tuple[int, str], ...] = (
    (STATUS_NONFINITE, "non-finite input"),
    (STATUS_OUT_OF_RANGE, "out-of-range input"),
    (STATUS_STALE, "stale input"),
    (STATUS_FADING, "fading"),
    (STATUS_LIMITED, "seat limit active"),
    (STATUS_CONDITIONING_ADJUSTED, "conditioning adjusted (low-pass order capped at 8, or"
                                   " cond_stop_hz not above cond_pass_hz and 3 x cond_pass_hz"
                                   " used as the stop edge; likewise identify_cond_pass_hz and"
                                   " identify_cond_stop_hz with base_identify)"),
    (STATUS_INTERNAL, "internal"),
    (STATUS_BEYOND_RANGE, "coupled model beyond its small-motion range"),
    (STATUS_GROUND_SETTLING, "identified ground still moving: at least 1 % of the soil's part"
                             " from the IMU"),
    (STATUS_GLITCH, "IMU glitch held: a rate that jumps beyond what its measured noise allows"),
)


def status_description() -> str:
    """The ``status`` output's description, from :data:`STATUS_BITS`."""
    return "0 ok; bits: " + ", ".join(f"{bit} {text}" for bit, text in STATUS_BITS)


def seat_parameters(machine: Machine) -> tuple[Variable, ...]:
    """The SalientSeat parameter table, the machine's values as defaults (models/README.md §5)."""
    n = machine.n
    out: list[Variable] = list(machine_variables(machine, ("chain", "ranges", "base")))
    out += [
        _par("I_b", "base pitch inertia of the seat transfer; 0 = M_11 at the current pose", 0.0,
             "kg.m2", lo=0, hi=1e12),
        _par("cond_pass_hz", "online conditioning low-pass: pass edge (3 dB)", 1.0, "Hz",
             lo=0.01, hi=90),
        _par("cond_stop_hz", "online conditioning low-pass: stop edge (25 dB)", 3.0, "Hz",
             lo=0.02, hi=99),
        _par("w_ext", "weight of the bucket-force source tau_ex[1]", 1.0, tunable=True,
             lo=-10, hi=10),
    ]
    for j, link in enumerate(machine.links, start=1):
        for kind, text in (("grav", "gravity term G[1,j]"), ("vel", "velocity term"),
                           ("acc", "acceleration term (joints 2..n)")):
            out.append(_par(f"w_{kind}[{j}]", f"weight of {link.name}'s {text}", 0.0,
                            tunable=True, lo=-10, hi=10))
    out += [
        _par("source_mode", "seat source: 0 model-based selection, 1 IMU reproduction", 0,
             type_="Integer", lo=0, hi=1),
        _par("bandstop", "1 = band-stop the selected acceleration between the band edges", 0,
             type_="Boolean"),
        _par("bandstop_low_hz", "band-stop lower edge (seated human resonance)", 4.0, "Hz",
             lo=0.1, hi=90),
        _par("bandstop_high_hz", "band-stop upper edge", 5.0, "Hz", lo=0.2, hi=95),
        _par("post_lowpass_hz", "2nd-order low-pass on the selected acceleration; 0 = off", 0.0,
             "Hz", lo=0, hi=90),
        _par("washout_hz", "washout high-pass corner of seat rate and angle", 0.3, "Hz",
             lo=0, hi=20),
        _par("theta_max", "seat angle limit", 0.17, "rad", lo=1e-6, hi=1.5),
        _par("omega_max", "seat rate limit", 0.5, "rad/s", lo=1e-6, hi=50),
        _par("alpha_max", "seat acceleration limit", 10.0, "rad/s2", lo=1e-6, hi=1e4),
        _par("q_margin", "tolerance beyond the joint range before an angle is out of range",
             0.05, "rad", lo=0, hi=3),
        _par("F_max", "largest plausible bucket-force component", 1e6, "N", lo=1, hi=1e9),
        _par("omega_seat_max", "largest plausible IMU pitch rate", 10.0, "rad/s", lo=1e-3,
             hi=1e3),
        _par("hold_time", "bad input held at its last good value this long before fading", 0.2,
             "s", lo=0, hi=60),
        _par("fade_time", "time to fade the command to zero (and back)", 1.0, "s", lo=0.005,
             hi=600),
        _par("stale_time", "inputs bit-identical this long count as stale; 0 = never", 0.5, "s",
             lo=0, hi=3600),
    ]
    assert len([v for v in out if v.name.startswith("w_")]) == 3 * n + 1
    return tuple(out)


def design_parameters(machine: Machine) -> tuple[Variable, ...]:
    """Parameters of the designs beyond the study's: the bucket force's lag, the coupled model
    of its effect (:mod:`models.seat.coupled`), the ground's identification
    (:mod:`models.seat.identification`) and the command's scale."""
    return (
        *base_pitch.pitch_parameters(machine),
        _par("F_lag", "time constant of the bucket-force estimate's first-order lag; the joint"
             " angles and the IMU rate are delayed to the force's instant (latency grows by it)",
             0.0, "s", lo=0, hi=MAX_F_LAG),
        _par("F_lag_restore", "1 = the seat command's path undoes the force's lag on its size"
             " (a lead, its gain at most 8) and delays the joint angles and the IMU rate by an"
             " all-pass of the same delay, so the estimate keeps the truth's size at every"
             " frequency; 0 = they pass the force's lag too (the estimate is the truth through"
             " the lag)", 1, type_="Boolean"),
        _par("F_noise", "r.m.s. noise of the bucket-force estimate, per component; > 0 opens the"
             " post low-pass (post_lowpass_hz) as far as the force's 4-10 Hz content stands above"
             " this noise: its complement passes with the share snr/(snr + 2), output post_open;"
             " each component's own low-pass (F_lowpass_x_hz, F_lowpass_y_hz) opens the same way"
             " on that component's content; 0 = the low-passes as set", 0.0, "N", lo=0, hi=1e6),
        _par("F_noise_measured", "1 = the bucket-force estimate's noise is measured while the"
             " unit runs (second differences of new samples, as the IMU's), F_noise only until"
             " 1 s of good samples are in", 0, type_="Boolean"),
        *(_par(f"F_lowpass_{axis}_hz", f"2nd-order low-pass on the bucket force's {name}"
               " component on the seat command's path, before the model; opened as far as"
               " that component's 4-10 Hz content stands above its noise (F_noise,"
               " F_noise_measured); 0 = off", 0.0, "Hz", lo=0, hi=90)
          for axis, name in (("x", "horizontal"), ("y", "vertical"))),
        *coupled_model.coupled_parameters(machine),
        *identification.identification_parameters(machine),
        _par("seat_scale", "scale of the seat command's acceleration (motion cueing's scale"
             " factor): 1 = the selected motion at its size", 1.0, tunable=True, lo=0, hi=4),
    )


def seat_ordered_pairs(n: int) -> tuple[OrderedPair, ...]:
    """The parameter pairs that must satisfy ``lower < upper``: the filters' edges, the
    identification's band, the joints' ranges; and ``lower <= upper``: the identified
    ground's bounds (equal bounds fix a value: a ground without damping has both at 0)."""
    return (OrderedPair("cond_pass_hz", "cond_stop_hz"),
            OrderedPair("bandstop_low_hz", "bandstop_high_hz"),
            OrderedPair("identify_cond_pass_hz", "identify_cond_stop_hz"),
            OrderedPair("identify_highpass_hz", "identify_lowpass_hz"),
            OrderedPair("k_b_min", "k_b_max", equal=True),
            OrderedPair("c_b_min", "c_b_max", equal=True),
            *(OrderedPair(f"q_min[{k}]", f"q_max[{k}]") for k in range(1, n + 1)))


def seat_terminals(n: int) -> tuple[Terminal, ...]:
    """FMI 3.0 terminals: the sensor signals in (:mod:`models.sensor_terminals`), the seat
    command and its status out."""
    command = tuple((name, name) for name in ("seat_alpha", "seat_omega", "seat_theta", "status"))
    return (*sensor_terminals(seat_inputs(n)),
            Terminal("seat_command", "salient-seat.seat_command",
                     "the motion seat's command and its status", command))


def seat_inputs(n: int) -> tuple[Variable, ...]:
    """Inputs in the order of ``u`` (models/README.md §5)."""
    base = Variable("q[1]", "input", "base pitch as the inclinometer at inclinometer[1..2]"
                    " reads it (a pendulum: the tilt plus the horizontal acceleration over g;"
                    " a tilt-only sensor: set the position to (0, 0))", "rad", start=0.0)
    joints = [base] + [
        Variable(f"q[{k}]", "input", f"joint {k} angle, measured", "rad", start=0.0)
        for k in range(2, n + 1)
    ]
    return (
        *joints,
        Variable("F_x", "input", "bucket-tip force on the bucket, horizontal (world)", "N",
                 start=0.0),
        Variable("F_y", "input", "bucket-tip force on the bucket, vertical (world)", "N",
                 start=0.0),
        Variable("omega_seat", "input", "seat IMU pitch rate", "rad/s", start=0.0),
    )


def seat_outputs(n: int) -> tuple[Variable, ...]:
    """Outputs in the order of ``y`` (models/README.md §5)."""
    out = [
        Variable("seat_alpha", "output", "seat command: pitch acceleration", "rad/s2"),
        Variable("seat_omega", "output", "seat command: pitch rate (washed out)", "rad/s"),
        Variable("seat_theta", "output", "seat command: pitch angle (washed out)", "rad"),
    ]
    out += [Variable(f"tau[{k}]", "output", f"joint {k} torque (conditioned, delayed)", "N.m")
            for k in range(1, n + 1)]
    out += [Variable(f"tau_ex[{k}]", "output", f"joint {k} torque of the bucket force, -J^T F",
                     "N.m") for k in range(1, n + 1)]
    out += [
        Variable("alpha_total", "output", "model-based seat pitch acceleration, all sources",
                 "rad/s2"),
        Variable("alpha_imu", "output", "seat pitch acceleration from the IMU rate", "rad/s2"),
        Variable("alpha_sel", "output", "selected seat pitch acceleration before the seat chain",
                 "rad/s2"),
        Variable("status", "output", status_description(), type="Integer"),
        Variable("latency", "output", "conditioning latency at low frequency", "s"),
        Variable("cond_order", "output", "order of the online conditioning low-pass",
                 type="Integer"),
        Variable("k_b_est", "output", "ground's base pitch stiffness in use (identified with"
                 " base_identify, else k_b)", "N.m/rad"),
        Variable("c_b_est", "output", "ground's base pitch damping in use (identified with"
                 " base_identify, and not below c_b until the estimate's relative standard"
                 f" error falls below {identification.DAMPING_TOLD_ERROR:g}; else c_b)",
                 "N.m.s/rad"),
        Variable("post_open", "output", "share of the post low-pass's complement passed, from the"
                 " bucket force's 4-10 Hz content against its estimate's noise (F_noise,"
                 " F_noise_measured): 0 = the low-pass as set, 1 = none"),
    ]
    return tuple(out)
