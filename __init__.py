"""coupled-dmp: force-coupled and cooperative DMPs with iterative learning control on a
simulated two-arm KUKA iiwa station in Drake (Gams et al., IROS 2013).

Layers, each importing only those below it:

- ``coupled_dmp.experiments``: the paper's experiments (1-DOF figures, contact, lift and carry
  analyses), their targets and the ``coupled-dmp`` command line;
- ``coupled_dmp.station``: the Drake world (scenario, station, sensors, objects, Meshcat,
  kinematics) and the closed loop (task planning, control loop, epoch harness, result folders);
- ``coupled_dmp.controllers``: the numpy core (DMPs, couplings, ILC, stability), with its Drake
  LeafSystems in ``coupled_dmp.controllers.systems``;
- ``coupled_dmp.models``: the SDFormat models (``package://coupled_dmp/...``).

Importing this package or ``coupled_dmp.controllers`` does not import Drake.
"""

__version__ = "0.2.0"
