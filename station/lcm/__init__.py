"""The LCM path: the station as a robot behind LCM (``robot``, ``coupled-dmp sim-hardware``) and
the same controllers run against a robot over LCM (``controller``)."""
