"""Time the paper's four runs (orbit + attitude + micro-acceleration b) and compare the attitude
integration with SciPy's DOP853 and, if it is installed, with Basilisk doing a similar job.

Run: python benchmarks/bench_attitude.py   (about 1.5 minutes: mostly Basilisk's 2-day runs and
     a cold-cache subprocess that recompiles numba, ~20 s)

1. ``simulate(preset(orbit, mode))`` for each of ``simulate.PAPER_RUNS``: best of N_REP after a
   warm-up call, and all four in a row (best of N_REP_ALL).  The time is split by reproducing
   what ``simulate`` does, step by step (``staged_simulate`` below, checked against
   ``simulate``): orbit propagation (the 1-rev propagation for c0, ``nominal_c0`` and the main
   ``trajectory.propagate``), the attitude integrator call (``integrator.solve``), output
   assembly (``simulate._assemble``: figure angles, H, Ḣ, b, DataFrame) and the rest (output
   times, initial attitude, kernel parameters).
2. The same attitude model through ``scipy.integrate.solve_ivp(method=DOP853)`` (a subclass of
   SciPy's DOP853 that only counts accepted steps), the same rtol, atol vector,
   orbit (``run.orbit`` and its dense rows), initial state and output times (t_eval); the
   right-hand side is the njit ``attitude.attitude_rhs_nb`` called from a Python wrapper.
   b at P from SciPy's states goes through the same ``simulate._assemble``.  One SciPy run per
   case (a few seconds); our time is the best-of-N integrator call from part 1.
3. Basilisk (optional; ``pip install bsk``): ``spacecraft`` hub with our mass and inertia
   diag(4500, 32000, 30000) kg m², three ``reactionWheelStateEffector`` wheels on the body
   axes (Honeywell HR16), ``GravityGradientEffector``, Earth point-mass gravity and, separately,
   EGM96 16x16 spherical harmonics (our coefficients written to a JPL-format file),
   ``simpleNav`` -> ``hillPoint`` (orbital-frame reference) -> ``attTrackingError`` ->
   ``mrpFeedback`` -> ``rwMotorTorque``; one task at 1 s (fixed-step RK4, Basilisk's default),
   2 days, spacecraft state recorded every 10 s.  Not the same model: no aerodynamic torque,
   no atmosphere, no Sun, no b; it is the nearest off-the-shelf job of the same size.  With
   spherical harmonics and no planet-orientation message Basilisk keeps the Earth
   inertially fixed (it warns); that changes the tesseral forces, not the cost.
4. First call of ``simulate(preset('I', 'solar'))`` in a fresh ``python -c`` process, with an
   empty numba cache (NUMBA_CACHE_DIR set to a new temporary directory) and with the cache
   warm, then a summary table.
"""
from __future__ import annotations

import math
import os
import tempfile
import time

import numpy as np
import scipy
from scipy.integrate import solve_ivp
from scipy.integrate._ivp.rk import DOP853

from workbench.dynamics import attitude as att
from workbench.dynamics import frames, integrator
from workbench.study import simulate as sim
from workbench.dynamics import trajectory as tr
from workbench.environment.sun import sun_unit_G
from _common import best_of, fresh_subprocess  # noqa: E402  (benchmarks/ is on sys.path)

N_REP = 5          # per paper run
N_REP_ALL = 3      # all four in a row
N_REP_BSK = 3
SCIPY_RUNS = (("I", "solar"), ("II", "orbital"))
DAY_S = 86400.0
BSK_DURATION_S = 2 * DAY_S




# --- part 1: simulate() split into its stages ------------------------------------------------

