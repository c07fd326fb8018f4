"""The Drake station and everything run on it, in layers that import only downwards:

- ``scenario``: typed configuration (schema, loading, value checks, the arms' drivers);
- ``world``: the plant with two iiwa arms, sensors, objects, Meshcat, kinematics;
- ``loop``: task planning, gain checks and the per-arm controller Diagrams;
- ``runs``: epochs run, saved, locked and resumed;
- ``lcm``: the station as a robot over LCM and the controllers against one.

Importing this package does not import Drake; the modules that need it do.
"""
