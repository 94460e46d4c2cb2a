"""The equations of motion and their integration: frames and angles (``frames``), the orbit of
the centre of mass (``orbit``) and its propagation (``trajectory``), the attitude equations and
the output assembly (``attitude``), the control laws of the gyro system (``control``), the
micro-acceleration at a point, formula (1) (``microaccel``), and the integrators bound to these
right-hand sides: DOP853 (``integrator``) and Rodas5P with the analytic Jacobian
(``attitude_stiff``). The integrators live here and not in ``numerics`` because a numba kernel
that takes another compiled kernel as an argument cannot be cached: each integrator's step loop
names the right-hand sides it calls, chosen at compile time by the type of the parameters
(records of ``ORBIT_PARAMS``, ``ATTITUDE_PARAMS``: ``numerics.kernel_types``).

May import: ``workbench.environment``, ``workbench.numerics``, ``workbench.atomic``. Never
``study`` or ``output``; no pandas, Rerun or matplotlib.
"""
