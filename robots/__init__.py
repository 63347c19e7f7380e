"""Robot and tool descriptions, shipped with the package as planner.robots."""
