"""DOP853 (Dormand & Prince 8(5,3)) with dense output, compiled with numba.

The algorithm, coefficients and step-size control are those of SciPy's
``scipy.integrate.DOP853`` (Hairer, Nørsett & Wanner, "Solving ODEs I", §II.10; SciPy's
``dop853_coefficients`` tables are used as they are: ``numerics.tableaux``).  With the same tolerances and first
step a run here follows ``solve_ivp(method="DOP853")``: the error estimate is a cancelling
sum, summed here in loops and by ``np.dot`` in SciPy, so step sizes agree to ~1e-8 and the
solutions to within the tolerance (the test suite holds both).  Compiling the loop lets the
right-hand sides (16×16 geopotential, GOST density, attitude) run without Python overhead.

Every accepted step stores one *dense row*: [t_old, h, y_old (n), F (7 × n)], the
7th-degree continuous extension of DOP853, so any instant of a finished run can be
evaluated later (``numerics.dense.DenseSolution``; ``keep_dense=False`` keeps none).

``dop853_core_nb`` is resumable: it returns after a given number of accepted steps, or when
the row buffer is full, with the state, f = rhs(t, y) and the proposed next step, and a call
with that state continues bit for bit (no step is ever cut to a pause).  ``solve`` drives it in
chunks for progress reports, grows the row buffer (once, to the size the run extrapolates to)
and trims it in place at the end, and restarts it at known discontinuities of the right-hand
side (``segments``: GOST's day of the year changes at 0 h UTC).

Right-hand sides are selected at typing by the type of the parameters ``p`` (``_rhs``, an
intrinsic that calls the model's kernel directly: kernel_types.call_unpacked; numba cannot cache
a compiled function that takes another compiled function as an argument): a record of
``orbit.ORBIT_PARAMS`` with ``args`` = (gravity tables, S, GOST column), of
``attitude.ATTITUDE_PARAMS`` with (orbit rows, density, Sun table, work area); the step loop is
compiled once for each.
"""
from __future__ import annotations

import math
import time

import numba as nb
from numba.extending import intrinsic
import numpy as np

from workbench.dynamics.attitude import ATTITUDE_PARAMS, ATTITUDE_PARAMS_T, attitude_rhs_nb
from workbench.dynamics.orbit import ORBIT_PARAMS, ORBIT_PARAMS_T, orbit_rhs_nb
from workbench.numerics.dense import N_POLY, DenseSolution, dense_eval_row_nb as _dense_eval
from workbench.numerics.kernel_types import call_unpacked
from workbench.numerics.steps import (STATUS_FULL, STATUS_MAX_STEPS, STATUS_NONFINITE, STATUS_OK,  # noqa: F401
                                      STATUS_PAUSED, STATUS_STEP_TOO_SMALL, STATUS_TEXT, min_step_nb,
                                      step_end_nb)
from workbench.numerics.tableaux import (A, B, C, D, E3, E5, ERROR_EXPONENT, MAX_FACTOR, MIN_FACTOR,
                                         N_EXT, N_STAGES, SAFETY)


@intrinsic
def _rhs(typingctx, t, y, p, args, out):
    """The model's right-hand side, chosen by the type of p, called directly with args unpacked
    (kernel_types.call_unpacked: no compiled wrapper between the loop and the model)."""
    if p == ORBIT_PARAMS_T:
        return call_unpacked(typingctx, orbit_rhs_nb, t, y, p, args, out)
    if p == ATTITUDE_PARAMS_T:
        return call_unpacked(typingctx, attitude_rhs_nb, t, y, p, args, out)
    return None


def _rms(x):
    s = 0.0
    for v in x.tolist():   # summed in order, as the kernels sum (not numpy's pairwise sum)
        s += v * v
    return math.sqrt(s / x.size)


