"""What surrounds the spacecraft, as functions of time and position: time scales and Earth
rotation (``timescales``), the Sun (``sun``), the WGS-84 ellipsoid (``geodesy``), EGM96
gravity (``geopotential``), the GOST R 25645.166-2004 atmosphere (``atmosphere_gost``),
NRLMSIS 2.1 through pymsis (``atmosphere_msis``), the observed space-weather record
(``spaceweather``), density tabulated along a trajectory (``density_table``) and the
comparison of the density models along an orbit (``atmosphere_compare``). One module per
physical model; pure functions on arrays, SI units.

May import: ``workbench.numerics`` and ``workbench.atomic`` (the file-writing helper). Never
``dynamics``, ``study`` or ``output``.
"""
