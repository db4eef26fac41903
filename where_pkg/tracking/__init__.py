"""Trackers: each unit's tracks of the people it sees (unit_tracker), the global names
of the fused people (global_tracker), and the Kalman filter both use (kalman)."""
