"""Experiment registry, backends, run directories and reports."""
