import ctypes
import os
import signal

from harness.case import Case
from harness.model import Model


class Swallow(Case):
    """A model whose building calls C code that calls back into Python while Ctrl-C arrives (as
    llvmlite calls back while numba compiles): ctypes prints the KeyboardInterrupt and drops it."""
    name = "swallow"
    params = {}
    t_end, h = 0.1, 0.01

    def build_model(self, p):
        libc = ctypes.CDLL(None)
        cmp_t = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))

        def cmp(a, b):
            os.kill(os.getpid(), signal.SIGINT)
            return a[0] - b[0]
        arr = (ctypes.c_int * 2)(2, 1)
        libc.qsort(arr, 2, ctypes.sizeof(ctypes.c_int), cmp_t(cmp))
        m = Model("swallow")
        x, = m.coordinates("x")
        m.add_body("b", 1.0, (x, 0))
        m.add_spring("s", x, 1.0)
        return m

    def initial_state(self, problem, p):
        return [0.1], [0.0]
