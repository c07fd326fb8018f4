"""The layout of a wrist wrench vector, shared by the sensor that writes it and the systems that
read it.

A station's ``<arm>.wrench`` is 12 numbers: the wrench the environment applies to the tool about
its tip, first in world W, then in the tool frame T, each torque (N m) before force (N)::

    [torque_W (3), force_W (3), torque_T (3), force_T (3)]
"""

WRENCH_SIZE: int = 12
#: Where each part lies in the vector.
TORQUE_W: slice = slice(0, 3)
FORCE_W: slice = slice(3, 6)
TORQUE_T: slice = slice(6, 9)
FORCE_T: slice = slice(9, 12)
#: The world-frame z component of the force.
FORCE_W_Z: int = FORCE_W.start + 2
