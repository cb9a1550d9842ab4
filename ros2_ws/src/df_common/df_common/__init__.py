"""Shared, ROS-free building blocks of df-stack: conventions, the Go2 model files, terrain maps,
rotations, the core data types exchanged between packages, and swing trajectories."""
