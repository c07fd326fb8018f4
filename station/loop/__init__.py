"""The closed loop: task planning and the gain checks (``task``), the force loop with the arm in
it (``force_loop``), each arm's controller Diagram (``arm_controller``), and the per-arm loops
wired to the station (``control_loop``)."""
