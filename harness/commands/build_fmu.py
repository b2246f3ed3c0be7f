"""``salient-seat build-fmu``: the co-simulation units as FMI 2.0 and FMI 3.0 FMUs in ``dist/``
(``<unit>.fmu`` and ``<unit>-fmi3.fmu``, from the same sources).

The only command that writes ``dist/``: each FMU is built in the build cache
(:func:`models.fmu.build.ensure_fmu`, which every other command uses) and copied out when the
copy there is not the same FMU (same GUID, a hash of every input).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from models.fmu.registry import UNITS

DEFAULT_OUT = Path("dist")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "build-fmu",
        help="build the co-simulation units (SalientSeat, ExcavatorPlant) as FMI 2.0 and 3.0 FMUs",
        description="Generate C from each unit's CasADi step function, compile it with the"
        " generic FMI layer and write <out>/<unit>.fmu (FMI 2.0) and <out>/<unit>-fmi3.fmu"
        " (FMI 3.0). An FMU whose inputs did not change is left as it is. Builds are kept in"
        " the user's cache folder (other commands use them from there and never write"
        " <out>); each FMU carries its generated sources in sources/.",
    )
    p.add_argument("--machine", type=Path, default=None,
                   help="machine file (TOML; default: the shipped SK135SR-5)")
    p.add_argument("--out", type=Path, default=DEFAULT_OUT,
                   help="folder for the .fmu files (default: dist in the current folder)")
    p.add_argument("--unit", action="append", choices=sorted(UNITS),
                   help="unit to build (repeatable; default: all)")
    p.add_argument("--fmi-version", type=int, action="append", dest="fmi_versions",
                   metavar="VERSION", help="FMI version to build, 2 or 3 (repeatable; default:"
                   " both)")
    p.add_argument("--force", action="store_true", help="rebuild even when current")
    p.add_argument("--bundle", action="store_true",
                   help="also write each unit's compatibility bundle (reference inputs and"
                   " results of the paper scenario, FMI cross-check format) to <out>/bundle/")
    p.set_defaults(func=run)


def check_destinations(out: Path, units: list[str], versions: list[int], bundle: bool) -> None:
    """Refuse, before anything is built, an ``--out`` that is not a folder one can write, an
    FMU's place in it taken by a folder, or a bundle folder that is a file."""
    from harness.publish import check_file_destination, check_folder_destination
    from models.fmu.build import fmu_filename

    check_folder_destination(out, "--out")
    for identifier in units:
        for fmi_version in versions:
            check_file_destination(out / fmu_filename(identifier, fmi_version), "--out")
    if bundle:
        check_folder_destination(out / "bundle", "--out")


def run(args: argparse.Namespace) -> int:
    from harness.errors import OptionError
    from harness.simulation.runner import fmi_version_of
    from models.fmu.build import (
        FMI_VERSIONS,
        WINDOWS_COMPILER,
        ensure_fmu,
        publish_fmu,
        windows_compiler,
    )
    from models.fmu.registry import unit_model
    from models.machine import DEFAULT_MACHINE, load_machine

    versions = [fmi_version_of("fmu", v) for v in args.fmi_versions or ()] or FMI_VERSIONS
    if args.bundle and 2 not in versions:
        raise OptionError("--bundle needs the FMI 2.0 FMUs (add --fmi-version 2)")
    units = args.unit or list(UNITS)
    check_destinations(args.out, units, versions, args.bundle)
    if windows_compiler() is None:
        print(f"note: {WINDOWS_COMPILER} not found, so the FMUs are built without their"
              " Windows binary (install Debian's gcc-mingw-w64-x86-64 to add it)")
    machine = load_machine(args.machine or DEFAULT_MACHINE)
    built = {}
    for identifier in units:
        model = unit_model(identifier, machine)
        built[identifier] = model
        for fmi_version in versions:
            cached = ensure_fmu(model, fmi_version, force=args.force)
            path, written = publish_fmu(cached, args.out)
            print(f"{path}: {'written' if written else 'up to date'}")
    if args.bundle:
        from harness.compat_bundle import write_bundles

        for folder in write_bundles(built, args.out, args.out / "bundle"):
            print(f"{folder}: compatibility bundle")
    return 0
