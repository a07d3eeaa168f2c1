"""Message definitions in rosbag2's MCAP layout (schema encoding `ros2msg`).

The schema data of type `pkg/msg/Type` is that type's .msg text followed, for each
type it uses (depth first, each once, dependencies in sorted order, as rosbag2's
message_definition_cache does), by a line of 80 '=', a line `MSG: pkg/msg/Dep`
and the dependency's .msg text.  The .msg files come from the packages' share
folders (ament index), so no ROS graph is needed.
"""
from __future__ import annotations

import functools
import re
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

from usv_transport.cdr import marker_array_stamp_ns, stamp_ns

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
FIELD_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:<=\d+)?(?:\[[^\]]*\])?\s+[a-zA-Z]")
TYPE_RE = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/(?:msg/)?([a-zA-Z][a-zA-Z0-9_]*)$")
DELIMITER = "=" * 80 + "\n"


class DefinitionNotFound(LookupError):
    pass


def normalize(type_name: str) -> str:
    """'geometry_msgs/Pose' or 'geometry_msgs/msg/Pose' -> 'geometry_msgs/msg/Pose'."""
    m = TYPE_RE.match(type_name)
    if not m:
        raise DefinitionNotFound(f"not a message type name: '{type_name}'")
    return f"{m.group(1)}/msg/{m.group(2)}"


@functools.lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    pkg, _, name = normalize(type_name).split("/")
    try:
        share = Path(get_package_share_directory(pkg))
    except PackageNotFoundError:
        raise DefinitionNotFound(f"package '{pkg}' of '{type_name}' is not installed") from None
    path = share / "msg" / f"{name}.msg"
    if not path.is_file():
        raise DefinitionNotFound(f"no {path} for '{type_name}'")
    return path.read_text()


@functools.lru_cache(maxsize=None)
def stamp_reader(type_name: str):
    """How to read a message's stamp from its CDR bytes: a type whose first field is a
    Header or a builtin Time has it at offset 4 (usv_transport.cdr.stamp_ns); a MarkerArray
    (no header of its own: the scene) has its first marker's (marker_array_stamp_ns, -1 when
    empty); any other type none (None)."""
    if normalize(type_name) == "visualization_msgs/msg/MarkerArray":
        return marker_array_stamp_ns
    for line in msg_text(type_name).splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            return stamp_ns if line.split()[0] in ("std_msgs/Header", "Header", "builtin_interfaces/Time") else None
    return None


def dependencies(type_name: str) -> list[str]:
    """Message types a .msg uses directly, normalized and sorted."""
    pkg = normalize(type_name).split("/")[0]
    out = set()
    for field_type in FIELD_RE.findall(_strip_comments(msg_text(type_name))):
        if field_type in PRIMITIVES:
            continue
        if "/" not in field_type:
            field_type = "std_msgs/Header" if field_type == "Header" else f"{pkg}/{field_type}"
        out.add(normalize(field_type))
    return sorted(out)


def _strip_comments(text: str) -> str:
    return "\n".join(line.split("#", 1)[0] for line in text.splitlines())


@functools.lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """The schema data rosbag2 stores for `type_name`."""
    seen: set[str] = set()

    def append(t: str, depth: int) -> str:
        if depth > 50:
            raise DefinitionNotFound(f"recursion too deep resolving '{type_name}'")
        text = msg_text(t)
        for dep in dependencies(t):
            if dep not in seen:
                seen.add(dep)
                text += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth + 1)
        return text

    return append(normalize(type_name), 0)
