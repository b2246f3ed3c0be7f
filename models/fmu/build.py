"""The FMU exporter: a :class:`~models.fmu.step_model.StepModel` becomes an FMI 2.0 or FMI 3.0
co-simulation FMU, from the same generated C, the same generic layer and the same variable table.

One switch, ``fmi_version`` (2 or 3), selects the entry points (``fmi2_cosim.c`` or
``fmi3_cosim.c``), the FMI standard's type headers (taken at build time from the installed fmpy,
never committed), ``FMI_VERSION`` in ``model_config.h``, the modelDescription writer (3.0 adds
``sources/buildDescription.xml``), the binaries folder and the file name
(``dist/<identifier>.fmu`` or ``dist/<identifier>-fmi3.fmu``).

``build/<identifier>/`` (``build/<identifier>-fmi3/``) receives

- ``sources/<identifier>_casadi.inc``: the C that CasADi generates for ``<identifier>_init`` and
  ``<identifier>_step`` (never edited; included by ``model.c``, which gives it hidden symbol
  visibility and the few warning exceptions it needs);
- ``sources/model_config.h`` (identifier, GUID, the step semantics' constants of
  :mod:`models.fmu.model_description`, the "inputs held" flag, sizes, value references, work
  sizes, log categories) and ``sources/model_variables.h`` (the variable table and the ordered
  parameter pairs), both generated;
- the generic layer from ``fmu_src/`` and the FMI standard's headers (from fmpy);
- ``modelDescription.xml`` from the same variable table;
- ``documentation/index.html``: the run-time behaviour and the variable table;
- ``binaries/<platform>/<identifier>.so``, compiled with warnings as errors, and, where the
  mingw-w64 cross compiler is installed, ``binaries/<windows platform>/<identifier>.dll``
  (``win64`` in FMI 2.0, ``x86_64-windows`` in FMI 3.0), statically linked against the
  compiler's runtime so that it imports nothing but Windows' own DLLs;
- for FMI 3.0, ``terminalsAndIcons/terminalsAndIcons.xml`` and ``terminalsAndIcons/icon.png``
  (:mod:`models.fmu.terminals`); the FMI 2.0 FMU carries the same icon as ``model.png``.

and the zip of all that goes to ``dist/``, atomically. The GUID is derived from a
hash of every input (generated sources, fmu_src, variable table, compiler flags), so an FMU whose
GUID matches is current and is not rebuilt.

:func:`ensure_fmu` is what runs use: it builds into the user's build cache
(:func:`fmu_cache_dir`, one folder per GUID, so one per machine and configuration) and returns
the cached FMU, never touching ``dist/``; :func:`publish_fmu` copies a cached FMU to a folder
of the user's choice (``salient-seat build-fmu``).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import platform
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import casadi as ca

from models.fmu.model_description import (
    GRID_TOLERANCE,
    LOG_ALL,
    LOG_CATEGORIES,
    MAX_COMMUNICATION_STEP,
    TIME_TOLERANCE,
    build_description,
    documentation_html,
    model_description,
    model_description_3,
)
from models.fmu.step_model import StepModel, Variable
from models.fmu.terminals import (
    FMI2_ICON_FILE,
    ICON_FILE,
    TERMINALS_FILE,
    icon_png,
    terminals_xml,
)
from models.native import c_compiler, cache_dir, mark_used, prune_cache_at_exit

#: The generic, hand-written FMI layer.
FMU_SRC = Path(__file__).resolve().parents[2] / "fmu_src"

#: The FMI versions one source builds, by the single switch ``fmi_version``.
FMI_VERSIONS = (2, 3)

#: Version-independent files of the layer, copied into every FMU's sources/.
CORE_FILES = ("fmu_core.c", "fmu_core.h", "fmu_model.h")


@dataclass(frozen=True)
class FmiFlavour:
    """What the FMI version switch selects: entry points, standard headers, names, folders."""

    version: int
    entry_points: tuple[str, str]  # our .c and our declaration header, from fmu_src/
    standard_headers: tuple[str, ...]  # from fmpy's c-code folder, never committed
    platform: str  # binaries/<platform>/
    suffix: str  # dist/<identifier><suffix>.fmu
    windows_platform: str  # binaries/<windows_platform>/ of the cross-compiled DLL

    @property
    def layer_files(self) -> tuple[str, ...]:
        return (*self.entry_points, *CORE_FILES)

    @property
    def source_files(self) -> tuple[str, ...]:
        """Translation units, in the order modelDescription/buildDescription lists them."""
        return (self.entry_points[0], "fmu_core.c", "model.c")


FLAVOURS = {
    2: FmiFlavour(2, ("fmi2_cosim.c", "fmi2_entry_points.h"),
                  ("fmi2FunctionTypes.h", "fmi2TypesPlatform.h"), "linux64", "", "win64"),
    3: FmiFlavour(3, ("fmi3_cosim.c", "fmi3_entry_points.h"),
                  ("fmi3FunctionTypes.h", "fmi3PlatformTypes.h"), "x86_64-linux", "-fmi3",
                  "x86_64-windows"),
}

CFLAGS = ("-O2", "-fPIC", "-fvisibility=hidden", "-std=c99", "-Wall", "-Wextra", "-Werror")
LDFLAGS = ("-shared", "-Wl,--no-undefined")
LIBS = ("-lm",)

#: Warnings CasADi's generated C raises (unused work arguments and memory indices); silenced
#: for the generated code only, by pragmas around its #include in model.c.
CASADI_WARNINGS = ("-Wunused-parameter",)


#: The mingw-w64 cross compiler for the Windows x86-64 DLL (Debian: gcc-mingw-w64-x86-64).
WINDOWS_COMPILER = "x86_64-w64-mingw32-gcc"
#: The Linux flags but -fPIC and -fvisibility (a DLL exports only its __declspec(dllexport)
#: functions, so ELF visibility attributes mean nothing there and are ignored without a
#: warning); mingw's own C99 printf family (``%zu``), whose formats the Linux build checks.
WINDOWS_CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-Wno-attributes",
                  "-Wno-format", "-D__USE_MINGW_ANSI_STDIO=1")
#: Static libgcc and mingw runtime: the DLL imports only Windows' own DLLs.
WINDOWS_LDFLAGS = ("-shared", "-static", "-static-libgcc", "-Wl,--no-undefined")
#: The DLLs the Windows binary may import: Windows' own, present on every installation.
WINDOWS_SYSTEM_DLLS = ("KERNEL32.dll", "msvcrt.dll")


def flavour(fmi_version: int) -> FmiFlavour:
    """The build settings of FMI version ``fmi_version`` (2 or 3)."""
    if fmi_version not in FLAVOURS:
        raise ValueError(f"FMI version {fmi_version!r} is not built (choose from 2, 3)")
    return FLAVOURS[fmi_version]


def windows_compiler() -> str | None:
    """The mingw-w64 cross compiler on the PATH, or None (the FMU is then built without its
    Windows binary)."""
    return shutil.which(WINDOWS_COMPILER)


def standard_headers_dir() -> Path:
    """The FMI standard's C headers as the installed fmpy ships them (fmi2*.h, fmi3*.h)."""
    import fmpy

    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi3FunctionTypes.h").is_file():
        raise RuntimeError(f"fmpy's FMI headers are missing from {folder}")
    return folder


