"""Channels of a fistool log and their schemas.

``/state`` carries one protobuf message per control tick, of the run's record layout
(:mod:`fistool.sim.record` declares it: ``base``, ``joint``, ``foot.<LEG>``, ``cmd``, ``belts``,
``ext``, ``ctrl``; ``docs/log-schema.md`` lists every field), the layout as JSON in the
channel's metadata under :data:`LAYOUT_KEY`; ``/tf``
carries the base pose as ``foxglove.FrameTransform`` so Foxglove's 3D panel shows the robot's
base moving over the world. Metadata record ``fistool`` holds the run's provenance, ``summary``
the outcome; attachment ``model.xml`` is the MJCF the run simulated.
"""

from __future__ import annotations

from typing import Any

STATE_TOPIC = "/state"
TF_TOPIC = "/tf"
STATE_MESSAGE = "State"
STATE_SCHEMA_NAME = f"fistool.{STATE_MESSAGE}"
LAYOUT_KEY = "fistool.layout"
PROFILE = "fistool"
META_NAME = "fistool"
SUMMARY_NAME = "summary"
MJCF_ATTACHMENT = "model.xml"

# Foxglove's JSON schema for FrameTransform (https://docs.foxglove.dev/docs/visualization/message-schemas/frame-transform).
_VEC3 = {
    "type": "object",
    "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}},
}
FRAME_TRANSFORM_SCHEMA: dict[str, Any] = {
    "title": "foxglove.FrameTransform",
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "title": "time",
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
        },
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VEC3,
        "rotation": {
            "type": "object",
            "properties": {
                "x": {"type": "number"},
                "y": {"type": "number"},
                "z": {"type": "number"},
                "w": {"type": "number"},
            },
        },
    },
}
