"""Importers of recorded multi-sensor datasets as layouts, unit detections and ground truth."""
from .wildtrack import (MULTIVIEWX_GRID, WILDTRACK_GRID, Dataset, DatasetError, DetectionNoise,
                        FloorGrid, read_wildtrack, write_wildtrack)

__all__ = ["MULTIVIEWX_GRID", "WILDTRACK_GRID", "Dataset", "DatasetError", "DetectionNoise",
           "FloorGrid", "read_wildtrack", "write_wildtrack"]
