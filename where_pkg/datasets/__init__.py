"""Importers of recorded multi-sensor datasets as layouts, unit detections and ground truth."""
from .kinectmultitrack import (CountScore, PoseEstimate, Study, read_studies, read_study,
                               score_study)
from .errors import DatasetError
from .wildtrack import (MULTIVIEWX_GRID, WILDTRACK_GRID, Dataset, DetectionNoise, FloorGrid,
                        read_wildtrack)

__all__ = ["MULTIVIEWX_GRID", "WILDTRACK_GRID", "CountScore", "Dataset", "DatasetError",
           "DetectionNoise", "FloorGrid", "PoseEstimate", "Study", "read_studies", "read_study",
           "read_wildtrack", "score_study"]
