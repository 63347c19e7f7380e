# The six tools of Elliott, Xu & Cakmak (Fig. 2), as held by the PR2 right gripper.
#
# offset: pose of the tool's contact frame in r_gripper_tool_frame, [x, y, z, qx, qy, qz, qw]
#   (metres; unit quaternion). The tool sticks out along the gripper's x axis; the
#   contact frame's z axis (pointing from the surface into the tool) is the gripper's -x,
#   and the contact frame's x axis (working direction) is the gripper's z. The quaternion
#   (0, -0.7071068, 0, 0.7071068) is that rotation: -90 degrees about the gripper's y axis.
# width: footprint across the working direction [m]; the footprint is a width x depth
#   rectangle centred on the contact point (depth along the working direction).
# max_speed: cleaning-speed cap of the contact point along the surface [m/s]. These are
#   our estimates of comfortable human cleaning speeds for each tool (the paper gives none).
# The lengths and widths are our estimates from the photographs in the paper's Fig. 2.
tools:
  sweeper:
    class: unidirectional
    width: 0.20
    depth: 0.04
    offset: [0.20, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068]
    max_speed: 0.25
  squeegee:
    class: unidirectional
    width: 0.25
    depth: 0.02
    offset: [0.22, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068]
    max_speed: 0.20
  lint_roller:
    class: unidirectional
    width: 0.10
    depth: 0.03
    offset: [0.18, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068]
    max_speed: 0.20
  duster:
    class: omnidirectional
    width: 0.12
    depth: 0.06
    offset: [0.25, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068]
    max_speed: 0.30
  sponge:
    class: omnidirectional
    width: 0.09
    depth: 0.06
    offset: [0.12, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068]
    max_speed: 0.25
  scrubber:
    class: omnidirectional
    width: 0.10
    depth: 0.06
    offset: [0.15, 0.0, 0.0, 0.0, -0.7071068, 0.0, 0.7071068]
    max_speed: 0.20