def fmu_filename(identifier: str, fmi_version: int = 2) -> str:
    """``<identifier>.fmu`` (FMI 2.0) or ``<identifier>-fmi3.fmu`` (FMI 3.0)."""
    return f"{identifier}{flavour(fmi_version).suffix}.fmu"


_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


@dataclass(frozen=True)
class FmuFiles:
    """Everything of one FMU but its binary: relative path -> text (bytes for the icon), and
    the GUID."""

    identifier: str
    guid: str
    files: dict[str, str | bytes]


# ---------------------------------------------------------------------------------------------
# CasADi code


def _dense_function(function: ca.Function, name: str) -> ca.Function:
    """``function`` renamed, with dense column inputs and outputs (the C layer's layout)."""
    for i in range(function.n_in()):
        if function.size2_in(i) > 1:
            raise ValueError(f"{function.name()}: input {function.name_in(i)} is not a column")
    symbolic = ca.SX if function.is_a("SXFunction") else ca.MX
    inputs = [
        symbolic.sym(function.name_in(i), function.numel_in(i)) for i in range(function.n_in())
    ]
    outputs = function.call(inputs)
    return ca.Function(
        name,
        inputs,
        [ca.densify(ca.vec(o)) for o in outputs],
        function.name_in(),
        function.name_out(),
    )