def staged_simulate(params):
    """``simulate.simulate`` step by step; returns (run, stage times, integrator inputs)."""
    tt = {}
    t0 = time.perf_counter()
    init = params.initial_state
    mu = tr.load_egm96(params.n_max).mu_m3_s2
    omega0 = sim._mean_motion(mu, np.array(init.r_G_m), np.array(init.v_G_m_s), frames.OMEGA_E_RAD_S)
    rev_s = 2 * math.pi / omega0
    duration = params.duration_s if params.duration_s is not None else rev_s + 2 * DAY_S
    t1 = time.perf_counter()
    c0 = params.c0_m2_kg
    if c0 is None:
        first = tr.propagate(init, min(rev_s, duration), 60.0, n_max=params.n_max,
                             indices=params.indices, rtol=1e-10)
        c0 = sim.nominal_c0(params, first)
    t2 = time.perf_counter()
    orbit = tr.propagate(init, duration, t_out=np.array([0.0, duration]), n_max=params.n_max,
                         c0_m2_kg=c0, indices=params.indices)
    t3 = time.perf_counter()
    t_out = sim.output_times(rev_s, duration, params.step_first_rev_s, params.step_after_s)
    s0 = sun_unit_G(init.epoch_utc, 0.0)
    B0 = sim.nominal_dcm_GB(params.mode, np.array(init.r_G_m), np.array(init.v_G_m_s), s0,
                            params.orbital_signs)
    y0 = np.r_[B0[0], B0[1], np.asarray(params.omega0_deg_s) * sim.DEG, np.zeros(3)]
    p = sim._kernel_params(params, orbit, omega0)
    gost_table = orbit.gost_table[None, :]
    atol = sim.attitude_atol(params.rtol, params.satellite.I1_kg_m2)
    t4 = time.perf_counter()
    segments = tr.day_segments(p, duration) if params.aero else ()
    status, t_reached, y, n_out, dense, nfev = integrator.solve(
        y0, t_out, p, sim.attitude_arrays(orbit, gost_table, p, duration),
        t_end=duration, rtol=params.rtol, atol=atol, segments=segments)
    t5 = time.perf_counter()
    assert status == integrator.STATUS_OK, integrator.STATUS_TEXT[status]
    run = sim._assemble(params, orbit, dense, t_out, y, p, gost_table, omega0, rev_s, c0, nfev)
    t6 = time.perf_counter()
    tt["c0 (1-rev orbit)"] = t2 - t1
    tt["orbit propagate"] = t3 - t2
    tt["attitude integrator"] = t5 - t4
    tt["output assembly"] = t6 - t5
    tt["other"] = (t1 - t0) + (t4 - t3)
    inputs = dict(y=y, y0=y0, t_out=t_out, p=p, gost_table=gost_table, atol=atol, duration=duration,
                  omega0=omega0, rev_s=rev_s, c0=c0)
    return run, tt, inputs


def time_stages(params, n):
    """Best of n for every stage separately (each stage's minimum over the n staged runs)."""
    best = None
    for _ in range(n):
        run, tt, inputs = staged_simulate(params)
        best = tt if best is None else {k: min(best[k], v) for k, v in tt.items()}
    return best, run, inputs


# --- part 2: the same attitude model through SciPy --------------------------------------------

_SOLVERS = []


class CountingDOP853(DOP853):
    """SciPy's DOP853, unchanged, counting accepted steps (and remembering the instance)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.n_accepted = 0
        self.step_ends = []
        _SOLVERS.append(self)

    def _step_impl(self):
        ok, msg = super()._step_impl()
        if ok:
            self.n_accepted += 1
            self.step_ends.append(self.t)
        return ok, msg


def scipy_attitude(params, run, inputs):
    """solve_ivp(DOP853) on attitude_rhs_nb with our tolerances, orbit and output times."""
    p = inputs["p"]
    rows = run.orbit.dense.rows
    gost_table = inputs["gost_table"]
    # attitude_rhs_nb's Sun table and work area (as simulate passes them); GOST's d stays
    # the epoch's here (simulate restarts at 0 h UTC with the next day's: a 0.3 % density step)
    _, _, sun, work = sim.attitude_arrays(run.orbit, gost_table, p, inputs["duration"])
    rhs = att.attitude_rhs_nb

    def fun(t, y):
        out = np.empty(att.N_STATE)
        rhs(t, y, p, rows, gost_table, sun, work, out)
        return out

    _SOLVERS.clear()
    t0 = time.perf_counter()
    sol = solve_ivp(fun, (0.0, inputs["duration"]), inputs["y0"], method=CountingDOP853,
                    t_eval=inputs["t_out"], rtol=params.rtol, atol=inputs["atol"])
    elapsed = time.perf_counter() - t0
    assert sol.success, sol.message
    solver = _SOLVERS[-1]
    y = np.ascontiguousarray(sol.y.T)
    srun = sim._assemble(params, run.orbit, None, inputs["t_out"], y, p, gost_table,
                         inputs["omega0"], inputs["rev_s"], inputs["c0"], sol.nfev)
    return elapsed, sol, solver.n_accepted, srun, y, np.array(solver.step_ends)


def first_step_difference(rows, scipy_ends):
    """Index of the first accepted step whose end time differs, and the relative difference."""
    ours = rows[:, 0] + rows[:, 1]
    n = min(len(ours), len(scipy_ends))
    diff = np.nonzero(ours[:n] != scipy_ends[:n])[0]
    if len(diff) == 0:
        return None, 0.0
    i = int(diff[0])
    return i, abs(ours[i] - scipy_ends[i]) / rows[i, 1]


# --- part 3: Basilisk -------------------------------------------------------------------------

def write_jpl_gravity(path, g):
    """Our EGM96 (fully normalised C, S) in the JPL csv layout Basilisk's loader reads."""
    with open(path, "w") as f:
        f.write(f"{g.radius_m},{g.mu_m3_s2},0.0,{g.n_max},{g.n_max},1,0.0,0.0\n")
        for n in range(g.n_max + 1):
            for m in range(n + 1):
                f.write(f"{n},{m},{g.C[n, m]:.15e},{g.S[n, m]:.15e},0,0\n")


