"""``where``: the paper's rules generalised to any layout and to units it was not told about
(docs/method.md explains each step).

- Which sensor could have seen a person comes from each sensor's frustum, made soft by the
  position error: one person must lie in the views of every unit that saw them (the
  paper's angle rule, eqs. 1-3, for any poses). Two people in line, each hidden by the
  other from the far unit, teach the learning nothing.
- A person is seen at most once per sensor: detections are grouped sensor by sensor with a
  global (Hungarian) assignment against the groups so far (assignment.py).
- The gate follows each unit's error on the floor plane, along and across its rays as the
  range grows, learnt online from pairs that are surely one person (errors.py), with each
  unit's calibration offset and near-surface bias (calibration.py); the configured values
  and the sensors' declared ``measurement`` are the priors.
- Units name their tracks; an association of two unit tracks that held over past frames
  lowers their cost now (memory.py).
- A lone report that units which have learnt how well they see its place do not confirm,
  frame after frame, is judged false; a lone report whose track jumped away from the group
  it has been fused with stays in that group; two groups kept apart that are more likely
  one person than two each missed by the other's witnesses are merged (existence.py); the
  prior that a lone report is false follows how often the unit's lone tracks die young
  (lifetimes.py), and is lowered for a newcomer at a height none of the unit's people is
  reported at (heights.py).
"""
from .options import CalibrationError, WhereOptions
from .rule import WhereRule

__all__ = ["CalibrationError", "WhereOptions", "WhereRule"]