def casadi_functions(model: StepModel) -> tuple[ca.Function, ca.Function]:
    """``<identifier>_init`` and ``<identifier>_step``, as the FMU's C calls them: where the
    model's step has branches, ``<identifier>_step`` is their switch, whose first input is the
    parameter that chooses (``MODEL_STEP_BRANCH_P``), so the C evaluates one branch only."""
    ident = model.identifier
    init = _dense_function(model.init, f"{ident}_init")
    if model.branches is None:
        return init, _dense_function(model.step, f"{ident}_step")
    dense = tuple(_dense_function(f, f"{ident}_step_{i}")
                  for i, f in enumerate(model.branches.functions))
    return init, replace(model.branches, functions=dense).switch(f"{ident}_step")


def casadi_source(model: StepModel, init: ca.Function, step: ca.Function) -> str:
    """The C CasADi generates for both functions (one file)."""
    name = f"{model.identifier}_casadi"
    options = {"with_header": False, "casadi_int": "long long int", "casadi_real": "double"}
    with tempfile.TemporaryDirectory() as tmp:
        generator = ca.CodeGenerator(f"{name}.c", options)
        generator.add(init)
        generator.add(step)
        generator.generate(tmp + os.sep)
        return (Path(tmp) / f"{name}.c").read_text()


# ---------------------------------------------------------------------------------------------
# Generated headers


def c_name(name: str) -> str:
    """A C identifier for a variable name: ``tau_ex[1]`` -> ``tau_ex_1``."""
    return re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9_]", "_", name)).strip("_")


def _c_number(value: float) -> str:
    if value == float("inf"):
        return "FMU_INF"
    if value == float("-inf"):
        return "-FMU_INF"
    return float(value).hex()


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _generated_note(model: StepModel) -> str:
    return f"/* Generated by models/fmu/build.py for {model.identifier}. Do not edit. */\n"


def _log_lines() -> list[str]:
    """The log categories as C: a bit and a name per category, the sets on after instantiation
    (loggingOn true / false), and every name in bit order (models.fmu.model_description)."""
    lines = ["/* Log categories (bit, name), in the order of their bits */"]
    for bit, category in enumerate(LOG_CATEGORIES):
        lines += [f"#define {category.macro} (1u << {bit})",
                  f"#define {category.macro}_NAME {_c_string(category.name)}"]

    def mask(categories) -> str:
        return " | ".join(c.macro for c in categories) or "0u"

    names = ", ".join(_c_string(c.name) for c in LOG_CATEGORIES)
    known = ", ".join([c.name for c in LOG_CATEGORIES] + [LOG_ALL[0]])
    on = mask(c for c in LOG_CATEGORIES if c.with_logging_on)
    off = mask(c for c in LOG_CATEGORIES if c.with_logging_off)
    lines += [
        f"#define FMU_LOG_ALL ((1u << {len(LOG_CATEGORIES)}) - 1u)",
        f"#define FMU_LOG_ALL_NAME {_c_string(LOG_ALL[0])}",
        f"#define FMU_LOG_WITH_LOGGING_ON ({on})",
        f"#define FMU_LOG_WITH_LOGGING_OFF ({off})",
        f"#define FMU_LOG_NAMES {names}",
        f"#define FMU_LOG_KNOWN {_c_string(known)}",
    ]
    return lines


