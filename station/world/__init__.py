"""The Drake world: the two-arm station (``station``), its wrist sensors (``sensors``), the
objects it holds (``objects``), the scenario poses as transforms (``poses``), Meshcat
(``visualization``), and the arm's kinematics and inverse kinematics (``kinematics``)."""
