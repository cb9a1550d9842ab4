"""Bring-up of the df-stack nodes, teleop, MCAP trial bags, trials and campaigns."""