def model_config(model: StepModel, init: ca.Function, step: ca.Function,
                 fmi_version: int = 2) -> str:
    """``model_config.h``: identifier, GUID, FMI version, step semantics, sizes, work sizes,
    value references, log categories."""
    ident = model.identifier
    sizes = {
        "X": model.n_x,
        "C": model.n_c,
        "U": len(model.inputs),
        "P": len(model.parameters),
        "Y": len(model.outputs),
        "VARIABLES": len(model.variables),
    }
    work = {
        "ARG": max(init.sz_arg(), step.sz_arg()),
        "RES": max(init.sz_res(), step.sz_res()),
        "IW": max(init.sz_iw(), step.sz_iw()),
        "W": max(init.sz_w(), step.sz_w()),
    }
    lines = [
        _generated_note(model).rstrip(),
        "#ifndef MODEL_CONFIG_H",
        "#define MODEL_CONFIG_H",
        "",
        f"#define FMI_VERSION {fmi_version}",
        f'#define MODEL_IDENTIFIER "{ident}"',
        f'#define MODEL_GUID "{_GUID_PLACEHOLDER}"',
        f"#define MODEL_SYMBOL(name) {ident}_##name",
        f"#define MODEL_STEP_SIZE {float(model.step_size).hex()} /* {model.step_size!r} s */",
        "/* Step semantics (models/fmu/model_description.py) */",
        f"#define MODEL_GRID_TOLERANCE {GRID_TOLERANCE.hex()} /* {GRID_TOLERANCE:g} of a step */",
        f"#define MODEL_TIME_TOLERANCE {TIME_TOLERANCE.hex()} /* {TIME_TOLERANCE:g} of |t| */",
        f"#define MODEL_MAX_STEP_SIZE {MAX_COMMUNICATION_STEP.hex()}"
        f" /* {MAX_COMMUNICATION_STEP:g} s */",
        "/* Index in x of the 'inputs held' flag (-1: none) */",
        f"#define MODEL_HELD_FLAG {-1 if model.held_input_flag is None else model.held_input_flag}",
        "/* Index in p of the Boolean parameter that chooses the step's branch, the step's first",
        "   input (-1: the step has one branch) */",
        f"#define MODEL_STEP_BRANCH_P {_branch_index(model)}",
        "",
        *(f"#define MODEL_N_{key} {value}" for key, value in sizes.items()),
        f"#define MODEL_N_ORDERED {len(model.ordered)}",
        "",
        "/* CasADi work arrays of init and step (checked against *_work on instantiation) */",
        *(f"#define MODEL_SZ_{key} {value}" for key, value in work.items()),
        "",
    ]
    for which in ("INIT", "STEP"):
        base = f"{ident}_{which.lower()}"
        lines += [
            f"#define MODEL_{which} {base}",
            f"#define MODEL_{which}_WORK {base}_work",
            f"#define MODEL_{which}_CHECKOUT {base}_checkout",
            f"#define MODEL_{which}_RELEASE {base}_release",
        ]
    lines += ["", "/* Value references; FMI 3.0 adds 'time' (independent) after the table */",
              f"#define MODEL_VR_TIME {len(model.variables)}u"]
    seen: dict[str, str] = {}
    for vr, v in enumerate(model.variables):
        macro = f"VR_{c_name(v.name)}"
        if macro in seen:
            raise ValueError(f"{ident}: '{v.name}' and '{seen[macro]}' both map to {macro}")
        seen[macro] = v.name
        lines.append(f"#define {macro} {vr}u /* {v.causality} {v.name} */")
    lines += ["", *_log_lines(), "", "#endif", ""]
    return "\n".join(lines)


def _branch_index(model: StepModel) -> int:
    if model.branches is None:
        return -1
    return [v.name for v in model.parameters].index(model.branches.parameter)


_CAUSALITY = {"parameter": "FMU_PARAMETER", "input": "FMU_INPUT", "output": "FMU_OUTPUT"}
_VARIABILITY = {
    "fixed": "FMU_FIXED",
    "tunable": "FMU_TUNABLE",
    "continuous": "FMU_CONTINUOUS",
    "discrete": "FMU_DISCRETE",
}
_TYPE = {"Real": "FMU_REAL", "Integer": "FMU_INTEGER", "Boolean": "FMU_BOOLEAN"}


def _row(v: Variable, index: int) -> str:
    start = 0.0 if v.start is None else v.start
    low = -float("inf") if v.min is None else v.min
    high = float("inf") if v.max is None else v.max
    fields = [
        _c_string(v.name),
        _CAUSALITY[v.causality],
        _VARIABILITY[v.resolved_variability],
        _TYPE[v.type],
        f"{index}u",
        _c_number(start),
        _c_number(low),
        _c_number(high),
    ]
    return "    {" + ", ".join(fields) + "},"


