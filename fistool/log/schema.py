"""Channels of a fistool log and their schemas.

``/state`` carries one JSON message per control tick (see :func:`fistool.sim.runner` for its
fields: ``base``, ``joint``, ``foot.<LEG>``, ``cmd``, ``belts``, ``ext``, ``ctrl``); ``/tf``
carries the base pose as ``foxglove.FrameTransform`` so Foxglove's 3D panel shows the robot's
base moving over the world. Metadata record ``fistool`` holds the run's provenance, ``summary``
the outcome; attachment ``model.xml`` is the MJCF the run simulated.
"""

from __future__ import annotations

from typing import Any

STATE_TOPIC = "/state"
TF_TOPIC = "/tf"
STATE_SCHEMA_NAME = "fistool.State"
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


def json_schema_of(value: Any, title: str | None = None) -> dict[str, Any]:
    """A JSON schema describing ``value``'s shape (from the first record of a run)."""
    if isinstance(value, bool):
        out: dict[str, Any] = {"type": "boolean"}
    elif isinstance(value, int):
        out = {"type": "integer"}
    elif isinstance(value, float):
        out = {"type": "number"}
    elif isinstance(value, str):
        out = {"type": "string"}
    elif isinstance(value, dict):
        out = {"type": "object", "properties": {k: json_schema_of(v) for k, v in value.items()}}
    elif isinstance(value, list | tuple):
        out = {"type": "array", "items": json_schema_of(value[0]) if value else {}}
    else:
        out = {}
    if title:
        out["title"] = title
    return out
