"""ROS 2 message definitions and type hashes, read from the installed interface files.

A rosbag2 MCAP file carries, per message type, one Schema record whose data is the *complete*
message definition: the type's own ``.msg`` text followed by the text of every type it depends
on, recursively. This module builds that text the way rosbag2 (Jazzy) does in
``rosbag2_cpp/src/rosbag2_cpp/message_definitions/local_message_definition_source.cpp``:

* encoding ``ros2msg``: the root ``.msg`` text first, without a delimiter; then, for each
  dependency, ``"\\n"`` + a line of 80 ``=`` + ``"MSG: <pkg>/<Type>\\n"`` + that type's text.
  The dependency name is written as it appears in the field declaration (``std_msgs/Header``,
  no ``/msg/``); a field type without a package (``Pose``) gets the enclosing package
  (``geometry_msgs/Pose``). Dependencies of one definition are visited in sorted order, depth
  first, and each one is written once.
* encoding ``ros2idl`` is the fallback when a type has no ``.msg`` file: every definition,
  the root included, is introduced by the 80 ``=`` line and ``"IDL: <pkg>/msg/<Type>\\n"``;
  dependencies come from the ``#include`` lines.

The text is read from ``<prefix>/share/<pkg>/msg/<Type>.msg``. The prefix comes from the ament
index (``AMENT_PREFIX_PATH``) when it is set, otherwise from where the package's Python module
is installed (``<prefix>/lib/pythonX.Y/site-packages/<pkg>``, the layout of both a ROS install
and the ros-jazzy-* PyPI wheels), otherwise ``sys.prefix``.

The REP-2011 type hash (``RIHS01_<sha256 hex>``) is read from the type description file that
rosidl generates beside the ``.msg`` (``share/<pkg>/msg/<Type>.json``, key ``type_hashes``):
the same value the generated C type support returns and that rclpy reports in
``Node.get_publishers_info_by_topic(...)[i].topic_type_hash`` (checked in the tests).
"""
from __future__ import annotations

import functools
import importlib
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "MessageDefinition",
    "MessageDefinitionError",
    "full_message_definition",
    "get_message",
    "msgtype_name",
    "package_share_directory",
    "type_description_hash",
]

#: The 80-character delimiter line between definitions (without its newline).
DELIMITER = "=" * 80

_PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
# Same patterns as rosbag2's local_message_definition_source.cpp (ECMAScript regex there;
# without re.MULTILINE, "^" matches only at the start of the text in both dialects).
_PACKAGE_TYPENAME_RE = re.compile(r"^([a-zA-Z0-9_]+)/(?:msg/|srv/)?([a-zA-Z0-9_]+)$")
_MSG_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE_RE = re.compile(r"(?:^|\n)#include\s+(?:\"|<)([a-zA-Z0-9_/]+)\.idl(?:\"|>)")
_MAX_DEPTH = 50


class MessageDefinitionError(LookupError):
    """A message type name could not be parsed or its interface file was not found."""


@dataclass(frozen=True)
class MessageDefinition:
    """A complete message definition as stored in an MCAP Schema record.

    Attributes:
        name: the type name, ``pkg/msg/Type``.
        encoding: ``"ros2msg"`` or ``"ros2idl"``.
        text: the complete definition (root type first, then all dependencies).
    """

    name: str
    encoding: str
    text: str


