"""Gait schedule and local footstep planner over beam traversability maps."""
