"""Small machine and scenario files with any number of links, written by tests.

Link 1 is the SK135SR-5's base, links 2..n a boom, an arm, a bucket and, for n = 5, a tilting
quick coupler: a plausible excavator of each size, with the plant's hydraulics left to the
derived defaults.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from harness.scenario import load_scenario, scenario_path
from models.machine import MACHINES_DIR

#: name, a (m), c (m), m (kg), I (kg·m²), q_min, q_max, nominal angle (rad), a timeline target
LINKS = (
    ("base", (0.35, 1.75), (0.00, 1.05), 11500.0, 18000.0, -0.20, 0.20, 0.0, 0.0),
    ("boom", (4.68, 0.00), (2.10, 0.25), 1050.0, 2100.0, -0.80, 1.20, 0.70, 0.30),
    ("arm", (2.50, 0.00), (0.95, 0.10), 520.0, 310.0, -2.70, -0.40, -1.75, -1.10),
    ("bucket", (1.15, 0.00), (0.50, 0.15), 400.0, 70.0, -2.90, 0.70, -1.05, -0.60),
    ("coupler", (0.30, 0.00), (0.15, 0.00), 60.0, 2.0, -0.60, 0.60, 0.0, 0.3),
)


def machine_text(n: int) -> str:
    """A machine file of ``n`` links (2 ≤ n ≤ 5): base, boom and, in that order, arm, bucket,
    coupler (for n = 3 the boom carries the bucket)."""
    links = [LINKS[0], LINKS[1], *([LINKS[3]] if n == 3 else LINKS[2:n])]
    nominal = ", ".join(repr(link[7]) for link in links)
    lines = [f'name = "test machine, {n} links"', "gravity = 9.81", "",
             "[base]", "k_b = 1.942e7", "c_b = 3.71e5", f"q_nominal = [{nominal}]", "",
             "[seat]", "point = [0.10, 1.95]", ""]
    for name, a, c, m, inertia, q_min, q_max, _, _ in links:
        lines += ["[[links]]", f'name = "{name}"', f"a = [{a[0]}, {a[1]}]",
                  f"c = [{c[0]}, {c[1]}]", f"m = {m}", f"I = {inertia}", f"q_min = {q_min}",
                  f"q_max = {q_max}", ""]
    return "\n".join(lines)


def write_machine(folder: Path, n: int) -> Path:
    path = folder / f"machine{n}.toml"
    path.write_text(machine_text(n))
    return path


def write_scenario(folder: Path, n: int, duration: float = 2.0) -> Path:
    """A short scenario on :func:`write_machine`'s ``n``-link machine: one move of joints
    2..n towards their targets and back, the bucket touching nothing."""
    machine = write_machine(folder, n)
    links = [LINKS[0], LINKS[1], *([LINKS[3]] if n == 3 else LINKS[2:n])]
    target = ", ".join(repr(link[8]) for link in links[1:])
    start = ", ".join(repr(link[7]) for link in links[1:])
    path = folder / f"scenario{n}.toml"
    path.write_text(
        f'machine = "{machine.name}"\nduration = {duration}\nseed = 5\n\n'
        f"[start]\nq = [{start}]\n\n"
        f"[[timeline]]\nt_start = 0.2\nt_end = {duration / 2}\nq = [{target}]\n\n"
        f"[[timeline]]\nt_start = {duration / 2}\nt_end = {duration}\nq = [{start}]\n")
    return path


#: How each machine-file field scales with the machine's size: lengths by L, masses by M,
#: inertias, base and oil-column stiffness and damping by M·L² (the same modal frequencies
#: and damping ratios), relief torques by M·L (the same share of the machine's own weight's
#: torque), the bucket's capacity by L³; angles, rates and lags are kept.
_BY_LENGTH = {"a", "c", "point", "track_length", "track_centre", "width"}
_BY_INERTIA = {"I", "k_b", "c_b", "stiffness", "damping"}


def _scaled(key: str, value, length: float, mass: float, ground: float):
    if isinstance(value, list):
        return [_scaled(key, v, length, mass, ground) for v in value]
    if not isinstance(value, float):
        return value
    factor = {"m": mass, "relief_torque": mass * length, "capacity": length ** 3}.get(key, 1.0)
    if key in _BY_LENGTH:
        factor = length
    if key in _BY_INERTIA:
        factor = mass * length ** 2 * (ground if key in ("k_b", "c_b") else 1.0)
    return value * factor


def _toml_value(value) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, str):
        return '"' + value.replace('"', '\\"') + '"'
    return repr(value)


def scaled_machine_text(length: float, mass: float, ground: float = 1.0,
                        name: str = "scaled machine") -> str:
    """The shipped machine scaled to another size (lengths × ``length``, masses × ``mass``,
    see :data:`_BY_LENGTH`), its ground ``ground`` times stiffer than the size alone gives: a
    machine of another class that is not in the repository."""
    source = tomllib.loads((MACHINES_DIR / "sk135sr5.toml").read_text())
    lines = [f"name = {_toml_value(name)}"]
    tables = []
    for key, value in source.items():
        if key == "name":
            continue
        if isinstance(value, dict):
            tables.append((f"[{key}]", value))
        elif isinstance(value, list) and value and isinstance(value[0], dict):
            tables += [("[[links]]", link) for link in value]
        else:
            lines.append(f"{key} = {_toml_value(_scaled(key, value, length, mass, ground))}")
    for header, table in tables:
        lines += ["", header]
        lines += [f"{k} = {_toml_value(_scaled(k, v, length, mass, ground))}"
                  for k, v in table.items()]
    return "\n".join(lines) + "\n"


def write_site_scenario(folder: Path, ground: float, scenario: str = "paper_cycle") -> Path:
    """A scenario (a shipped one's name, or a path: its machine is then looked up beside
    ``folder``'s copy) on a site whose ground under the tracks is ``ground`` times as stiff
    and as damped as its machine file's (the scenario's ``[base]`` table, which the scenario
    must not have yet)."""
    source = scenario_path(scenario).read_text(encoding="utf-8")
    base = load_scenario(scenario).machine.base
    assert "\n[base]" not in source
    path = folder / f"{Path(scenario).stem}_site_{ground:g}.toml"
    table = f"\n[base]\nk_b = {ground * base.k_b!r}\nc_b = {ground * base.c_b!r}\n"
    if "\n[driver]" in source:  # before the driver's table, where the shipped files keep it
        path.write_text(source.replace("\n[driver]", f"{table}\n[driver]", 1))
    else:
        path.write_text(source + table)
    return path
