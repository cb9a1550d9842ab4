"""Joint commands from planned forces and swing trajectories (Pinocchio), and the Unitree Go2 bridge."""
