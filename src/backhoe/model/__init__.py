"""The machine as data: the immutable Machine, its hydraulics and bucket, tip loads, the file
schemas (pydantic) and the built-in presets. Imports nothing from the layers above it."""

from backhoe.model.loads import LOAD_FORMS, ResistiveForce
from backhoe.model.machine import Bucket, Machine, OperatingPoint

__all__ = ["Machine", "OperatingPoint", "Bucket", "ResistiveForce", "LOAD_FORMS"]
