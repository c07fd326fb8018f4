"""coupled-dmp's core: the paper's DMP, coupling and ILC in numpy and scipy, without Drake.

Modules: ``basis`` (phase kernels), ``dmp`` (the DMP and its demonstrations), ``coupling``
(Eqs. 6-13 and obstacle avoidance), ``force_sources`` (what a coupling reads as its force, and
the desired-force schedule), ``cooperative`` (two coupled DMPs, Eqs. 14-21), ``ilc`` (Eqs.
22-24), ``stability`` (the Appendix and the sampled loop), ``orientation`` (unit-quaternion
DMPs and the pose DMP on one phase), ``periodic`` (rhythmic DMPs, position, orientation and pose,
their frequency estimate and the ILC per period), ``wrench`` (the wrist wrench layout),
``validation`` (the argument checks the whole package shares: ``ValueError`` naming the argument
and the value).
The Drake LeafSystems that wrap them are in ``coupled_dmp.controllers.systems``.

Notation (Gams et al., IROS 2013; equation numbers are the paper's):

- ``y``: position of one DMP, one entry per DOF (m for tool positions); ``z = tau * ydot``.
- ``x``: phase, ``tau * xdot = -alpha_x * x`` with ``x(0) = 1`` (Eq. 5).
- ``f(x)``: forcing term, normalised radial basis times ``x`` (Eqs. 3-4).
- ``C_v``: velocity-level coupling, added to ``tau * ydot`` (Eqs. 7, 9, 12).
- ``C_a``: acceleration-level coupling, added to ``tau * zdot`` (Eqs. 6, 11).
- ``F``: force on the tool along the coupled axis (N); ``e = F - F_d`` the force error, signed so
  that the feedback ``c * e`` pushes away from the contact as Eq. (9) does.
- ``F_c``: learned coupling of the ILC (Eqs. 22-24), in the unit of ``C_v``.
"""

from coupled_dmp.controllers.basis import PhaseBasis
from coupled_dmp.controllers.cooperative import CooperativeDMPs
from coupled_dmp.controllers.coupling import (
    ExternalLimit,
    ForceCoupling,
    ObstacleAvoidance,
    virtual_environment_force,
)
from coupled_dmp.controllers.dmp import DMP, Rollout, minimum_jerk
from coupled_dmp.controllers.frequency import estimate_frequency
from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.orientation import OrientationDMP, PoseDMP
from coupled_dmp.controllers.periodic import PeriodicDMP
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory
from coupled_dmp.controllers.periodic_pose import PeriodicOrientationDMP, PeriodicPoseDMP
from coupled_dmp.controllers.stability import (
    check_gains,
    check_periodic_gains,
    eigenvalues,
    root_locus,
)

__all__ = [
    "CooperativeDMPs",
    "DMP",
    "ExternalLimit",
    "ForceCoupling",
    "ILCMemory",
    "ObstacleAvoidance",
    "OrientationDMP",
    "PeriodicDMP",
    "PeriodicILCMemory",
    "PeriodicOrientationDMP",
    "PeriodicPoseDMP",
    "PhaseBasis",
    "PoseDMP",
    "Rollout",
    "check_gains",
    "check_periodic_gains",
    "eigenvalues",
    "estimate_frequency",
    "minimum_jerk",
    "root_locus",
    "virtual_environment_force",
]
