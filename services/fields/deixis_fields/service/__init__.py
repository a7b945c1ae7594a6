"""The fields service: the thin package on top of the model (no numbers of its own).

service.py is the Zenoh shell (FieldsService, FieldsConfig); driver.py the frame rules that turn stamped inputs
into steps of a live trial, with no bus; eyes.py the rules that follow the robot's eyes; record.py the recorded
inputs and their replay through the simulator alone. Nothing below this package imports it.
"""

from typing import Any


def __getattr__(name: str) -> Any:
    """FieldsService and FieldsConfig by their old path (an install whose entry point still names
    `deixis_fields.service:FieldsService`), imported on use so that the driver's users do not import Zenoh."""
    if name in ("FieldsService", "FieldsConfig"):
        from . import service

        return getattr(service, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
