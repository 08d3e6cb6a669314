"""The robot: its skills, the closed-loop agent, search policies and the sweep."""
