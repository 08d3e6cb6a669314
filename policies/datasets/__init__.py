"""Datasets: views of kitchens (one HDF5 schema) and closed-loop episodes with trajectories."""
