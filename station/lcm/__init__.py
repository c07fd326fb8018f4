"""The LCM path: the channels of one driver per arm or one shared by the arms (``channels``),
the station as a robot behind LCM (``robot``, ``coupled-dmp sim-hardware``),
the same controllers run against a robot over LCM (``controller``), and a demonstration recorded
from a robot's measured joints (``recorder``, ``coupled-dmp record``)."""
