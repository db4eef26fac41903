"""The live fusion, without ROS: admission of unit frames (who may publish, rates, clocks and
their skew, stale units: admission) and the fusion node's work on them (rule, global names,
trails, tuning: core)."""
