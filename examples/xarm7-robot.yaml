# UFACTORY xArm7, 7 DoF, fixed base: a robot cleanplan does not bundle, described from
# example-robot-data's URDF and SRDF alone (keys: docs/formats.md, "Robot YAML"):
#   cleanplan plan PATTERN.json --surface S.yaml --robot examples/xarm7-robot.yaml -o plan.json
#   cleanplan check plan.json --robot examples/xarm7-robot.yaml
# The world frame is link_base (the arm stands on the table it cleans, surfaces near
# z = 0); a 0.30 x 0.30 m table with its corner at [0.30, -0.15, 0.0] is all in reach.
name: xarm7
urdf: example-robot-data:xarm_description/urdf/xarm7.urdf
srdf: example-robot-data:xarm_description/srdf/xarm7.srdf
arm_joints: [joint1, joint2, joint3, joint4, joint5, joint6, joint7]
# link_eef is the flange, its z axis out of the flange: the mounting point M itself.
tool_mount: {frame: link_eef, offset: [0, 0, 0, 0, 0, 0, 1]}
base_frame: link_base
footprint: [0.2, 0.2]     # the base is 126 mm across; a mounting plate of 0.2 m
base_pose: [0.0, 0.0, 0.0]
workspace: [0.30, -0.15, 0.0]
# Rest: the flange 0.52 m above the base and 0.39 m in front of it, pointing down.
rest: [0.0, -0.3, 0.0, 1.2, 0.0, 1.5, 0.0]
limits:
  # The URDF has no acceleration or jerk limits. Our choice, for a tool pressed on a
  # surface: 3 rad/s^2 for every joint, and jerk at 10x the acceleration per second
  # (a 0.1 s ramp), as the bundled robot files do.
  acceleration: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0, 3.0]   # [rad/s^2]
  jerk: [30.0, 30.0, 30.0, 30.0, 30.0, 30.0, 30.0]     # [rad/s^3]
  velocity_scale: 1.0
  position_margin: 0.02
