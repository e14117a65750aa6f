"""cdpr-bench's problem definition: the one place that holds the physics of the direct kinematics."""
