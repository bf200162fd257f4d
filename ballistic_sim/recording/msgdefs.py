"""Full message-definition text for an MCAP `ros2msg` schema, built as rosbag2 builds it.

The root type's .msg file, then every type it depends on (recursively, each once), each after a line
of 80 '=' and 'MSG: pkg/Type'. The .msg files come from the packages' share folders, found through
the ament index (AMENT_PREFIX_PATH) and this interpreter's prefix (the .venv is an ament prefix).
"""
from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
              "uint32", "int64", "uint64", "string", "wstring"}
_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$")
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")


class DefinitionNotFound(LookupError):
    pass


def _prefixes() -> list[Path]:
    paths = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return paths + [Path(sys.prefix)]


@functools.cache
def _msg_text(package: str, name: str) -> str:
    for prefix in _prefixes():
        path = prefix / "share" / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    raise DefinitionNotFound(f"no {package}/msg/{name}.msg under {[str(p) for p in _prefixes()]}")


def _dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for field_type in _FIELD_TYPE.findall(text):
        field_type = field_type.split("<=")[0]
        if field_type in PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


@functools.cache
def full_text(type_name: str) -> str:
    """'sensor_msgs/msg/PointCloud2' -> its definition with all dependencies (rosbag2's layout)."""
    seen: set[str] = set()

    def expand(name: str) -> str:
        m = _TYPE_NAME.match(name)
        if not m:
            raise DefinitionNotFound(f"type name not understood: {name!r}")
        package, short = m.groups()
        text = _msg_text(package, short)
        out = text
        for dep in _dependencies(text, package):
            if dep not in seen:
                seen.add(dep)
                out += f"\n{SEPARATOR}\nMSG: {dep}\n" + expand(dep)
        return out

    return expand(type_name)