def model_variables(model: StepModel) -> str:
    """``model_variables.h``: the variable table, parameters then inputs then outputs, and the
    ordered parameter pairs by value reference."""
    rows = []
    for group in (model.parameters, model.inputs, model.outputs):
        rows += [_row(v, i) for i, v in enumerate(group)]
    vr = {v.name: i for i, v in enumerate(model.variables)}
    pairs = [f"    {{{vr[pair.low]}u, {vr[pair.high]}u, {int(pair.equal)}u}},"
             f" /* {pair.low} {'<=' if pair.equal else '<'} {pair.high} */"
             for pair in model.ordered] or ["    {0u, 0u, 0u}, /* none */"]
    return "\n".join(
        [
            _generated_note(model).rstrip(),
            "/* The variable table; a variable's value reference is its row.",
            " * name, causality, variability, type, index in p/u/y, start, min, max */",
            "static const fmu_variable model_variables[MODEL_N_VARIABLES] = {",
            *rows,
            "};",
            "",
            "/* Parameter pairs (lower, upper, equal) by value reference: lower < upper must hold,",
            " * or lower <= upper where equal is 1 */",
            "static const unsigned model_ordered[FMU_LEN(MODEL_N_ORDERED)][3] = {",
            *pairs,
            "};",
            "",
        ]
    )


def model_unit(model: StepModel) -> str:
    """``model.c``: CasADi's code with hidden symbols (whatever the compiler flags: fmpy's
    rebuild uses none) and its scoped warning exceptions."""
    ignored = "\n".join(f'#pragma GCC diagnostic ignored "{w}"' for w in CASADI_WARNINGS)
    return (
        _generated_note(model)
        + '#include "fmu_model.h"\n\n'
        + "/* System headers first: they must not fall under the visibility pragma below. */\n"
        + "".join(f"#include <{h}>\n" for h in ("float.h", "limits.h", "math.h", "stdio.h",
                                                 "stdlib.h", "string.h"))
        + "\n#define CASADI_SYMBOL_EXPORT FMU_HIDDEN\n\n"
        + "#if defined(__GNUC__) || defined(__clang__)\n"
        + "#pragma GCC visibility push(hidden)\n#pragma GCC diagnostic push\n"
        + ignored
        + "\n#endif\n"
        + f'#include "{model.identifier}_casadi.inc"\n'
        + "#if defined(__GNUC__) || defined(__clang__)\n"
        + "#pragma GCC diagnostic pop\n#pragma GCC visibility pop\n#endif\n"
    )


# ---------------------------------------------------------------------------------------------
# The FMU's files


def _check_table(model: StepModel) -> None:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", model.identifier):
        raise ValueError(f"'{model.identifier}' is not a valid C identifier / model identifier")
    if not model.step_size > 0:
        raise ValueError(f"{model.identifier}: step_size must be positive")
    for v in model.parameters:
        if v.start is None:
            raise ValueError(f"{model.identifier}: parameter '{v.name}' has no start value")
    for v in model.variables:
        if v.causality == "output" and v.variability in ("fixed", "tunable"):
            raise ValueError(f"{model.identifier}: output '{v.name}' cannot be {v.variability}")
        if v.causality == "parameter" and v.resolved_variability not in ("fixed", "tunable"):
            raise ValueError(f"{model.identifier}: parameter '{v.name}' must be fixed or tunable")


def _generation_tool() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        ours = version("salient-seat")
    except PackageNotFoundError:
        ours = "unknown"
    return f"salient-seat {ours} (models/fmu/build.py, CasADi {ca.__version__})"


def fmu_files(model: StepModel, fmi_version: int = 2) -> FmuFiles:
    """Generate every file of the FMU but the binary; the GUID hashes all of them."""
    _check_table(model)
    kind = flavour(fmi_version)
    init, step = casadi_functions(model)
    files = {
        f"sources/{model.identifier}_casadi.inc": casadi_source(model, init, step),
        "sources/model_config.h": model_config(model, init, step, fmi_version),
        "sources/model_variables.h": model_variables(model),
        "sources/model.c": model_unit(model),
    }
    for name in kind.layer_files:
        files[f"sources/{name}"] = (FMU_SRC / name).read_text()
    headers = standard_headers_dir()
    for name in kind.standard_headers:
        files[f"sources/{name}"] = (headers / name).read_text()
    files["documentation/index.html"] = documentation_html(model, fmi_version)
    if fmi_version == 3:
        files["modelDescription.xml"] = model_description_3(
            model, _GUID_PLACEHOLDER, _generation_tool())
        files["sources/buildDescription.xml"] = build_description(model, kind.source_files)
    else:
        files["modelDescription.xml"] = model_description(
            model, _GUID_PLACEHOLDER, kind.source_files, _generation_tool())
    files.update(picture_files(model, fmi_version))
    digest = hashlib.sha256()
    for name in sorted(files):
        content = files[name]
        data = content if isinstance(content, bytes) else content.encode()
        digest.update(name.encode() + b"\0" + data + b"\0")
    digest.update(" ".join(CFLAGS + LDFLAGS + LIBS + CASADI_WARNINGS).encode())
    if windows_compiler():
        digest.update(" ".join((kind.windows_platform, *WINDOWS_CFLAGS, *WINDOWS_LDFLAGS)).encode())
    guid = "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"
    files = {name: text if isinstance(text, bytes) else text.replace(_GUID_PLACEHOLDER, guid)
             for name, text in files.items()}
    return FmuFiles(model.identifier, guid, files)


