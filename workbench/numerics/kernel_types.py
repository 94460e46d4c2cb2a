"""numba types of the explicit kernel signatures.

The kernels that are also called from Python (tests, notebooks, the numpy wrappers) are
declared with explicit signatures: inputs as read-only C arrays (a writable array converts to
that type, a read-only one is accepted as it is), outputs writable.  Every caller then shares
one compiled version, and the test suite and the main job one cache (a read-only argument would
otherwise be another numba type and another compilation).  ``kernel(signature)`` compiles (or
loads from the cache) that one version when the kernel is first called, from Python or from
another kernel, not when its module is imported: a first run compiles only what it uses.

Inputs with names are numpy structured records (``numba.from_dtype``), read by field name in
a kernel (``p.xi_1_s``: a load at a fixed offset, as fast as the flat index vectors they
replaced; a named tuple of 33 floats, passed by value down every call, measured 8 % slower in
the attitude right-hand side).  Parameters: one ``np.record`` of float64 fields (``make``,
``replaced``: the kernels only read it); work areas: a one-dimensional array of records that
the kernel writes (``record_array`` for the signature).
"""
import operator

import numba as nb
import numpy as np
from numba import types as nt
from numba.core.compiler_lock import global_compiler_lock

F8 = nt.float64
I8 = nt.int64
RO1 = nt.Array(F8, 1, "C", readonly=True)
RO2 = nt.Array(F8, 2, "C", readonly=True)
RW1 = nt.Array(F8, 1, "C")
RW2 = nt.Array(F8, 2, "C")
RW3 = nt.Array(F8, 3, "C")


def param_dtype(*names):
    """The record of a kernel's parameters: one float64 field per name."""
    return np.dtype([(n, np.float64) for n in names], align=True)


def record_type(dtype):
    """numba type of one record of ``dtype`` (for explicit signatures)."""
    return nb.from_dtype(dtype)


def make(dtype, **fields):
    """A parameter record (``np.record``: ``p.name`` reads a field) with every field of ``dtype``."""
    missing = [n for n in dtype.names if n not in fields]
    extra = [n for n in fields if n not in dtype.names]
    if missing or extra:
        raise TypeError(f"parameter record: missing fields {missing}, unknown fields {extra}")
    rec = np.zeros(1, dtype).view(np.recarray)[0].copy()
    for k, v in fields.items():
        rec[k] = v
    return rec


def replaced(rec, **changes):
    """A copy of the parameter record ``rec`` with some fields changed."""
    unknown = [n for n in changes if n not in rec.dtype.names]
    if unknown:
        raise TypeError(f"parameter record: unknown fields {unknown}")
    out = rec.copy()
    for k, v in changes.items():
        out[k] = v
    return out


def record_array(dtype):
    """numba type of a one-dimensional C array of ``dtype`` records (a work area)."""
    return nt.Array(nb.from_dtype(dtype), 1, "C")


def kernel(signature, **options):
    """``numba.njit(signature, cache=True, **options)``, compiled at the first call instead of
    at import.

    Whatever argument types the first caller has, the declared signature is what is compiled;
    afterwards compilation is disabled, so other argument types convert to it (as with an
    explicit signature) and there is one version of the kernel."""
    def decorate(func):
        dispatcher = nb.njit(cache=True, **options)(func)
        compile_signature = dispatcher.compile

        def compile_declared(_requested):
            # under numba's compiler lock: a second thread that found no version when it
            # called gets the first thread's (disabled compilation would otherwise raise)
            with global_compiler_lock:
                existing = dispatcher.overloads.get(tuple(signature.args))
                if existing is not None:
                    return existing.entry_point
                entry = compile_signature(signature)
                dispatcher.disable_compile()
                return entry

        dispatcher.compile = compile_declared
        return dispatcher
    return decorate


def call_parts(typingctx, target, arg_types, parts):
    """(signature, codegen) of an ``@intrinsic`` over arguments of ``arg_types`` that calls the
    kernel ``target`` directly, with the arguments ``parts`` names: ``i`` (argument i), ``(i, k)``
    (element k of the tuple argument i) or ``(i, k, r)`` (record r of that element, an array of
    records).  The step loops call a model's right-hand side and Jacobian this way,
    picked at typing by the model's parameter record.  An ``@overload`` did it before, through
    compiled wrappers (a lambda unpacking the tuple; the Jacobian's choice) that linked,
    optimised and emitted the whole model once more for every loop: the whole compilation in one
    process takes 0.97x the CPU without them (19.9 against 20.6 s, five pairs), the runs are as
    fast and bit-identical (benchmarks/bench_speed.py, bench_identity.py)."""
    fnty = typingctx.resolve_value_type(target)
    row_sigs = {}

    def part_type(part):
        if isinstance(part, int):
            return arg_types[part]
        elem = arg_types[part[0]].types[part[1]]
        if len(part) == 2:
            return elem
        row_sigs[part] = typingctx.resolve_function_type(operator.getitem, (elem, nt.intp), {})
        return row_sigs[part].return_type

    given = tuple(part_type(part) for part in parts)
    inner = typingctx.resolve_function_type(fnty, given, {})
    if inner is None:
        return None

    def codegen(context, builder, sig, llargs):
        values = []
        for part in parts:
            if isinstance(part, int):
                values.append(llargs[part])
                continue
            v = builder.extract_value(llargs[part[0]], part[1])
            if len(part) == 3:
                v = context.get_function(operator.getitem, row_sigs[part])(
                    builder, [v, context.get_constant(nt.intp, part[2])])
            values.append(v)
        cast = [context.cast(builder, v, a, b) for v, a, b in zip(values, given, inner.args)]
        context.get_function(fnty, inner)(builder, cast)
        return context.get_dummy_value()

    return nt.void(*arg_types), codegen


def call_unpacked(typingctx, target, t, y, p, args, out):
    """``call_parts`` for ``target(t, y, p, *args, out)``: a model's right-hand side."""
    parts = (0, 1, 2, *((3, k) for k in range(len(args.types))), 4)
    return call_parts(typingctx, target, (t, y, p, args, out), parts)
