"""Evaluation: the abstract search experiment, the closed-loop runner, benchmarks and plots."""
