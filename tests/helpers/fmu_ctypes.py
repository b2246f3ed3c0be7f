"""One FMU binary (FMI 2 or 3) driven through our own ctypes bindings, with no fmpy wrapper in
between (fmpy raises on an error status): for the tests of calls in every state and of forged
states."""

from __future__ import annotations

import ctypes
import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from fmpy.fmi2 import calloc, fmi2CallbackFunctions, free
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE as Alloc2
from fmpy.fmi2 import fmi2CallbackFreeMemoryTYPE as Free2
from fmpy.fmi2 import fmi2CallbackLoggerTYPE as Logger2
from fmpy.fmi3 import fmi3LogMessageCallback as Logger3

H = 0.005
FAIL_AT = 777.0  # the toy's step function fails on this force: the way into the Error state
VOID = ctypes.c_void_p
D = ctypes.c_double
Z = ctypes.c_size_t


@dataclass
class Api:
    """One FMU binary (FMI 2 or 3) through ctypes, with the toy's value references."""

    version: int
    dll: ctypes.CDLL
    token: bytes
    vr: dict[str, int]
    log: list[tuple[int, str]] = field(default_factory=list)
    keep: list = field(default_factory=list)

    def fn(self, name: str, restype=ctypes.c_int) -> Callable:
        function = getattr(self.dll, name)
        function.restype = restype
        return function

    def instantiate(self) -> VOID:
        if self.version == 2:
            return VOID(self.fn("fmi2Instantiate", VOID)(
                b"misuse", 1, self.token, b"", ctypes.byref(self.callbacks()), 0, 0))
        return VOID(self.fn("fmi3InstantiateCoSimulation", VOID)(
            b"misuse", self.token, b"", 0, 0, 0, 0, None, Z(0), None, self.logger3(), None))

    def callbacks(self) -> fmi2CallbackFunctions:
        def keep(_env, _name, status, _category, message):
            self.log.append((status, message.decode() if message else ""))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = Logger2(keep)
        callbacks.allocateMemory = Alloc2(calloc)
        callbacks.freeMemory = Free2(free)
        self.keep.append(callbacks)
        return callbacks

    def logger3(self) -> Logger3:
        def keep(_env, status, _category, message):
            self.log.append((status, message.decode() if message else ""))

        logger = Logger3(keep)
        self.keep.append(logger)
        return logger

    def call(self, name: str, *args) -> int:
        return self.fn(name)(*args)

    def prefix(self) -> str:
        return f"fmi{self.version}"

    def serialized(self, c: VOID) -> bytes:
        p = self.prefix()
        state = VOID()
        assert self.call(f"{p}GetFMUstate" if p == "fmi2" else "fmi3GetFMUState", c,
                         ctypes.byref(state)) == 0
        size = Z()
        names = ("SerializedFMUstateSize", "SerializeFMUstate", "FreeFMUstate") if p == "fmi2" \
            else ("SerializedFMUStateSize", "SerializeFMUState", "FreeFMUState")
        assert self.call(p + names[0], c, state, ctypes.byref(size)) == 0
        buffer = ctypes.create_string_buffer(size.value)
        assert self.call(p + names[1], c, state, buffer, size) == 0
        assert self.call(p + names[2], c, ctypes.byref(state)) == 0
        return buffer.raw

    def mode(self, c: VOID) -> int:
        return struct.unpack_from("<I", self.serialized(c), 44)[0]

    # the way from instantiation to each state
    def to_initialization(self, c: VOID) -> None:
        if self.version == 2:
            assert self.call("fmi2SetupExperiment", c, 0, D(0.0), D(0.0), 0, D(0.0)) == 0
            assert self.call("fmi2EnterInitializationMode", c) == 0
        else:
            assert self.call("fmi3EnterInitializationMode", c, 0, D(0.0), D(0.0), 0, D(0.0)) == 0

    def to_step(self, c: VOID) -> None:
        self.to_initialization(c)
        assert self.call(f"{self.prefix()}ExitInitializationMode", c) == 0

    def to_terminated(self, c: VOID) -> None:
        self.to_step(c)
        assert self.call(f"{self.prefix()}Terminate", c) == 0

    def to_error(self, c: VOID) -> None:
        self.to_step(c)
        self.set_force(c, FAIL_AT)
        assert self.do_step(c, 0.0) == 3
        assert "step function failed" in self.log[-1][1]

    def set_force(self, c: VOID, value: float) -> int:
        vr = (ctypes.c_uint32 * 1)(self.vr["force"])
        values = (D * 1)(value)
        if self.version == 2:
            return self.call("fmi2SetReal", c, vr, Z(1), values)
        return self.call("fmi3SetFloat64", c, vr, Z(1), values, Z(1))

    def do_step(self, c: VOID, t: float) -> int:
        if self.version == 2:
            return self.call("fmi2DoStep", c, D(t), D(H), 1)
        flags = [ctypes.c_bool() for _ in range(3)]
        last = D()
        return self.call("fmi3DoStep", c, D(t), D(H), True, *map(ctypes.byref, flags),
                         ctypes.byref(last))

    def outputs(self, c: VOID) -> list[float]:
        vr = (ctypes.c_uint32 * 2)(self.vr["pos"], self.vr["selected"])
        values = (D * 2)()
        if self.version == 2:
            assert self.call("fmi2GetReal", c, vr, Z(2), values) == 0
        else:
            assert self.call("fmi3GetFloat64", c, vr, Z(2), values, Z(2)) == 0
        return list(values)
