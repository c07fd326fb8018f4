"""The Drake world and the closed loop: scenarios (``scenario``), the two-arm station
(``station``, ``sensors``, ``objects``, ``visualization``, ``kinematics``), task planning
(``task``), the per-arm control loop (``control_loop``), the epoch harness (``harness``) and the
result-folder format (``results``).

Importing this package does not import Drake; the modules that need it do.
"""
