"""Numerical building blocks that know no physics: the numba types of the explicit kernel
signatures (``kernel_types``) and DOP853's dense output (``dense``: evaluating the stored
7th-degree continuous extension, finding a row by time).

May import: nothing of the package (numpy and numba only). Everything else may import it.
"""