def basilisk_build(duration_s, gravity_file=None, n_max=16, step_s=1.0, record_s=10.0):
    """Rigid hub + 3 RWs + gravity gradient + MRP feedback to the Hill frame; returns (sim, logs)."""
    from Basilisk.architecture import messaging
    from Basilisk.fswAlgorithms import attTrackingError, hillPoint, mrpFeedback, rwMotorTorque
    from Basilisk.simulation import (GravityGradientEffector, reactionWheelStateEffector,
                                     simpleNav, spacecraft)
    from Basilisk.utilities import SimulationBaseClass, macros, simIncludeGravBody, simIncludeRW

    sat = sim.Satellite()
    s = SimulationBaseClass.SimBaseClass()
    proc = s.CreateNewProcess("dyn")
    proc.addTask(s.CreateNewTask("task", macros.sec2nano(step_s)))
    sc = spacecraft.Spacecraft()
    sc.ModelTag = "sat"
    inertia = np.diag(sat.inertia)
    sc.hub.mHub = sat.mass_kg
    sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    sc.hub.IHubPntBc_B = inertia.tolist()
    s.AddModelToTask("task", sc, 1)

    grav = simIncludeGravBody.gravBodyFactory()
    earth = grav.createEarth()
    earth.isCentralBody = True
    if gravity_file is not None:
        earth.useSphericalHarmonicsGravityModel(gravity_file, n_max)
    grav.addBodiesTo(sc)

    gg = GravityGradientEffector.GravityGradientEffector()
    gg.ModelTag = "gravityGradient"
    gg.addPlanetName(earth.planetName)
    sc.addDynamicEffector(gg)
    s.AddModelToTask("task", gg, 3)

    rwf = simIncludeRW.rwFactory()
    for axis in ([1, 0, 0], [0, 1, 0], [0, 0, 1]):
        rwf.create("Honeywell_HR16", axis, maxMomentum=50.0, Omega=0.0)
    rws = reactionWheelStateEffector.ReactionWheelStateEffector()
    rws.ModelTag = "rw"
    rwf.addToSpacecraft(sc.ModelTag, rws, sc)
    s.AddModelToTask("task", rws, 2)

    nav = simpleNav.SimpleNav()
    nav.ModelTag = "nav"
    ref = hillPoint.hillPoint()
    ref.ModelTag = "hillPoint"
    err = attTrackingError.attTrackingError()
    err.ModelTag = "attError"
    ctl = mrpFeedback.mrpFeedback()
    ctl.ModelTag = "mrpFeedback"
    # Basilisk's example gains scaled ~30x for a hub ~40x heavier than its 900 kg m² example
    ctl.K, ctl.Ki, ctl.P = 100.0, -1.0, 900.0
    mt = rwMotorTorque.rwMotorTorque()
    mt.ModelTag = "rwMotorTorque"
    mt.controlAxes_B = [1, 0, 0, 0, 1, 0, 0, 0, 1]
    for m in (nav, ref, err, ctl, mt):
        s.AddModelToTask("task", m)
    vc = messaging.VehicleConfigMsgPayload()
    vc.ISCPntB_B = inertia.ravel().tolist()
    vc_msg = messaging.VehicleConfigMsg().write(vc)
    rw_param = rwf.getConfigMessage()

    # our orbit I initial state (Greenwich) as an inertial state at the epoch: v + ω_E ẑ × r
    init = sim.ORBITS["I"]
    r = np.array(init.r_G_m)
    v = np.array(init.v_G_m_s) + np.cross([0.0, 0.0, frames.OMEGA_E_RAD_S], r)
    sc.hub.r_CN_NInit = r.reshape(3, 1).tolist()
    sc.hub.v_CN_NInit = v.reshape(3, 1).tolist()
    sc.hub.sigma_BNInit = [[0.0], [0.0], [0.0]]
    sc.hub.omega_BN_BInit = (np.full((3, 1), 0.01 * sim.DEG)).tolist()   # ω(0) of the paper

    nav.scStateInMsg.subscribeTo(sc.scStateOutMsg)
    ref.transNavInMsg.subscribeTo(nav.transOutMsg)
    err.attNavInMsg.subscribeTo(nav.attOutMsg)
    err.attRefInMsg.subscribeTo(ref.attRefOutMsg)
    ctl.guidInMsg.subscribeTo(err.attGuidOutMsg)
    ctl.vehConfigInMsg.subscribeTo(vc_msg)
    ctl.rwParamsInMsg.subscribeTo(rw_param)
    ctl.rwSpeedsInMsg.subscribeTo(rws.rwSpeedOutMsg)
    mt.rwParamsInMsg.subscribeTo(rw_param)
    mt.vehControlInMsg.subscribeTo(ctl.cmdTorqueOutMsg)
    rws.rwMotorCmdInMsg.subscribeTo(mt.rwMotorTorqueOutMsg)

    state_log = sc.scStateOutMsg.recorder(macros.sec2nano(record_s))
    err_log = err.attGuidOutMsg.recorder(macros.sec2nano(record_s))
    s.AddModelToTask("task", state_log)
    s.AddModelToTask("task", err_log)
    s.InitializeSimulation()
    s.ConfigureStopTime(macros.sec2nano(duration_s))
    return s, (state_log, err_log)


