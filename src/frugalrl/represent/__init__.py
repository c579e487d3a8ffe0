"""Representation evaluation with loss-data curves (thesis ch. 4)."""
