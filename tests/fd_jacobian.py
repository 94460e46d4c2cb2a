"""The attitude right-hand side's analytic Jacobian (attitude_stiff) against central differences of
the right-hand side itself, shared by the tests of the paper's laws and of the turned laws."""
import numpy as np

from workbench.dynamics import attitude as att
from workbench.dynamics import attitude_stiff as st


def worst_row_error(run, p, times_s=(50.0, 1200.0)) -> float:
    """max over rows and ``times_s`` of |J − J_fd| / max|J_fd| of that row, at states moved away from
    rest (the gyroscopic terms count too), with the kernel parameters ``p`` on ``run``'s orbit."""
    g = run.orbit.gost_table[None, :]
    rows = run.orbit.dense.rows
    sun, work = att.NO_SUN_TABLE, att.new_work()
    worst = 0.0
    for t in times_s:
        y = run.dense(t).copy()
        y[6:9] += 2e-3
        y[9:] += 0.05
        J = np.zeros((12, 12))
        st.attitude_jacobian_nb(t, y, p, rows, g, att.new_work(), J)
        Jd = np.zeros((12, 12))
        fp, fm = np.zeros(12), np.zeros(12)
        for j in range(12):
            d = 1e-6 * max(abs(y[j]), 1e-3)
            yp, ym = y.copy(), y.copy()
            yp[j] += d
            ym[j] -= d
            att.attitude_rhs_nb(t, yp, p, rows, g, sun, work, fp)
            att.attitude_rhs_nb(t, ym, p, rows, g, sun, work, fm)
            Jd[:, j] = (fp - fm) / (2 * d)
        worst = max(worst, (np.max(np.abs(J - Jd), axis=1) / np.max(np.abs(Jd), axis=1)).max())
    return worst
