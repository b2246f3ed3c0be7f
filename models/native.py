"""In-process compiled evaluation of CasADi functions: generate C once, build it, call it on numpy.

CasADi's virtual machine interprets an expression graph, and moving large results through its
``DM`` type costs more than the arithmetic. For work in Python the same function is generated as
C, compiled, and called through ``ctypes`` on numpy memory directly: a C-ordered (N, k) numpy
array *is* CasADi's column-major (k, N) matrix. Three shapes of work:

- :class:`BatchEvaluator`: N independent samples (a serial ``map`` over a fixed chunk);
- :class:`SequentialEvaluator`: a step function run forward in time (``mapaccum`` over a chunk
  of steps, the state carried from chunk to chunk; a 40 s record at 200 Hz is 40 calls);
- :class:`StepRunner`: one step at a time, for a closed loop that needs each output.

The generated source is keyed by its own hash, so a stale library is never loaded. Without a C
compiler the interpreted function is used instead: the same numbers, only slower.
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from models.cache_policy import cache_keep_days
from models.errors import UserError

#: Samples per call of the generated batch function.
CHUNK = 256


def cache_dir() -> Path:
    """Where compiled libraries live: ``$SALIENT_SEAT_CACHE`` (a folder, or a place one can be
    made) or the user's cache folder."""
    root = os.environ.get("SALIENT_SEAT_CACHE")
    if root:
        taken = next((p for p in (Path(root), *Path(root).parents)
                      if p.exists() and not p.is_dir()), None)
        if taken is not None:
            raise UserError(f"SALIENT_SEAT_CACHE={root}: {taken} is a file; expected a folder"
                            " (an existing one or a new name) for the build cache")
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "salient-seat"


def mark_used(entry: Path) -> None:
    """Record that a cache entry (a file, or an FMU's folder) was used now: its modification
    time, which :func:`prune_cache` goes by."""
    with contextlib.suppress(OSError):
        os.utime(entry)


def _cache_entries(root: Path) -> list[Path]:
    libraries = [p for p in root.glob("*.so") if p.is_file()]
    fmus = root / "fmus"
    folders = [p for p in fmus.iterdir() if p.is_dir()] if fmus.is_dir() else []
    return libraries + folders


_prune_at_exit = False


def prune_cache_at_exit() -> None:
    """Prune the cache (:func:`prune_cache`) when this process ends, once, so every entry it
    used has been marked first and none it still needs is removed and built again."""
    global _prune_at_exit
    if not _prune_at_exit:
        _prune_at_exit = True
        atexit.register(prune_cache)


def prune_cache(now: float | None = None) -> list[Path]:
    """Remove the compiled libraries and FMU folders of the cache not used for
    :func:`cache_keep_days` (what a changed machine or source left behind); returns them. An
    entry another process removes first, or cannot be removed, is left."""
    days = cache_keep_days()
    if days == 0.0:
        return []
    limit = (time.time() if now is None else now) - days * 86400.0
    removed = []
    for entry in _cache_entries(cache_dir()):
        try:
            if entry.stat().st_mtime >= limit:
                continue
            if entry.is_dir():
                shutil.rmtree(entry)
            else:
                entry.unlink()
        except OSError:
            continue
        removed.append(entry)
    return removed