def picture_files(model: StepModel, fmi_version: int) -> dict[str, str | bytes]:
    """The icon (FMI 2.0 ``model.png``, FMI 3.0 ``terminalsAndIcons/icon.png``) and, in FMI
    3.0, ``terminalsAndIcons/terminalsAndIcons.xml`` when the model has terminals."""
    if fmi_version == 2:
        return {FMI2_ICON_FILE: icon_png(model)}
    files: dict[str, str | bytes] = {ICON_FILE: icon_png(model)}
    if model.terminals:
        files[TERMINALS_FILE] = terminals_xml(model)
    return files


def fmu_guid(path: Path) -> str | None:
    """The GUID recorded in an FMU file, or None if it is missing or unreadable."""
    try:
        with zipfile.ZipFile(path) as archive:
            text = archive.read("modelDescription.xml").decode()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    match = re.search(r'\b(?:guid|instantiationToken)="([^"]+)"', text)
    return match.group(1) if match else None


# ---------------------------------------------------------------------------------------------
# Building


@dataclass(frozen=True)
class Toolchain:
    """A compiler and its flags for one platform's shared library."""

    compiler: str
    cflags: tuple[str, ...]
    ldflags: tuple[str, ...]
    libs: tuple[str, ...]


def windows_toolchain() -> Toolchain | None:
    """The mingw-w64 cross toolchain for the Windows x86-64 DLL, or None when not installed."""
    compiler = windows_compiler()
    if compiler is None:
        return None
    return Toolchain(compiler, WINDOWS_CFLAGS, WINDOWS_LDFLAGS, LIBS)


def compile_binary(source_dir: Path, target: Path, work_dir: Path,
                   source_files: tuple[str, ...],
                   toolchain: Toolchain | None = None) -> None:
    """Compile ``source_files`` of ``source_dir`` into the shared library ``target`` (with the
    host's C compiler, or ``toolchain``)."""
    if toolchain is None:
        compiler = c_compiler()
        if compiler is None:
            raise RuntimeError("no C compiler found (set CC or install gcc)")
        toolchain = Toolchain(compiler, CFLAGS, LDFLAGS, LIBS)
    compiler = toolchain.compiler
    work_dir.mkdir(parents=True, exist_ok=True)

    def compile_one(name: str) -> Path:
        obj = work_dir / (Path(name).stem + ".o")
        command = [compiler, *toolchain.cflags, "-I", str(source_dir), "-c",
                   str(source_dir / name)]
        run = subprocess.run([*command, "-o", str(obj)], capture_output=True, text=True)
        if run.returncode:
            raise RuntimeError(f"compiling {name} failed:\n{run.stderr}")
        return obj

    with ThreadPoolExecutor(max_workers=min(len(source_files), os.cpu_count() or 1)) as pool:
        objects = list(pool.map(compile_one, source_files))
    target.parent.mkdir(parents=True, exist_ok=True)
    partial = target.with_name(target.name + ".part")
    command = [compiler, *toolchain.ldflags, *map(str, objects), "-o", str(partial),
               *toolchain.libs]
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode:
        raise RuntimeError(f"linking {target.name} failed:\n{run.stderr}")
    os.replace(partial, target)