def basilisk_timed(duration_s, gravity_file=None):
    """(build+init time, ExecuteSimulation time, logs)."""
    t0 = time.perf_counter()
    s, logs = basilisk_build(duration_s, gravity_file)
    t1 = time.perf_counter()
    s.ExecuteSimulation()
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, logs


def run_basilisk():
    """Returns a dict of results, or None (with the reason printed) if Basilisk is missing."""
    try:
        import Basilisk
        from Basilisk import __version__ as bsk_version
        from Basilisk.simulation import spacecraft  # noqa: F401  (the compiled part loads)
    except Exception as exc:  # ImportError, or a broken binary wheel
        print(f"Basilisk not available ({type(exc).__name__}: {exc}); skipping part 3.")
        return None
    from Basilisk.architecture import bskLogging
    # each SH build warns that no planet-orientation message is connected (the Earth stays
    # inertially fixed, see the module docstring); keep errors only
    bskLogging.setDefaultLogLevel(bskLogging.BSK_ERROR)
    tmp = tempfile.mkdtemp(prefix="bsk-grav-")
    gfile = os.path.join(tmp, "egm96_16x16_jpl.csv")
    write_jpl_gravity(gfile, tr.load_egm96(16))
    basilisk_timed(3600.0)                      # warm-up (library loading, first allocations)
    basilisk_timed(3600.0, gfile)
    res = {"version": bsk_version, "path": os.path.dirname(Basilisk.__file__)}
    for label, gf in (("point mass", None), ("EGM96 16x16", gfile)):
        best_exec, best_build, logs = math.inf, math.inf, None
        for _ in range(N_REP_BSK):
            tb, te, logs = basilisk_timed(BSK_DURATION_S, gf)
            best_exec, best_build = min(best_exec, te), min(best_build, tb)
        state_log, err_log = logs
        sig = np.asarray(err_log.sigma_BR)
        res[label] = dict(exec=best_exec, build=best_build, n_rec=len(state_log.times()),
                          sigma_max_last_day=float(np.abs(sig[len(sig) // 2:]).max()),
                          r_end=float(np.linalg.norm(np.asarray(state_log.r_BN_N)[-1])))
    return res


# --- part 4: first call in a fresh process ----------------------------------------------------

FIRST_CALL = """
import json, time
t0 = time.perf_counter()
from workbench.study import simulate
t1 = time.perf_counter()
simulate.simulate(simulate.preset('I', 'solar'))
t2 = time.perf_counter()
simulate.simulate(simulate.preset('I', 'solar'))
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first_call": t2 - t1, "second_call": t3 - t2}))
"""




# --- main -------------------------------------------------------------------------------------

def main():
    presets = {(o, m): sim.preset(o, m) for o, m in sim.PAPER_RUNS}
    for prm in presets.values():
        sim.simulate(prm)                       # warm-up: numba compile / cache load

    # 1. whole runs, then stage by stage
    whole = {}
    runs = {}
    for key, prm in presets.items():
        whole[key], runs[key] = best_of(lambda: sim.simulate(prm), N_REP)
    t_all, _ = best_of(lambda: [sim.simulate(prm) for prm in presets.values()], N_REP_ALL)
    stages, staged, inputs = {}, {}, {}
    for key, prm in presets.items():
        stages[key], staged[key], inputs[key] = time_stages(prm, N_REP)
        # the staged copy must be simulate() itself
        d = np.max(np.abs(staged[key].df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy()
                          - runs[key].df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy()))
        assert d == 0.0, f"staged_simulate differs from simulate for {key}: {d}"

    print(f"1. The paper's runs: simulate(preset(orbit, mode)), one revolution + 2 days, output every "
          f"1 s (first rev) / 10 s; best of {N_REP} after a warm-up (all four: best of {N_REP_ALL})")
    cols = ["c0 (1-rev orbit)", "orbit propagate", "attitude integrator", "output assembly", "other"]
    hdr = f"{'run':12s}{'simulate, s':>12s}" + "".join(f"{c:>21s}" for c in cols) + f"{'sum, s':>9s}"
    print(hdr)
    for key in presets:
        st = stages[key]
        print(f"{key[0] + ' ' + key[1]:12s}{whole[key]:12.3f}" + "".join(f"{st[c]:21.3f}" for c in cols)
              + f"{sum(st.values()):9.3f}")
    print(f"{'all four':12s}{t_all:12.3f}   (sum of the four bests {sum(whole.values()):.3f})")
    print(f"{'run':12s}{'outputs':>9s}{'orbit steps':>13s}{'orbit nfev':>12s}{'att. steps':>12s}"
          f"{'att. nfev':>11s}{'µs/att. RHS':>13s}")
    for key in presets:
        r = runs[key]
        print(f"{key[0] + ' ' + key[1]:12s}{len(r.df):9d}{r.orbit.dense.rows.shape[0]:13d}{r.orbit.nfev:12d}"
              f"{r.dense.rows.shape[0]:12d}{r.nfev:11d}{stages[key]['attitude integrator'] / r.nfev * 1e6:13.2f}")
    print()

    # 2. SciPy
    print(f"2. The same attitude model through scipy {scipy.__version__} solve_ivp(method=DOP853), "
          f"RHS = njit attitude_rhs_nb via a Python wrapper; same rtol/atol, orbit, y0, t_eval; one run each")
    sp = {}
    for key in SCIPY_RUNS:
        prm = presets[key]
        run = staged[key]
        elapsed, sol, n_acc, srun, y_sp, sp_ends = scipy_attitude(prm, run, inputs[key])
        i_div, rel_div = first_step_difference(run.dense.rows, sp_ends)
        b_ours = run.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy()
        b_sp = srun.df[["b1_m_s2", "b2_m_s2", "b3_m_s2"]].to_numpy()
        db = np.max(np.linalg.norm(b_ours - b_sp, axis=1))
        bmax = np.max(np.linalg.norm(b_ours, axis=1))
        dy = np.max(np.abs(y_sp - inputs[key]["y"]), axis=0)   # per state component
        ours_t = stages[key]["attitude integrator"]
        sp[key] = dict(t=elapsed, ours=ours_t, db=db, bmax=bmax, steps_sp=n_acc, nfev_sp=sol.nfev,
                       steps_ours=run.dense.rows.shape[0], nfev_ours=run.nfev, dy=dy)
        print(f"  {key[0]} {key[1]}: scipy {elapsed:.2f} s, ours {ours_t:.4f} s, ratio scipy/ours "
              f"{elapsed / ours_t:.0f}x; max|b_scipy - b_ours| {db:.3e} m/s² "
              f"({db / bmax:.2e} of max|b| = {bmax:.3e} m/s²); max|Δy| b1,b2 {dy[:6].max():.1e}, ω {dy[6:9].max():.1e} rad/s, h {dy[9:].max():.1e} 1/s; "
              f"steps scipy {n_acc} / ours {run.dense.rows.shape[0]}, "
              f"nfev scipy {sol.nfev} / ours {run.nfev}")
        if i_div is None:
            print("    step sequences identical")
        else:
            print(f"    step sequences identical up to step {i_div} (t = {run.dense.rows[i_div, 0]:.3f} s), "
                  f"where the end times differ by {rel_div:.1e} of the step")
    print()

    # 3. Basilisk
    print(f"3. Basilisk: rigid hub (diag(4500, 32000, 30000) kg m², 7800 kg) + 3 RWs + gravity gradient "
          f"+ MRP feedback to the Hill frame, RK4 at 1 s, {BSK_DURATION_S / DAY_S:g} days, "
          f"best of {N_REP_BSK} after a warm-up")
    bsk = run_basilisk()
    ref_key = ("I", "solar")
    if bsk is not None:
        print(f"  bsk {bsk['version']} imported from {bsk['path']}")
        for label in ("point mass", "EGM96 16x16"):
            b = bsk[label]
            print(f"  {label:12s}: ExecuteSimulation {b['exec']:.3f} s (+ build/Initialize {b['build']:.3f} s), "
                  f"{b['n_rec']} records; ratio Basilisk / ours(I solar simulate) "
                  f"{b['exec'] / whole[ref_key]:.2f}; |r| at end {b['r_end'] / 1e3:.1f} km, "
                  f"max|σ_BR| over the 2nd day {b['sigma_max_last_day']:.1e}")
    print()

    # 4. first call
    with tempfile.TemporaryDirectory(prefix="numba-cold-") as cold_dir:
        cold = fresh_subprocess(FIRST_CALL, {"NUMBA_CACHE_DIR": cold_dir})
    warm = fresh_subprocess(FIRST_CALL)
    print("4. First call of simulate(preset('I', 'solar')) in a fresh process:")
    for label, r in (("numba cache empty", cold), ("numba cache warm ", warm)):
        print(f"  {label}: import {r['import']:.2f} s, first call {r['first_call']:.2f} s, "
              f"second call {r['second_call']:.2f} s")
    print()

    # summary
    print("Summary")
    print(f"{'':52s}{'time, s':>10s}{'ratio':>10s}")
    for key in presets:
        print(f"{'ours: simulate ' + key[0] + ' ' + key[1]:52s}{whole[key]:10.3f}")
    print(f"{'ours: all four paper runs':52s}{t_all:10.3f}")
    for key, r in sp.items():
        print(f"{'ours: attitude integrator ' + key[0] + ' ' + key[1]:52s}{r['ours']:10.3f}")
        print(f"{'scipy DOP853, same model ' + key[0] + ' ' + key[1]:52s}{r['t']:10.2f}"
              f"{r['t'] / r['ours']:10.0f}   (scipy / ours; max Δb {r['db']:.1e} m/s²)")
    if bsk is not None:
        for label in ("point mass", "EGM96 16x16"):
            print(f"{'Basilisk ' + bsk['version'] + ', 2 days RK4 1 s, ' + label:52s}"
                  f"{bsk[label]['exec']:10.3f}{bsk[label]['exec'] / whole[ref_key]:10.2f}"
                  f"   (Basilisk / ours simulate I solar)")
    else:
        print(f"{'Basilisk':52s}{'n/a':>10s}")
    print(f"{'first call, numba cache empty (I solar)':52s}{cold['first_call']:10.2f}")
    print(f"{'first call, numba cache warm (I solar)':52s}{warm['first_call']:10.2f}")


if __name__ == "__main__":
    main()