def _initial_step(t0, y0, f0, t_bound, max_step, rtol, atol, p, args):
    """SciPy's initial step (common.select_initial_step, order 7) for the model p, args.  Plain
    numpy around the one right-hand side it evaluates: it runs once per integration segment on
    6 or 12 numbers, and compiled it cost ~1.5 s of the first run's compilation."""
    scale = atol + np.abs(y0) * rtol
    d0 = _rms(y0 / scale)
    d1 = _rms(f0 / scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, abs(t_bound - t0))
    y1 = y0 + h0 * f0
    f1 = np.empty(y0.size)
    rhs(t0 + h0, y1, p, args, f1)
    d2 = _rms((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, abs(t_bound - t0), max_step)


@nb.njit(inline="always")   # inlined into dop853_core_nb's IR: no separate version per model to compile and link
def _stage(s, t, h, y, K, ytmp, p, args):
    """Runge–Kutta stage s: K[s] = f(t + c_s h, y + h Σ_q a_sq K[q])."""
    # q outer, j inner: contiguous rows of K; each ytmp[j] still sums q = 0, 1, … in order
    n = y.size
    for j in range(n):
        ytmp[j] = 0.0
    for q in range(s):
        a = A[s, q]
        Kq = K[q]
        for j in range(n):
            ytmp[j] += a * Kq[j]
    for j in range(n):
        ytmp[j] = y[j] + h * ytmp[j]
    _rhs(t + C[s] * h, ytmp, p, args, K[s])


@nb.njit(cache=True, nogil=True)  # nogil: other threads (figures, I/O, other runs) run meanwhile
def dop853_core_nb(t, y, f, h_abs, t_bound, rtol, atol, max_step, t_out, k_out, y_out,
                   p, args, rows, n_rows, store_rows, max_new_steps):
    """Advance (t, y) towards t_bound by at most ``max_new_steps`` accepted steps; resumable.

    y (the state) and f = rhs(t, y) are updated in place; h_abs is the proposed next step.
    Returns (status, t, h_abs, k_out, n_rows, n_steps, nfev): STATUS_OK once t = t_bound,
    STATUS_PAUSED after max_new_steps steps, STATUS_FULL when ``rows`` (store_rows = 1) has no
    room for the next step's row (nothing of that step done).  Calling again with the returned
    state continues exactly as if the run had not stopped: the same steps, bit for bit (no
    step is ever shortened to a pause).  store_rows = 0: only rows[0] is used (no history).
    y_out[k] is the state at t_out[k] (t_out sorted), filled for k_out <= k < returned k_out.
    """
    n = y.size
    nfev = 0
    n_steps = 0
    K = np.empty((N_EXT, n))
    y_new = np.empty(n)
    ytmp = np.empty(n)
    s5 = np.empty(n)
    s3 = np.empty(n)
    Dacc = np.empty((N_POLY - 3, n))
    while k_out < t_out.size and t_out[k_out] <= t:
        for j in range(n):
            y_out[k_out, j] = y[j]
        k_out += 1
    status = STATUS_OK
    while t < t_bound:
        if n_steps >= max_new_steps:
            status = STATUS_PAUSED
            break
        if store_rows != 0 and n_rows >= rows.shape[0]:
            status = STATUS_FULL
            break
        min_step = min_step_nb(t)
        h_abs = min(h_abs, max_step)
        h_abs = max(h_abs, min_step)
        rejected = False
        while True:
            if h_abs < min_step:
                status = STATUS_STEP_TOO_SMALL
                break
            t_new, h = step_end_nb(t, h_abs, t_bound)
            h_abs = abs(h)
            for j in range(n):   # elementwise: a row assignment compiles numba's shape-error message (~3 s)
                K[0, j] = f[j]
            for s in range(1, N_STAGES):
                _stage(s, t, h, y, K, ytmp, p, args)
            for j in range(n):
                y_new[j] = 0.0
            for q in range(N_STAGES):
                bq = B[q]
                Kq = K[q]
                for j in range(n):
                    y_new[j] += bq * Kq[j]
            for j in range(n):
                y_new[j] = y[j] + h * y_new[j]
            _rhs(t + h, y_new, p, args, K[N_STAGES])
            nfev += N_STAGES
            for j in range(n):
                s5[j] = 0.0
                s3[j] = 0.0
            for q in range(N_STAGES + 1):
                e5q = E5[q]
                e3q = E3[q]
                Kq = K[q]
                for j in range(n):
                    s5[j] += Kq[j] * e5q
                    s3[j] += Kq[j] * e3q
            e5 = 0.0
            e3 = 0.0
            for j in range(n):
                sc = atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol
                e5 += (s5[j] / sc) ** 2
                e3 += (s3[j] / sc) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h_abs * e5 / math.sqrt((e5 + 0.01 * e3) * n)
            if not math.isfinite(err):
                status = STATUS_NONFINITE
                break
            if err < 1.0:
                if err == 0.0:
                    factor = MAX_FACTOR
                else:
                    factor = min(MAX_FACTOR, SAFETY * err ** ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * err ** ERROR_EXPONENT)
            rejected = True
        if status != STATUS_OK:
            break
        # dense output: three extra stages, then SciPy's F coefficients
        for s in range(N_STAGES + 1, N_EXT):
            _stage(s, t, h, y, K, ytmp, p, args)
        nfev += N_EXT - N_STAGES - 1
        row = rows[n_rows if store_rows != 0 else 0]
        row[0] = t
        row[1] = h
        finite = True
        for i in range(N_POLY - 3):  # Σ_q D[i, q] K[q, j], q in order, rows of K contiguous
            for j in range(n):
                Dacc[i, j] = 0.0
            for q in range(N_EXT):
                d = D[i, q]
                Kq = K[q]
                for j in range(n):
                    Dacc[i, j] += d * Kq[j]
        for j in range(n):
            dy = y_new[j] - y[j]
            row[2 + j] = y[j]
            row[2 + n + j] = dy
            row[2 + 2 * n + j] = h * K[0, j] - dy
            row[2 + 3 * n + j] = 2.0 * dy - h * (K[N_STAGES, j] + K[0, j])
            for i in range(N_POLY - 3):
                row[2 + (4 + i) * n + j] = h * Dacc[i, j]
        for v in row:
            if not math.isfinite(v):
                finite = False
        if not finite:
            status = STATUS_NONFINITE
            break
        if store_rows != 0:
            n_rows += 1
        n_steps += 1
        while k_out < t_out.size and t_out[k_out] <= t_new:
            _dense_eval(row, n, t_out[k_out], y_out[k_out])
            k_out += 1
        t = t_new
        for j in range(n):
            y[j] = y_new[j]
            f[j] = K[N_STAGES, j]
    return status, t, h_abs, k_out, n_rows, n_steps, nfev


def rhs(t, y, p, args, out):
    """The model's right-hand side from Python (the first evaluation of each segment, the
    initial step): the model's own kernel, chosen by p's record as ``_rhs`` chooses it in the
    loop.  Not a compiled wrapper: that was one more copy of each right-hand side to compile
    (~1 s of a first run's compilation) for one call per segment."""
    if p.dtype == ORBIT_PARAMS:
        orbit_rhs_nb(t, y, p, args[0], args[1], args[2], out)
    elif p.dtype == ATTITUDE_PARAMS:
        attitude_rhs_nb(t, y, p, args[0], args[1], args[2], args[3], out)
    else:
        raise TypeError(f"p: a record of orbit.ORBIT_PARAMS or attitude.ATTITUDE_PARAMS, not {p.dtype}")


def _writable(a):
    """C-contiguous, writable float64: one array type for every call, so every kernel is
    compiled once (a read-only array is another numba type and another compilation)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    return a if a.flags.writeable else a.copy()


def kernel_args(arrays):
    """A model's arrays as the step loops take them: float arrays as ``_writable``, work
    areas (structured records, written by the right-hand side) as they are."""
    out = []
    for a in arrays:
        if isinstance(a, np.ndarray) and a.dtype.names is not None:
            if not (a.flags.c_contiguous and a.flags.writeable and a.ndim == 1):
                raise ValueError("a work area must be a writable one-dimensional C array of records")
            out.append(a)
        else:
            out.append(_writable(a))
    return tuple(out)


def _core_call(t, y, f, h_abs, t_bound, rtol, atol_v, max_step, t_out, k_out, y_out, p, args, rows,
               n_rows, keep_dense, todo):
    """dop853_core_nb's arguments, with the types of every call (warmup.py compiles the loop
    from these types in a helper process before the first run needs it)."""
    return (float(t), y, f, float(h_abs), float(t_bound), float(rtol), atol_v, float(max_step), t_out,
            int(k_out), y_out, p, args, rows, int(n_rows), 1 if keep_dense else 0, int(todo))


def example_signature(p, arrays):
    """numba types of dop853_core_nb's arguments in ``solve`` of the model ``p`` with
    ``arrays`` (stand-ins of the same types will do): what warmup.py compiles ahead."""
    import numba
    n = 1   # the types do not depend on the sizes
    args = kernel_args(arrays)
    y, f, atol_v, t_out = np.zeros(n), np.zeros(n), np.ones(n), np.zeros(1)
    rows, y_out = np.empty((1, 2 + n + N_POLY * n)), np.full((1, n), np.nan)
    return tuple(numba.typeof(a) for a in _core_call(0.0, y, f, 1.0, 1.0, 1e-9, atol_v, np.inf, t_out, 0,
                                                     y_out, p, args, rows, 0, True, 1))


PROGRESS_EVERY_S = 0.3  # wall time between progress calls


def solve(y0, t_out, p, arrays, *, t0=0.0, t_end=None, rtol=1e-12, atol=1e-9,
          max_step=np.inf, first_step=0.0, max_steps=10_000_000, segments=(), progress=None,
          keep_dense=True):
    """Run DOP853 for one model (p's type: see the module's docstring); returns (status, t_reached, y_out, n_out, DenseSolution, nfev).

    ``segments``: [(t_b, p_b), ...] with t0 < t_b < t_end increasing: from t_b on the model's
    parameters are p_b (a right-hand side that changes at known instants, e.g. GOST's day of
    the year at 0 h UTC).  The integration stops exactly at t_b and restarts there with f
    re-evaluated, keeping the step size it proposed; no step straddles a break.
    ``progress(t_done_s, t_end_s)``: called about every PROGRESS_EVERY_S of wall time (between
    chunks of steps; the chunks change nothing: the result is bit-identical to a run without
    progress).  An exception it raises (e.g. KeyboardInterrupt) propagates.
    ``keep_dense=False``: no dense rows are kept (DenseSolution None), output only at t_out.
    """
    y = _writable(y0).copy()
    t_out = _writable(t_out)
    if t_end is None:
        t_end = float(t_out[-1])
    t0, t_end = float(t0), float(t_end)
    n = y.size
    atol_v = np.broadcast_to(np.asarray(atol, dtype=np.float64), y.shape).copy()
    args = kernel_args(arrays)
    bounds = [float(tb) for tb, _ in segments] + [t_end]
    ps = [p] + [pb for _, pb in segments]
    width = 2 + n + N_POLY * n
    rows = np.empty((1024 if keep_dense else 1, width))
    y_out = np.full((t_out.size, n), np.nan)
    f = np.empty(n)
    rhs(t0, y, ps[0], args, f)
    nfev = 1
    t, k_out, n_rows, steps_done = t0, 0, 0, 0
    status = STATUS_OK
    if not np.all(np.isfinite(f)):
        status = STATUS_NONFINITE
        while k_out < t_out.size and t_out[k_out] <= t0:
            y_out[k_out] = y
            k_out += 1
    elif first_step > 0.0:
        h_abs = float(first_step)
    else:
        h_abs = float(_initial_step(t0, y, f, t_end, float(max_step), float(rtol), atol_v,
                                    ps[0], args))
        nfev += 1
    chunk = 256 if progress is not None else max_steps
    last_report = time.perf_counter()
    for j in range(len(bounds)):
        if status != STATUS_OK:
            break
        pj = ps[j]
        if j > 0:
            rhs(t, y, pj, args, f)
            nfev += 1
            if not np.all(np.isfinite(f)):
                status = STATUS_NONFINITE
                break
        while True:
            todo = min(chunk, max_steps - steps_done)
            if todo <= 0:
                status = STATUS_MAX_STEPS
                break
            w0 = time.perf_counter()
            status, t, h_abs, k_out, n_rows, n_steps, ne = dop853_core_nb(*_core_call(
                t, y, f, h_abs, bounds[j], rtol, atol_v, max_step, t_out, k_out, y_out, pj, args, rows,
                n_rows, keep_dense, todo))
            nfev += ne
            steps_done += n_steps
            if status == STATUS_FULL:
                # grow once to the size the run so far extrapolates to (+5 %), then by half
                frac = (t - t0) / (t_end - t0)
                need = int(n_rows / frac * 1.05) + 64 if frac > 0.02 else 0
                grown = np.empty((max(need, int(rows.shape[0] * 1.5)), width))
                grown[:n_rows] = rows[:n_rows]
                rows = grown
                continue
            if status == STATUS_PAUSED:
                now = time.perf_counter()
                if progress is not None:
                    per_step = max(now - w0, 1e-9) / max(n_steps, 1)
                    chunk = int(min(max(PROGRESS_EVERY_S / per_step, 64), 10_000_000))
                    if now - last_report >= 0.5 * PROGRESS_EVERY_S:
                        progress(t, t_end)
                        last_report = now
                continue
            break
        # a segment (a day of GOST's indices) shorter than a chunk ends without a pause: report
        # there too, or a run of many short segments shows nothing until its end
        if progress is not None and status == STATUS_OK and j + 1 < len(bounds):
            now = time.perf_counter()
            if now - last_report >= 0.5 * PROGRESS_EVERY_S:
                progress(t, t_end)
                last_report = now
    if progress is not None and status == STATUS_OK:
        progress(t, t_end)
    dense = None
    if keep_dense and n_rows:
        rows.resize((n_rows, width), refcheck=False)  # in place: no second copy alive
        dense = DenseSolution(rows, n)
    return int(status), float(t), y_out, int(k_out), dense, int(nfev)
