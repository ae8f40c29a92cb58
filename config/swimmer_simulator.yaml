# Parameters of the swimmer_simulator node (defaults).
# Written from passive_swimmer_ros/parameters.py (the one parameter table):
#   python -m passive_swimmer_ros.nodes.ros_parameters --write-config
# Use with ros2 run passive_swimmer_ros swimmer_simulator --ros-args --params-file config/swimmer_simulator.yaml -r gait:=gait_optimizer/optimal_gait
# Every parameter has a descriptor with its range: `ros2 param describe NODE NAME`.
/**:                                 # any namespace and node name (-r __ns:=/robot1, __node:=...)
  ros__parameters:
    # Swimmer: purcell (three collinear links), tlink (link 3 is a crossbar pinned at its midpoint, perpendicular at rest), chain (serial links of link_lengths; on the command line the joints listed in --passive are passive and the others driven, in the nodes joint 1 is driven and the others passive with stiffness), a preset of config/swimmers, a definition file PATH.yaml or the definition text itself (config/swimmers schema; a preset, file or text defines links, drag and every joint itself). Allowed: one of purcell, tlink, chain, five_link_j1_j3, four_link_j1, four_link_j2, a PATH.yaml or the definition text.
    swimmer: purcell
    # Torsional spring stiffness k of the passive joints (torque per rad, in the units of the drag model; c = 1, total length 1). Allowed: a number >= 1e-06 and <= 1e+06.
    stiffness: 0.01
    # Resistive force theory ratio of lateral to tangential drag per unit length (2 for slender bodies). Allowed: a number >= 0.001 and <= 1000.
    drag_ratio: 2.0
    # Tangential drag force per unit length and unit speed, c. Allowed: a number >= 1e-06 and <= 1e+06.
    drag_coefficient: 1.0
    # Lengths of links 1..N (purcell and tlink: three, link 2 the middle one; chain: N >= 2). Allowed: a count of 2 to 16 numbers, each >= 0.001 and <= 1000.
    link_lengths: [0.3333333333333333, 0.3333333333333333, 0.3333333333333333]
    # Deprecated alias of swimmer (a PATH.yaml or a preset name), accepted for one more release: when set it is used instead of swimmer, with a warning. Empty: swimmer. Allowed: a string.
    swimmer_file: ''
    # Output rate of joint_states, pose, odom (and /clock) in simulated time (Hz). Allowed: a number > 0 and <= 10000.
    rate: 100.0
    # Simulated seconds per wall-clock second; 0 = as fast as possible. Allowed: a number >= 0 and <= 1e+06.
    real_time_factor: 1.0
    # Publish rosgraph_msgs/Clock on /clock (stamps then start at 0 s). Allowed: true or false.
    publish_clock: false
    # Rate of pose and odom (Hz of simulated time, a divisor of rate; 0 = every output, i.e. rate). Allowed: a number >= 0 and <= 10000.
    pose_rate: 0.0
    # Rate of the markers (Hz of simulated time, a divisor of rate; 0 = no markers). Allowed: a number >= 0 and <= 10000.
    marker_rate: 10.0
    # World pose x, y, theta of the middle link when the first gait starts (or after ~/reset). Allowed: 3 numbers, each >= -1e+06 and <= 1e+06.
    initial_pose: [0.0, 0.0, 0.0]
    # Initial joint angles alpha1 .. alpha{N-1} (rad), one per joint of the swimmer (empty: every joint at 0); the driven joints' entries are ignored (they follow the drive from the gait's first point). Allowed: a count of 0 to 15 numbers, each >= -3.14159 and <= 3.14159.
    initial_shape: []
    # A new gait is blended in over this time (s, C2 smooth) from the running one. Allowed: a number >= 0 and <= 10000.
    transition_time: 1.0
    # When a new gait takes over a running one: nearest_phase (at once, joining at the phase whose angles and rates are closest to the running drive's) or cycle_boundary (at the running gait's next phase 0, the new gait from its own phase 0: the switch of the offline navigator); either way blended over transition_time. Allowed: one of nearest_phase, cycle_boundary.
    gait_switch: nearest_phase
    # Stop (hold, stop publishing) after this many whole cycles of the current gait; 0 = run forever.  A new gait or ~/reset restarts. Allowed: an integer >= 0 and <= 1e+09.
    max_cycles: 0
    # Body frame of the per-cycle displacement and speed in ~/status (compare with the optimizer in the same frame). Allowed: one of middle, com-mean, min-perturbation.
    frame: com-mean
    # collocation (adaptive Chebyshev collocation, fast) or dop853 (scipy solve_ivp, slow reference). Allowed: one of collocation, dop853.
    integrator: collocation
    # Integration error tolerance (rad; position per body length). Allowed: a number >= 1e-13 and <= 0.001.
    tolerance: 1.0e-09
    # Wall seconds the integrator may spend on one output batch; beyond it the swim stops with status ERROR. Allowed: a number > 0 and <= 3600.
    integration_budget: 10.0
    # A gait made for another swimmer (its header.frame_id swimmer:NAME) switches the model to that swimmer; false: such a gait is refused. Allowed: true or false.
    adopt_gait_swimmer: false
    # frame_id of pose, odom, markers and the root of /tf. Allowed: a string.
    world_frame: world
    # child_frame_id of odom (the middle link). Allowed: a string.
    body_frame: middle_link
