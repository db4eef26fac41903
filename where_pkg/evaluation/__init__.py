"""Evaluation: scoring fused people against ground truth over suites of scenarios."""