def c_compiler() -> str | None:
    """The C compiler to use (``$CC`` or the first of cc, gcc, clang on the PATH)."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def generated_source(function: ca.Function) -> str:
    """C source of ``function`` as CasADi generates it (no main, no header)."""
    with tempfile.TemporaryDirectory() as tmp:
        generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
        generator.add(function)
        generator.generate(tmp + os.sep)
        return (Path(tmp) / f"{function.name()}.c").read_text()


def shared_library(function: ca.Function) -> Path:
    """Build (once, cached by source hash) a shared library exporting ``function``."""
    compiler = c_compiler()
    if compiler is None:
        raise RuntimeError("no C compiler found (set CC or install gcc)")
    source = generated_source(function)
    digest = hashlib.sha256(source.encode()).hexdigest()[:20]
    target = cache_dir() / f"{function.name()}-{digest}.so"
    if target.exists():
        mark_used(target)
    else:
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
            c_file = Path(tmp) / f"{function.name()}.c"
            c_file.write_text(source)
            lib = Path(tmp) / target.name
            subprocess.run(
                [compiler, "-O2", "-shared", "-fPIC", str(c_file), "-o", str(lib)],
                check=True,
                capture_output=True,
            )
            os.replace(lib, target)
        prune_cache_at_exit()
    return target


class BatchEvaluator:
    """Evaluate a column-vector CasADi function on N samples at once.

    Inputs listed in ``shared`` are the same for every sample (a parameter vector); the others
    are given as (N, size) arrays. Outputs come back as (N, size) arrays.
    """

    def __init__(self, function: ca.Function, shared: tuple[int, ...] = ()) -> None:
        for i in range(function.n_in()):
            if function.size2_in(i) != 1 or not function.sparsity_in(i).is_dense():
                raise ValueError(f"{function.name()}: input {i} must be a dense column")
        self.function = function
        self.shared = shared
        self.in_sizes = [function.numel_in(i) for i in range(function.n_in())]
        self.out_sizes = [function.numel_out(i) for i in range(function.n_out())]
        self._compiled = CompiledFunction.build(self._chunk_function())

    def _chunk_function(self) -> ca.Function:
        f = self.function
        inputs, call_args = [], []
        for i, size in enumerate(self.in_sizes):
            if i in self.shared:
                sym = ca.MX.sym(f.name_in(i), size)
                call_args.append(ca.repmat(sym, 1, CHUNK))
            else:
                sym = ca.MX.sym(f.name_in(i), size, CHUNK)
                call_args.append(sym)
            inputs.append(sym)
        outputs = f.map(CHUNK, "serial")(*call_args)
        outputs = outputs if isinstance(outputs, list | tuple) else [outputs]
        return ca.Function(f"{f.name()}_batch", inputs, [ca.densify(o) for o in outputs])

    def __call__(self, *args: np.ndarray, threads: int = 1) -> list[np.ndarray]:
        arrays = []
        samples = None
        for i, (arg, size) in enumerate(zip(args, self.in_sizes, strict=True)):
            arr = np.asarray(arg, dtype=float)
            if i in self.shared:
                arrays.append(np.ascontiguousarray(arr.reshape(size)))
                continue
            arr = np.ascontiguousarray(arr.reshape(-1, size))
            if samples is None:
                samples = arr.shape[0]
            elif arr.shape[0] != samples:
                raise ValueError(f"input {i}: expected {samples} samples, got {arr.shape[0]}")
            arrays.append(arr)
        samples = samples or 1
        outputs = [np.empty((samples, size)) for size in self.out_sizes]
        if self._compiled is None:
            self._interpreted(arrays, outputs, samples)
            return outputs
        starts = list(range(0, samples, CHUNK))
        if threads > 1 and len(starts) > 1:
            with ThreadPoolExecutor(threads) as pool:
                list(pool.map(lambda s: self._chunk(arrays, outputs, s, samples), starts))
        else:
            for start in starts:
                self._chunk(arrays, outputs, start, samples)
        return outputs

    def _chunk(
        self, arrays: list[np.ndarray], outputs: list[np.ndarray], start: int, samples: int
    ) -> None:
        stop = min(start + CHUNK, samples)
        full = stop - start == CHUNK
        ins = []
        for i, arr in enumerate(arrays):
            if i in self.shared:
                ins.append(arr)
            elif full:
                ins.append(arr[start:stop])
            else:
                padded = np.zeros((CHUNK, arr.shape[1]))
                padded[: stop - start] = arr[start:stop]
                ins.append(padded)
        outs = [o[start:stop] if full else np.empty((CHUNK, o.shape[1])) for o in outputs]
        self._compiled.call(ins, outs)
        if not full:
            for o, tmp in zip(outputs, outs, strict=True):
                o[start:stop] = tmp[: stop - start]

    def _interpreted(
        self, arrays: list[np.ndarray], outputs: list[np.ndarray], samples: int
    ) -> None:
        mapped = self.function.map(samples, "serial")
        call = [a if i in self.shared else a.T for i, a in enumerate(arrays)]
        for o, value in zip(outputs, mapped(*call) if mapped.n_out() > 1 else [mapped(*call)],
                            strict=True):
            o[:] = np.asarray(ca.densify(value).full()).T


@cache
def batch_evaluator(function: ca.Function, shared: tuple[int, ...] = ()) -> BatchEvaluator:
    """A cached :class:`BatchEvaluator` for ``function``."""
    return BatchEvaluator(function, shared)


class StepRunner:
    """Run a ``step(x, u, p, c) -> (x_next, y)`` function from compiled C, one step or many.

    ``step`` for a single step (a closed loop that needs each output before the next input), and
    ``run`` for a whole input record (:class:`SequentialEvaluator`: a compiled
    ``mapaccum`` over chunks). State, parameters and constants live in the runner; ``reset``
    restores the initial state.
    """

    def __init__(self, step: ca.Function, x0: np.ndarray, p: np.ndarray, c: np.ndarray) -> None:
        self.step_function = step
        self.n_x, self.n_u = step.numel_in(0), step.numel_in(1)
        self.n_y = step.numel_out(1)
        self.x0 = np.array(x0, dtype=float).ravel()
        self.x = self.x0.copy()
        self.p = np.array(p, dtype=float).ravel()
        self.c = np.array(c, dtype=float).ravel()
        self._single = CompiledFunction.build(step)
        self._sequence = SequentialEvaluator(step)
        self._x_next = np.empty(self.n_x)
        self._y = np.empty(self.n_y)
        self._u = np.empty(self.n_u)
        if self._single is not None:
            self._single.bind([self.x, self._u, self.p, self.c], [self._x_next, self._y])

    def reset(self) -> None:
        self.x[:] = self.x0

    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one step with input ``u``; returns this step's ``y`` (a fresh array)."""
        if self._single is None:
            x_next, y = self.step_function(self.x, u, self.p, self.c)
            self.x[:] = np.asarray(x_next.full()).ravel()
            return np.asarray(y.full()).ravel()
        self._u[:] = u
        self._single.call_bound()
        self.x[:] = self._x_next
        return self._y.copy()

    def run(self, U: np.ndarray) -> np.ndarray:
        """Advance over the rows of ``U``; returns the (N, n_y) outputs."""
        x_end, Y = self._sequence(self.x, np.atleast_2d(U), self.p, self.c)
        self.x[:] = x_end
        return Y


