# PR2, right arm, as cleanplan plans for it (keys: docs/formats.md, "Robot YAML").
#
# The model is example-robot-data's PR2 URDF and SRDF, found through the installed
# package (never vendored). Position and velocity limits come from that URDF; the keys
# below may only tighten them (a looser value is an error). Self-collision pairs are the
# ones the SRDF's disable_collisions leaves enabled.
name: pr2
urdf: example-robot-data:pr2_description/urdf/pr2.urdf
srdf: example-robot-data:pr2_description/srdf/pr2.srdf
arm_joints:
  - r_shoulder_pan_joint
  - r_shoulder_lift_joint
  - r_upper_arm_roll_joint
  - r_elbow_flex_joint
  - r_forearm_roll_joint
  - r_wrist_flex_joint
  - r_wrist_roll_joint
# Where a tool is mounted: the grapple sits between the right gripper's fingers, at
# r_gripper_tool_frame, and the tool sticks out along that frame's x axis. The mounting
# point M (robots/tools.yaml gives each tool's contact frame in M) has its z axis along
# the tool, out of the gripper (the gripper's x), and its x axis along the gripper's z:
# a half turn about (1, 0, 1)/sqrt(2).
tool_mount:
  frame: r_gripper_tool_frame
  offset: [0.0, 0.0, 0.0, 0.7071068, 0.0, 0.7071068, 0.0]
# The frame that is the world frame when base_pose is [0, 0, 0].
base_frame: base_link
# Joints held fixed during a plan [m or rad]. The torso height can be chosen per plan
# (`cleanplan plan --torso`, inside the soft range 0.0115-0.305 m); 0.15 m is mid-travel
# of the 0..0.31 m lift. The left arm
# is held down at the robot's left side, out of the right arm's way, so that it is part
# of the self-collision scene where the robot really keeps it (at the URDF neutral it
# would stick straight out in front). Measured on the convex hulls of the collision
# meshes (as cleanplan check measures them): 122 mm from the right arm at rest, and in
# contact in 1.5 % of 200 random right-arm configurations (the right gripper reaching
# across to the left shoulder). The PR2's tuck_arms pose [0.06, 1.25, 1.79, -1.68,
# -1.73, -0.10, -0.09] is not used: its hand lies 21 mm inside the right shoulder's hull
# at rest, and 75 % of the random right-arm configurations touch it.
torso_joint: torso_lift_joint
fixed_joints:
  torso_lift_joint: 0.15
  l_shoulder_pan_joint: 1.2
  l_shoulder_lift_joint: 1.25
  l_upper_arm_roll_joint: 0.0
  l_elbow_flex_joint: -0.5
  l_forearm_roll_joint: 0.0
  l_wrist_flex_joint: -0.5
  l_wrist_roll_joint: 0.0
# The base's footprint on the floor, [length along base x, width along base y] [m],
# centred on base_frame (PR2 spec: 0.668 m square; rounded up).
footprint: [0.67, 0.67]
# Default base pose in the world [x, y, yaw] (m, m, rad).
base_pose: [0.0, 0.0, 0.0]
# A level work surface the arm reaches well from base_pose [0, 0, 0]: its corner [x, y, z]
# [m] in the world. `cleanplan demo` places its surfaces there: this is the bundled
# sample training surface's corner, a 0.65 m table in front of the base.
workspace: [0.38, -0.5, 0.65]
# A "rest" configuration of the arm joints, unwrapped angles [rad]: the plan starts and
# ends here. Arm up (shoulder lift 0.024 rad inside the URDF safety controller's soft
# lower limit, -0.3536, which the planner holds: limits.soft_limits), elbow bent, flange
# 0.50 m above a 0.72 m table at torso 0.15 m. Chosen (docs/reach.md, checked by
# tests/test_reach_rest.py) to be at least 5 cm clear of a table 0.55-0.80 m high whose
# edge is 3 cm in front of the base footprint, and of the body, at torso heights 0.0115,
# 0.15 and 0.305 m, with collision-free straight joint-space moves to tool-down lift poses
# above such tables. The former [-0.5, 0.3, -1.4, -1.6, 0, -1.1, 0] put r_upper_arm_link
# inside a 0.72 m table with the base 3 cm from its edge; [-0.7, -0.4, -1.2, -1.0, 0,
# -1.5, 0] was 0.046 rad past the shoulder lift's soft limit.
rest: [-0.8, -0.33, -1.0, -1.0, 0.0, -1.5, 0.0]
limits:
  # The URDF has no acceleration or jerk limits. The PR2 arm's controllers do not
  # publish any either; these are our conservative choices: about 1.5 s to reach the
  # URDF velocity limit for the shoulder and upper arm (heavy, counterbalanced links),
  # about 1 s for the forearm and wrist. Jerk: 10x acceleration per second, so an
  # acceleration ramp takes about 0.1 s; it binds the Ruckig lifts, transfers, approach and
  # return, and the TOPP-RA strokes unless timing.stroke_jerk=false. Order: arm_joints.
  acceleration: [1.5, 1.5, 2.0, 2.0, 3.0, 3.0, 3.0]   # [rad/s^2]
  jerk: [15.0, 15.0, 20.0, 20.0, 30.0, 30.0, 30.0]     # [rad/s^3]
  # Optional tightening of the URDF velocity limits, as a fraction of them.
  velocity_scale: 1.0
  # Joint-limit margin kept by the planner inside the position limits [rad].
  position_margin: 0.02
  # The position limits are the URDF's <limit>, narrowed to its <safety_controller> soft
  # limits (0.1-0.2 rad inside on every limited PR2 arm joint, and the torso's
  # 0.0115-0.305 m): a PR2's safety controller pushes a joint back inside them, so a plan
  # past them would not be followed. The default; false plans to the <limit> values.
  soft_limits: true
