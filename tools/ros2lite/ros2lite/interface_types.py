"""Resolve interface type strings to Python classes and to their definition files.

Accepted spellings, as in ros2cli: ``pkg/msg/Name``, ``pkg/srv/Name``, ``pkg/action/Name``
and the short ``pkg/Name`` (the kind is then implied by the verb, or searched for).
Definition files (.msg/.srv/.action) are found through the ament index resource
``rosidl_interfaces`` under ``<prefix>/share/<pkg>/``.
"""

import importlib
import os

from ament_index_python import (
    PackageNotFoundError,
    get_package_share_directory,
    get_resource,
    get_resources,
)

INTERFACE_KINDS = ('msg', 'srv', 'action')
FILE_EXTENSIONS = {'msg': '.msg', 'srv': '.srv', 'action': '.action'}


class InterfaceTypeError(ValueError):
    """An interface type string is malformed or names nothing that is installed."""


def split_type(type_string, kind=None):
    """Split 'pkg/msg/Name' or 'pkg/Name' into (pkg, kind or None, Name)."""
    parts = type_string.strip().split('/')
    if len(parts) == 2 and all(parts):
        return parts[0], kind, parts[1]
    if len(parts) == 3 and all(parts):
        if parts[1] not in INTERFACE_KINDS:
            raise InterfaceTypeError(
                f"Invalid interface type '{type_string}': the middle part must be one of "
                f"{', '.join(INTERFACE_KINDS)}")
        if kind is not None and parts[1] != kind:
            raise InterfaceTypeError(
                f"'{type_string}' is a {parts[1]} type, but a {kind} type is expected here")
        return parts[0], parts[1], parts[2]
    example = {'msg': 'std_msgs/msg/String', 'srv': 'std_srvs/srv/Trigger',
               'action': 'pkg/action/Name'}.get(kind, 'std_msgs/msg/String')
    raise InterfaceTypeError(
        f"Invalid interface type '{type_string}' (expected e.g. '{example}')")


def _import_class(package, kind, name, type_string):
    try:
        module = importlib.import_module(f'{package}.{kind}')
    except ModuleNotFoundError as exc:
        if exc.name in (package, f'{package}.{kind}'):
            raise InterfaceTypeError(
                f"The passed {kind} type is invalid: no Python module '{package}.{kind}' "
                f"for '{type_string}' (is the package built and its environment sourced?)"
            ) from exc
        raise
    try:
        return getattr(module, name)
    except AttributeError as exc:
        raise InterfaceTypeError(
            f"The passed {kind} type is invalid: '{package}.{kind}' has no '{name}'") from exc


def get_message_class(type_string):
    """Class for 'pkg/msg/Name' or 'pkg/Name' (a message)."""
    package, _, name = split_type(type_string, 'msg')
    cls = _import_class(package, 'msg', name, type_string)
    if not hasattr(cls, 'SLOT_TYPES') or not hasattr(cls, 'get_fields_and_field_types'):
        raise InterfaceTypeError(f"'{type_string}' is not a message type")
    return cls


def get_service_class(type_string):
    """Class for 'pkg/srv/Name' or 'pkg/Name' (a service, with Request and Response)."""
    package, _, name = split_type(type_string, 'srv')
    cls = _import_class(package, 'srv', name, type_string)
    if not (hasattr(cls, 'Request') and hasattr(cls, 'Response')):
        raise InterfaceTypeError(f"'{type_string}' is not a service type")
    return cls


def get_action_class(type_string):
    """Class for 'pkg/action/Name' or 'pkg/Name' (an action, with Goal, Result, Feedback)."""
    package, _, name = split_type(type_string, 'action')
    cls = _import_class(package, 'action', name, type_string)
    if not all(hasattr(cls, part) for part in ('Goal', 'Result', 'Feedback')):
        raise InterfaceTypeError(f"'{type_string}' is not an action type")
    return cls


def get_package_interfaces(package):
    """Map kind -> sorted interface names a package registers (msg, srv, action)."""
    try:
        content, _ = get_resource('rosidl_interfaces', package)
    except LookupError as exc:
        raise InterfaceTypeError(f"Unknown package '{package}'") from exc
    found = {kind: set() for kind in INTERFACE_KINDS}
    for line in content.splitlines():
        kind, _, filename = line.strip().partition('/')
        stem, extension = os.path.splitext(filename)
        if kind in found and extension in ('.idl', FILE_EXTENSIONS[kind]):
            found[kind].add(stem)
    return {kind: sorted(names) for kind, names in found.items()}


def get_interface_packages():
    """Sorted names of all packages that register interfaces."""
    return sorted(get_resources('rosidl_interfaces'))


def all_interfaces():
    """Map kind -> sorted full names ('pkg/kind/Name') of all installed interfaces."""
    result = {kind: [] for kind in INTERFACE_KINDS}
    for package in get_interface_packages():
        for kind, names in get_package_interfaces(package).items():
            result[kind].extend(f'{package}/{kind}/{name}' for name in names)
    return result


def resolve_interface_name(type_string):
    """Full 'pkg/kind/Name' for a type string; a short 'pkg/Name' is looked up in msg/srv/action."""
    package, kind, name = split_type(type_string)
    if kind is not None:
        return f'{package}/{kind}/{name}'
    interfaces = get_package_interfaces(package)
    for candidate in INTERFACE_KINDS:
        if name in interfaces[candidate]:
            return f'{package}/{candidate}/{name}'
    raise InterfaceTypeError(f"Could not find the interface '{type_string}'")


def get_interface_path(type_string):
    """Path of the .msg/.srv/.action file for a type string (via the ament index)."""
    full_name = resolve_interface_name(type_string)
    package, kind, name = full_name.split('/')
    try:
        share = get_package_share_directory(package, print_warning=False)
    except PackageNotFoundError as exc:
        raise InterfaceTypeError(f"Unknown package '{package}'") from exc
    path = os.path.join(share, kind, name + FILE_EXTENSIONS[kind])
    if not os.path.isfile(path):
        raise InterfaceTypeError(
            f"Could not find the interface '{full_name}' (no file {path})")
    return path