class CompiledFunction:
    """A CasADi function compiled to C and called through ctypes on numpy buffers.

    ``call`` is thread-safe (work arrays per call); ``bind`` + ``call_bound`` reuse fixed
    buffers for the lowest per-call overhead in a single-threaded loop.
    """

    def __init__(self, lib: ctypes.CDLL, name: str) -> None:
        self._lib = lib
        self.name = name
        self._entry = getattr(lib, name)
        self._entry.restype = ctypes.c_int
        sizes = [ctypes.c_longlong() for _ in range(4)]
        getattr(lib, f"{name}_work")(*[ctypes.byref(s) for s in sizes])
        self._sizes = [s.value for s in sizes]
        self._dbl = ctypes.POINTER(ctypes.c_double)
        self._iw = self._int_work()
        self._w = self._real_work()

    @classmethod
    def build(cls, function: ca.Function) -> CompiledFunction | None:
        """Compile and load ``function``; None when no C compiler is available."""
        try:
            path = shared_library(function)
        except (RuntimeError, subprocess.CalledProcessError):
            return None
        return cls(ctypes.CDLL(str(path)), function.name())

    def _int_work(self):
        return (ctypes.c_longlong * max(self._sizes[2], 1))()

    def _real_work(self):
        return (ctypes.c_double * max(self._sizes[3], 1))()

    def _pointers(self, arrays: list[np.ndarray], slot: int):
        out = (self._dbl * max(self._sizes[slot], len(arrays)))()
        for i, a in enumerate(arrays):
            out[i] = a.ctypes.data_as(self._dbl)
        return out

    def call(self, inputs: list[np.ndarray], outputs: list[np.ndarray]) -> None:
        """Evaluate on C-contiguous float arrays (outputs written in place)."""
        status = self._entry(self._pointers(inputs, 0), self._pointers(outputs, 1),
                             self._int_work(), self._real_work(), 0)
        if status != 0:
            raise RuntimeError(f"{self.name}: evaluation failed")

    def bind(self, inputs: list[np.ndarray], outputs: list[np.ndarray]) -> None:
        """Point the argument slots at fixed buffers once, for :meth:`call_bound`."""
        self._bound = (self._pointers(inputs, 0), self._pointers(outputs, 1))

    def call_bound(self) -> None:
        if self._entry(self._bound[0], self._bound[1], self._iw, self._w, 0) != 0:
            raise RuntimeError(f"{self.name}: evaluation failed")


