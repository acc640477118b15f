"""Perception in: detector labels and scores, material classifier outputs, colors from RGB,
temperature / weight / size readings, and their merge into one observation or query.

Which adapter gives which kind of evidence is in ``evidence.py``'s table.
"""

from .color import color_reading, srgb_to_lab
from .detector import Detection, DetectorLabels, detection
from .evidence import PerceptionError, Reading
from .material import material_reading
from .merge import Conflict, Merged, merge, record
from .readings import size_from_bbox, temperature, weight

__all__ = ["Conflict", "Detection", "DetectorLabels", "Merged", "PerceptionError", "Reading", "color_reading",
           "detection", "material_reading", "merge", "record", "size_from_bbox", "srgb_to_lab", "temperature",
           "weight"]
