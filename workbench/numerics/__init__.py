"""Numerical building blocks that know no physics: the numba types of the explicit kernel
signatures and the records of named kernel inputs (``kernel_types``), the coefficients and
step-size control of DOP853 and Rodas5P (``tableaux``), what both step loops share (``steps``:
status codes, error norm, the block LU of Rodas5P's iteration matrix), and dense output
(``dense``: ``DenseSolution`` of either method, evaluating the stored continuous extensions,
finding a row by time).  The step loops themselves are in ``workbench.dynamics``.

May import: nothing of the package (numpy, numba, and SciPy's DOP853 tables only). Everything
else may import it.
"""