#: Steps per call of a generated recurrence (1 s at 200 Hz).
SEQUENCE_CHUNK = 200


class SequentialEvaluator:
    """Run ``step`` over N steps: ``(x_end, Y) = evaluator(x0, R, *shared)``, ``R`` (N, r)."""

    def __init__(self, step: ca.Function, chunk: int = SEQUENCE_CHUNK) -> None:
        if step.n_out() != 2:
            raise ValueError(f"{step.name()}: expected outputs (x_next, y)")
        self.step = step
        self.chunk = chunk
        self.nx = step.numel_in(0)
        self.nr = step.numel_in(1)
        self.ny = step.numel_out(1)
        self.shared_sizes = [step.numel_in(i) for i in range(2, step.n_in())]
        self.function = self._chunk_function()
        self._compiled = CompiledFunction.build(self.function)

    def _chunk_function(self) -> ca.Function:
        """``mapaccum`` of the step with an ``active`` flag per step: padded steps of the
        last, short chunk leave ``x`` as it is."""
        x1 = ca.MX.sym("x", self.nx)
        r1 = ca.MX.sym("r", self.nr + 1)
        shared1 = [ca.MX.sym(f"s{i}", size) for i, size in enumerate(self.shared_sizes)]
        # a step of MX calls (a switch of branches) is inlined, which spares copying x into
        # it and out of it on every step; an SX step stays one call
        inline = self.step.is_a("MXFunction")
        x_next, y1 = self.step.call([x1, r1[: self.nr], *shared1], inline, False)
        masked = ca.Function(f"{self.step.name()}_masked", [x1, r1, *shared1],
                             [ca.if_else(r1[self.nr] > 0.5, x_next, x1), y1])
        x = ca.MX.sym("x", self.nx)
        r = ca.MX.sym("r", self.nr + 1, self.chunk)
        shared = [ca.MX.sym(f"s{i}", size) for i, size in enumerate(self.shared_sizes)]
        run = masked.mapaccum(self.chunk)
        xs, ys = run(x, r, *[ca.repmat(s, 1, self.chunk) for s in shared])
        return ca.Function(f"{self.step.name()}_run", [x, r, *shared],
                           [xs[:, -1], ca.densify(ys)])

    @property
    def compiled(self) -> bool:
        return self._compiled is not None

    def __call__(self, x0: np.ndarray, r: np.ndarray, *shared: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        x = np.ascontiguousarray(np.asarray(x0, dtype=float).reshape(self.nx))
        r = np.asarray(r, dtype=float).reshape(-1, self.nr)
        shared_arrays = [np.ascontiguousarray(np.asarray(s, dtype=float).reshape(size))
                         for s, size in zip(shared, self.shared_sizes, strict=True)]
        steps = r.shape[0]
        y = np.empty((steps, self.ny))
        for start in range(0, steps, self.chunk):
            stop = min(start + self.chunk, steps)
            block = np.zeros((self.chunk, self.nr + 1))
            block[: stop - start, : self.nr] = r[start:stop]
            block[: stop - start, self.nr] = 1.0
            x, y_block = self._run(x, block, shared_arrays)
            y[start:stop] = y_block[: stop - start]
        return x, y

    def _run(self, x: np.ndarray, block: np.ndarray, shared: list[np.ndarray]
             ) -> tuple[np.ndarray, np.ndarray]:
        if self._compiled is None:
            x_next, y = self.function(x, block.T, *shared)
            return np.asarray(x_next).ravel(), np.asarray(y).T
        x_next = np.empty(self.nx)
        y = np.empty((self.chunk, self.ny))
        self._compiled.call([x, block, *shared], [x_next, y])
        return x_next, y
