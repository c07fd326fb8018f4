"""The paper's experiments on both levels: the 1-DOF figures (``one_dof``, ``one_dof_figures``)
and the station experiments' analyses (``contact``, ``lift``, ``carry``), registered by name in
``registry``, with their epoch counts and targets in ``targets`` and the ``coupled-dmp`` command
line in ``cli``."""
