"""What a researcher runs and reads: the run's parameters, ``simulate`` and its ``Run``
(``simulate``), the paper's claims (``claims``), the linear theory the runs are checked against
(``theory``), statistics of a run (``analysis``), figures of merit over the compartment
(``merit``), atmosphere sensitivity (``sensitivity``), the orbit family over a year
(``orbit_family``) and campaigns over many epochs (``campaign``). pandas lives here.

May import: ``workbench.dynamics``, ``workbench.environment``, ``workbench.numerics``,
``workbench.atomic``. Never ``output`` (Rerun, matplotlib).
"""
