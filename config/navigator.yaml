# Parameters of the navigator node (defaults).
# Written from passive_swimmer_ros/parameters.py (the one parameter table):
#   python -m passive_swimmer_ros.nodes.ros_parameters --write-config
# Use with ros2 run passive_swimmer_ros navigator --ros-args --params-file config/navigator.yaml
# Every parameter has a descriptor with its range: `ros2 param describe NODE NAME`.
/**:                                 # any namespace and node name (-r __ns:=/robot1, __node:=...)
  ros__parameters:
    # Swimmer whose shipped gait library is used (the simulator must run the same swimmer: its gaits are tagged swimmer:NAME). Allowed: one of purcell, tlink.
    swimmer: purcell
    # A gait library JSON (passive-swimmer library --out FILE) that replaces the shipped one; empty: the shipped library of swimmer. Allowed: a string.
    library_file: ''
    # Feedback law: pursuit (pure pursuit on curvature), lookahead (the library gait whose repeated path reaches the goal first) or auto (the one measured for the body: lookahead for the T-link, else pursuit). Allowed: one of auto, pursuit, lookahead.
    law: auto
    # Default goal tolerance: reached when the body centroid is this close at a decision (BL). Allowed: a number > 0 and < 10.
    tolerance: 0.05
    # Default heading tolerance of a goal with use_heading (rad). Allowed: a number > 0 and <= 3.14159.
    heading_tolerance: 0.3
    # Default limit of a goal: not reached after this many gait cycles. Allowed: an integer >= 1 and <= 1e+06.
    max_cycles: 3000
    # A goal fails (no pose) when the simulator has published no pose for this many wall seconds while it runs. Allowed: a number > 0 and <= 3600.
    pose_timeout: 10.0
    # Samples per period of the published gait (uniform; the simulator interpolates them trigonometrically, exact for the library's Fourier drives). Allowed: an integer >= 16 and <= 1024.
    waypoints: 64
    # The frame of goals (an empty frame_id means it), pose, paths and markers. Allowed: a string.
    world_frame: world
    # The simulator's ~/status topic: a gait it rejects or a failed simulation ends the goal. Allowed: a string.
    simulator_status: swimmer_simulator/status
    # When a goal ends (reached, cancelled, not reached, failed; not when a new goal preempts it) call the simulator's ~/hold: the swimmer stops at its gait's next phase 0; the next goal swims again. Allowed: true or false.
    hold_at_end: false
    # The simulator's ~/hold service (std_srvs/Trigger), called with hold_at_end. Allowed: a string.
    simulator_hold: swimmer_simulator/hold
