"""Pedestrians: walker models and the host node that carries them over ROS 2."""
