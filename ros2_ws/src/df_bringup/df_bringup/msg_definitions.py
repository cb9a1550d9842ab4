"""Message definition text and type hashes for bag schemas, found the way rosbag2 finds them:
`<prefix>/share/<pkg>/msg/<Type>.msg` (and `.json` for the RIHS01 type hash) under the ament
prefixes (AMENT_PREFIX_PATH, plus this Python's own prefix, where the ROS wheels install).

The full text follows rosbag2's LocalMessageDefinitionSource (what `ros2 bag record` stores in
MCAP schemas): the root type's .msg file, then every dependency not seen before, depth first in
sorted order, each after a line of 80 '=' and a line `MSG: pkg/Type`. ROS-free.
"""

import json
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80 + "\n"
PRIMITIVE_TYPES = frozenset((
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring"))
# The first token of a line is a field's or constant's type ("std_msgs/Header" in
# "std_msgs/Header header", "float64" in "float64[12] force"); comment lines start with '#'.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")


class DefinitionNotFound(ValueError):
    """A message type whose .msg file is under none of the prefixes searched."""


def split_type_name(type_name: str):
    """("pkg", "msg", "Type") from "pkg/msg/Type" or "pkg/Type"; ValueError for anything else."""
    m = _TYPE_NAME.match(type_name or "")
    if not m:
        raise ValueError(f"message type {type_name!r} is not of the form pkg/msg/Type")
    return m.group(1), m.group(2) or "msg", m.group(3)


def full_type_name(type_name: str) -> str:
    """The "pkg/msg/Type" form that rosbag2 writes as the topic type and schema name."""
    pkg, ns, name = split_type_name(type_name)
    return f"{pkg}/{ns}/{name}"


def default_prefixes():
    """AMENT_PREFIX_PATH entries, then this interpreter's prefix (the venv holding the wheels)."""
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for p in (sys.prefix, os.environ.get("VIRTUAL_ENV", "")):
        if p and p not in prefixes:
            prefixes.append(p)
    return prefixes


class MessageDefinitions:
    """Looks up .msg text and type hashes under a list of prefixes; caches what it read."""

    def __init__(self, prefixes=None):
        self.prefixes = [Path(p) for p in (default_prefixes() if prefixes is None else prefixes)]
        self._text = {}

    def _file(self, type_name: str, suffix: str):
        pkg, ns, name = split_type_name(type_name)
        for prefix in self.prefixes:
            path = prefix / "share" / pkg / ns / f"{name}{suffix}"
            if path.is_file():
                return path
        return None

    def msg_text(self, type_name: str) -> str:
        """The .msg file of one type, as it is on disk."""
        key = full_type_name(type_name)
        if key not in self._text:
            path = self._file(key, ".msg")
            if path is None:
                raise DefinitionNotFound(
                    f"no definition of {key}: share/{key}.msg is under none of "
                    f"{[str(p) for p in self.prefixes]} (source scripts/env.sh?)")
            self._text[key] = path.read_text()
        return self._text[key]

    @staticmethod
    def dependencies(text: str, package: str):
        """Sorted non-primitive field types of a .msg text; a bare "Type" means package/Type."""
        deps = set()
        for m in _FIELD_TYPE.finditer(text):
            t = m.group(1)
            if t in PRIMITIVE_TYPES:
                continue
            deps.add(t if "/" in t else f"{package}/{t}")
        return sorted(deps)

    def full_text(self, type_name: str) -> str:
        """rosbag2's concatenated definition of a type and everything it depends on."""
        seen = set()

        def append(name: str, depth: int) -> str:
            if depth <= 0:
                raise ValueError(f"message definition of {type_name} nests too deep")
            text = self.msg_text(name)
            package = split_type_name(name)[0]
            for dep in self.dependencies(text, package):
                if dep not in seen:
                    seen.add(dep)
                    text += "\n" + SEPARATOR + f"MSG: {dep}\n" + append(dep, depth - 1)
            return text

        return append(type_name, 50)

    def type_hash(self, type_name: str) -> str:
        """The RIHS01 hash from share/<pkg>/msg/<Type>.json, or "" where there is none."""
        key = full_type_name(type_name)
        path = self._file(key, ".json")
        if path is None:
            return ""
        try:
            hashes = json.loads(path.read_text()).get("type_hashes", [])
        except (OSError, ValueError):
            return ""
        for h in hashes:
            if h.get("type_name") == key:
                return str(h.get("hash_string", ""))
        return ""
