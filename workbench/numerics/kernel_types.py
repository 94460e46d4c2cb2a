"""numba types of the explicit kernel signatures.

The kernels that are also called from Python (tests, notebooks, the numpy wrappers) are
declared with explicit signatures: inputs as read-only C arrays (a writable array converts to
that type, a read-only one is accepted as it is), outputs writable.  Every caller then shares
one compiled version, and the test suite and the main job one cache (a read-only argument would
otherwise be another numba type and another compilation).
"""
from numba import types as nt

F8 = nt.float64
I8 = nt.int64
RO1 = nt.Array(F8, 1, "C", readonly=True)
RO2 = nt.Array(F8, 2, "C", readonly=True)
RW1 = nt.Array(F8, 1, "C")
RW2 = nt.Array(F8, 2, "C")
