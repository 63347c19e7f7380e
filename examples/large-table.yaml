# A 0.45 x 0.30 m table, 0.72 m high: more than the PR2's right arm reaches from its
# default base pose (71 % of it, cleanplan reach at 2 cm; cleanplan plan exits 4 there).
# Let the planner choose the base pose(s) (one pose facing its long edge covers it):
#   cleanplan plan PATTERN.json --surface large-table.yaml --bases auto -o plan.json
size: [0.45, 0.30]
origin: [0.40, -0.55, 0.72]
yaw: 0.0
