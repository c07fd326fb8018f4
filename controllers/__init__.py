"""coupled-dmp controllers: the paper's DMP, coupling and ILC core (numpy/scipy, no Drake).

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

from controllers.basis import PhaseBasis
from controllers.dmp import Dmp, Rollout, minimum_jerk

__all__ = ["Dmp", "PhaseBasis", "Rollout", "minimum_jerk"]
