"""The LCM path: the station as a robot behind LCM (``robot``, ``coupled-dmp sim-hardware``),
the same controllers run against a robot over LCM (``controller``), and a demonstration recorded
from a robot's measured joints (``recorder``, ``coupled-dmp record``)."""
