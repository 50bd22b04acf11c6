"""Message definitions and type hashes of installed interface packages, as rosbag2_storage_mcap writes them.

A schema is the type's ``.msg`` text followed, for every nested type (depth first, each once), by a line
of 80 ``=``, a line ``MSG: pkg/Type`` and that type's ``.msg`` text.
"""

import functools
import importlib
import json
import os
import re
import sys
from pathlib import Path

from shaft_ros.bag.errors import BagError

SEPARATOR = "=" * 80
_PRIMITIVES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
# "float64[3] name", "string<=10 name", "pkg/Type[] name", "int32 CONST=1": the first token is the type.
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z0-9_/]+)")


def _split(type_name):
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, Type)."""
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f"{type_name}: not a message type name (expected pkg/msg/Type)")


@functools.lru_cache(maxsize=None)
def share_dir(package):
    """The installed ``share/<package>`` folder: the ament index in a sourced install, else ``sys.prefix/share``."""
    if os.environ.get("AMENT_PREFIX_PATH"):
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            return Path(get_package_share_directory(package))
        except PackageNotFoundError:
            raise BagError(f"{package}: interface package not found in AMENT_PREFIX_PATH") from None
    path = Path(sys.prefix) / "share" / package
    if not path.is_dir():
        raise BagError(f"{path}: interface package {package} is not installed")
    return path


def _msg_file(type_name, suffix):
    pkg, name = _split(type_name)
    path = share_dir(pkg) / "msg" / f"{name}{suffix}"
    if not path.is_file():
        raise BagError(f"{path}: definition of {type_name} not found")
    return path


def _nested_types(package, text):
    """Full names (``pkg/msg/Type``) of the non-primitive field types in one ``.msg`` text, in order."""
    found = []
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        match = _FIELD_TYPE.match(line)
        if not match or len(line.split()) < 2:
            continue
        base = match.group(1)
        if base in _PRIMITIVES:
            continue
        if "/" in base:
            pkg, name = _split(base)
        elif base == "Header":  # the one implicit package left over from ROS 1
            pkg, name = "std_msgs", "Header"
        else:
            pkg, name = package, base
        found.append(f"{pkg}/msg/{name}")
    return found


@functools.lru_cache(maxsize=None)
def message_definition(type_name):
    """The ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``), nested definitions appended."""
    root = _msg_file(type_name, ".msg").read_text()
    parts, seen = [root], {type_name}

    def visit(name, text):
        for dep in _nested_types(_split(name)[0], text):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _msg_file(dep, ".msg").read_text()
            pkg, short = _split(dep)
            parts.append(f"{SEPARATOR}\nMSG: {pkg}/{short}\n{dep_text}")
            visit(dep, dep_text)

    visit(type_name, root)
    return "\n".join(parts)


@functools.lru_cache(maxsize=None)
def type_hash(type_name):
    """The ``RIHS01_...`` type description hash the ROS build generated for ``type_name``."""
    path = _msg_file(type_name, ".json")
    for entry in json.loads(path.read_text()).get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return entry["hash_string"]
    raise BagError(f"{path}: no type hash for {type_name}")


def message_class(type_name):
    """The generated Python class of ``type_name``; needed to create a publisher of raw bytes."""
    pkg, name = _split(type_name)
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        raise BagError(f"{type_name}: message type is not installed (no Python module {pkg}.msg.{name})") from None
