"""Closed-loop control: camera observation -> waypoint state -> policy -> coil patterns -> board."""
