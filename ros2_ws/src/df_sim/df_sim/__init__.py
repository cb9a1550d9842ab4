"""MuJoCo simulation of the Unitree Go2 on terrain from maps/, standing in for the robot."""