def write_zip(folder: Path, target: Path) -> None:
    """Zip ``folder``'s FMU content (deterministic entries) into ``target`` atomically."""
    target.parent.mkdir(parents=True, exist_ok=True)
    members = ["modelDescription.xml"]
    members += [FMI2_ICON_FILE] if (folder / FMI2_ICON_FILE).is_file() else []
    for sub in ("sources", "binaries", "documentation", "resources", "terminalsAndIcons"):
        members += sorted(
            str(p.relative_to(folder)) for p in (folder / sub).rglob("*") if p.is_file()
        ) if (folder / sub).is_dir() else []
    fd, partial = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for name in members:
                info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, (folder / name).read_bytes())
        os.chmod(partial, 0o644)
        os.replace(partial, target)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def _locked(path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _check_platform() -> None:
    if platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        raise RuntimeError(
            f"the FMU build makes {FLAVOURS[2].platform} binaries and needs a Linux x86-64 host,"
            f" not {platform.system()} {platform.machine()} (fmpy's compile can rebuild the"
            " source FMU there)"
        )


def _build(model: StepModel, plan: FmuFiles, kind: FmiFlavour, folder: Path,
           target: Path) -> None:
    """Write ``plan``'s files into ``folder``, compile the binary there, zip it to ``target``."""
    shutil.rmtree(folder, ignore_errors=True)
    for name, text in plan.files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)
    binary = folder / "binaries" / kind.platform / f"{model.identifier}.so"
    compile_binary(folder / "sources", binary, folder / "obj", kind.source_files)
    windows = windows_toolchain()
    if windows is not None:
        dll = folder / "binaries" / kind.windows_platform / f"{model.identifier}.dll"
        compile_binary(folder / "sources", dll, folder / "obj-windows", kind.source_files,
                       windows)
    write_zip(folder, target)


def build_fmu(
    model: StepModel,
    out_dir: Path | str = "dist",
    build_root: Path | str = "build",
    force: bool = False,
    fmi_version: int = 2,
) -> Path:
    """Build ``<out_dir>/<identifier>.fmu`` (FMI 2.0) or ``<identifier>-fmi3.fmu`` (FMI 3.0)
    unless it is already current; return its path."""
    out_dir, build_root = Path(out_dir), Path(build_root)
    kind = flavour(fmi_version)
    target = out_dir / fmu_filename(model.identifier, fmi_version)
    plan = fmu_files(model, fmi_version)
    if not force and fmu_guid(target) == plan.guid:
        return target
    _check_platform()
    folder = build_root / f"{model.identifier}{kind.suffix}"
    with _locked(build_root / f".{folder.name}.lock"):
        if not force and fmu_guid(target) == plan.guid:
            return target
        _build(model, plan, kind, folder, target)
    return target


def fmu_cache_dir() -> Path:
    """The build cache of FMUs: ``fmus/<GUID>/<file>.fmu`` under the user's cache folder
    (:func:`models.native.cache_dir`, ``$SALIENT_SEAT_CACHE`` to move it)."""
    return cache_dir() / "fmus"


def ensure_fmu(model: StepModel, fmi_version: int = 2, force: bool = False) -> Path:
    """The FMU of ``model`` (FMI ``fmi_version``) in the build cache, built there when missing
    (or when ``force``); its folder is named by the FMU's GUID, a hash of every input, so a
    cached FMU is always current and FMUs of different machines never replace each other."""
    kind = flavour(fmi_version)
    plan = fmu_files(model, fmi_version)
    folder = fmu_cache_dir() / plan.guid.strip("{}")
    target = folder / fmu_filename(model.identifier, fmi_version)
    if not force and fmu_guid(target) == plan.guid:
        mark_used(folder)
        return target
    _check_platform()
    with _locked(folder / ".lock"):
        if force or fmu_guid(target) != plan.guid:
            with tempfile.TemporaryDirectory(prefix=".build-", dir=folder) as work:
                _build(model, plan, kind, Path(work) / "fmu", target)
    mark_used(folder)
    prune_cache_at_exit()
    return target


def publish_fmu(fmu: Path, out_dir: Path | str) -> tuple[Path, bool]:
    """Copy ``fmu`` into ``out_dir`` (atomically) unless the copy there has its GUID already;
    returns the copy's path and whether it was written."""
    target = Path(out_dir) / fmu.name
    existing = fmu_guid(target)
    if existing is not None and existing == fmu_guid(fmu):
        return target, False
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, partial = tempfile.mkstemp(prefix=f".{target.name}.", dir=target.parent)
    os.close(fd)
    try:
        shutil.copyfile(fmu, partial)
        os.chmod(partial, 0o644)
        os.replace(partial, target)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise
    return target, True