def msgtype_name(msg_or_class: object) -> str:
    """Return the ``pkg/msg/Type`` name of a generated ROS 2 message class or instance."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    parts = cls.__module__.split(".")
    if len(parts) < 2 or parts[1] != "msg" or not hasattr(cls, "get_fields_and_field_types"):
        raise TypeError(f"{cls!r} is not a generated ROS 2 message class")
    return f"{parts[0]}/msg/{cls.__name__}"


def get_message(name: str) -> type:
    """Import and return the message class for ``pkg/msg/Type`` (or ``pkg/Type``).

    Same contract as ``rosidl_runtime_py.utilities.get_message`` (which the ros-jazzy PyPI
    wheels do not ship).

    Raises:
        MessageDefinitionError: the name is malformed, or the package or type is not installed.
    """
    match = _PACKAGE_TYPENAME_RE.match(name)
    if match is None or "/srv/" in name:
        raise MessageDefinitionError(f"not a message type name: {name!r}")
    package, type_name = match.groups()
    try:
        module = importlib.import_module(f"{package}.msg")
        cls = getattr(module, type_name)
    except (ImportError, AttributeError) as exc:
        raise MessageDefinitionError(f"message type {name!r} is not installed: {exc}") from None
    return cls


@functools.lru_cache(maxsize=None)
def package_share_directory(package: str) -> Path:
    """Return ``<prefix>/share/<package>`` of an installed ROS 2 interface package.

    Raises:
        MessageDefinitionError: no share directory with interface files was found.
    """
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory(package)))
    except (ImportError, LookupError, OSError, ValueError):
        # ament_index_python raises OSError when AMENT_PREFIX_PATH is unset and
        # PackageNotFoundError (a KeyError) when the package is not in the index.
        pass
    try:
        module = importlib.import_module(package)
    except ImportError:
        module = None
    module_file = getattr(module, "__file__", None)
    if module_file:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py
        parents = Path(module_file).resolve().parents
        if len(parents) > 4:
            candidates.append(parents[4] / "share" / package)
    candidates.append(Path(sys.prefix) / "share" / package)
    for candidate in candidates:
        if (candidate / "msg").is_dir() or (candidate / "srv").is_dir():
            return candidate
    raise MessageDefinitionError(
        f"no share directory with interface files for package {package!r} "
        f"(looked in: {', '.join(str(c) for c in candidates)})")


def _split_name(name: str) -> tuple[str, str]:
    match = _PACKAGE_TYPENAME_RE.match(name)
    if match is None:
        raise MessageDefinitionError(f"message type name not understood: {name!r}")
    return match.group(1), match.group(2)


def _read_interface_file(name: str, extension: str) -> str:
    package, type_name = _split_name(name)
    path = package_share_directory(package) / "msg" / f"{type_name}{extension}"
    try:
        # newline="" keeps the bytes of the file as they are, like std::ifstream does.
        with open(path, encoding="utf-8", newline="") as handle:
            return handle.read()
    except FileNotFoundError:
        raise MessageDefinitionError(f"no {extension} file for {name!r} at {path}") from None


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for match in _MSG_FIELD_TYPE_RE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


def _idl_dependencies(text: str) -> list[str]:
    return sorted({m.group(1) for m in _IDL_INCLUDE_RE.finditer(text)})


def _build(root: str, extension: str, keyword: str) -> str:
    seen: set[str] = set()

    def append_recursive(name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionError(f"maximum recursion depth reached resolving {root!r}")
        text = _read_interface_file(name, extension)
        if extension == ".msg":
            deps = _msg_dependencies(text, _split_name(name)[0])
        else:
            deps = _idl_dependencies(text)
        result = text
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                result += f"\n{DELIMITER}\n{keyword}: {dep}\n" + append_recursive(dep, depth - 1)
        return result

    if extension == ".msg":
        return append_recursive(root, _MAX_DEPTH)
    return f"{DELIMITER}\n{keyword}: {root}\n" + append_recursive(root, _MAX_DEPTH)


@functools.lru_cache(maxsize=None)
def full_message_definition(name: str) -> MessageDefinition:
    """Return the complete definition of message type ``name`` (``pkg/msg/Type``).

    Uses the ``.msg`` files (encoding ``ros2msg``); if one of them is missing, falls back to
    the ``.idl`` files (encoding ``ros2idl``), as rosbag2 does.

    Raises:
        MessageDefinitionError: the name is malformed or neither form can be found.
    """
    _split_name(name)
    try:
        return MessageDefinition(name, "ros2msg", _build(name, ".msg", "MSG"))
    except MessageDefinitionError as msg_error:
        try:
            return MessageDefinition(name, "ros2idl", _build(name, ".idl", "IDL"))
        except MessageDefinitionError:
            raise msg_error from None


@functools.lru_cache(maxsize=None)
def type_description_hash(name: str) -> str:
    """Return the REP-2011 hash ``RIHS01_<64 hex digits>`` of message type ``pkg/msg/Type``.

    Returns ``""`` when the type description file is not installed; rosbag2 writes ``""`` for a
    topic whose hash is unknown.
    """
    package, type_name = _split_name(name)
    full_name = f"{package}/msg/{type_name}"
    try:
        path = package_share_directory(package) / "msg" / f"{type_name}.json"
        with open(path, encoding="utf-8") as handle:
            description = json.load(handle)
    except (MessageDefinitionError, OSError, ValueError):
        return ""
    for entry in description.get("type_hashes", []):
        if entry.get("type_name") == full_name:
            return str(entry.get("hash_string", ""))
    return ""
