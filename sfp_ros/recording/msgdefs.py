"""Full ROS 2 message definitions (with dependencies) for MCAP schemas, from installed .msg files.

MCAP's ros2msg schema is the message text followed by each dependency under a separator line;
readers such as Foxglove decode the CDR payload from that text alone.
"""
from __future__ import annotations

import os
import re
import sys
from functools import lru_cache
from pathlib import Path

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [Path(p) / "share" for p in prefixes] + [Path(sys.prefix) / "share"]


@lru_cache(maxsize=None)
def _msg_text(datatype: str) -> str:
    package, name = datatype.replace("/msg/", "/").split("/")
    for share in _share_dirs():
        path = share / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise FileNotFoundError(f"no .msg file for {datatype} under {[str(s) for s in _share_dirs()]}")


def _dependencies(datatype: str) -> list[str]:
    package = datatype.split("/")[0]  # "pkg/Type" or rosbag2's "pkg/msg/Type"
    found = []
    for raw in _msg_text(datatype).splitlines():
        line = raw.split("#", 1)[0].strip()
        if len(line.split()) < 2 or "=" in line:  # blank, comment or constant
            continue
        field_type = re.sub(r"\[.*?\]|<=\d+", "", line.split()[0])
        if field_type in PRIMITIVES:
            continue
        if "/" not in field_type:
            field_type = f"{package}/{field_type}"
        found.append(field_type)
    return found


def message_definition(datatype: str) -> str:
    """e.g. message_definition("sensor_msgs/msg/JointState") -> ros2msg schema text (the
    dependencies under "MSG: pkg/Type" headers, as rosbag2 writes them)."""
    order: list[str] = []

    def visit(t: str) -> None:
        for dep in _dependencies(t):
            if dep not in order:
                order.append(dep)
                visit(dep)

    visit(datatype)
    parts = [_msg_text(datatype).strip()]
    for dep in order:
        parts.append(f"{SEPARATOR}\nMSG: {dep}\n{_msg_text(dep).strip()}")
    return "\n".join(parts) + "\n"
