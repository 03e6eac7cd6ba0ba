"""Convert ROS messages to and from plain dicts / YAML text, formatted like ros2cli.

Output mirrors rosidl_runtime_py's ``message_to_yaml`` (used by ``ros2 topic echo``):
fields in definition order, nested messages as block mappings, numeric arrays as
``- value`` lines, floats and strings rendered by PyYAML exactly as ros2cli does.
Input mirrors ``set_message_fields`` (used by ``ros2 topic pub``, ``ros2 service call``
and ``ros2 action send_goal``), with stricter checks and field paths in error messages.

Everything here works on the generated message classes only (``__slots__`` and
``SLOT_TYPES``); no DDS and no rclpy node is needed.
"""

import array
import importlib
import sys
from collections import OrderedDict

import numpy
import yaml
from rosidl_parser.definition import (
    AbstractGenericString,
    AbstractNestedType,
    AbstractSequence,
    AbstractWString,
    Array,
    BasicType,
    BoundedSequence,
    NamespacedType,
)

FLOAT_TYPES = frozenset(('float', 'double', 'long double', 'float32', 'float64'))
INTEGER_RANGES = {
    'int8': (-2 ** 7, 2 ** 7 - 1),
    'uint8': (0, 2 ** 8 - 1),
    'int16': (-2 ** 15, 2 ** 15 - 1),
    'uint16': (0, 2 ** 16 - 1),
    'int32': (-2 ** 31, 2 ** 31 - 1),
    'uint32': (0, 2 ** 32 - 1),
    'int64': (-2 ** 63, 2 ** 63 - 1),
    'uint64': (0, 2 ** 64 - 1),
    'char': (0, 2 ** 8 - 1),
    'wchar': (0, 2 ** 16 - 1),
    'short': (-2 ** 15, 2 ** 15 - 1),
    'unsigned short': (0, 2 ** 16 - 1),
    'long': (-2 ** 31, 2 ** 31 - 1),
    'unsigned long': (0, 2 ** 32 - 1),
    'long long': (-2 ** 63, 2 ** 63 - 1),
    'unsigned long long': (0, 2 ** 64 - 1),
}
HEADER_TYPE = ('std_msgs', 'msg', 'Header')
TIME_TYPE = ('builtin_interfaces', 'msg', 'Time')


class MessageFieldError(ValueError):
    """A value given for a message (YAML/dict) does not fit the message definition."""


# ---------------------------------------------------------------------------------------------
# message -> dict / YAML


class _MessageDumper(yaml.SafeDumper):
    """PyYAML dumper that keeps OrderedDict key order, as ros2cli registers it."""


def _represent_ordereddict(dumper, data):
    items = [(dumper.represent_data(k), dumper.represent_data(v)) for k, v in data.items()]
    return yaml.nodes.MappingNode('tag:yaml.org,2002:map', items)


_MessageDumper.add_representer(OrderedDict, _represent_ordereddict)


def is_message(value):
    """Return True for an instance (or class) of a generated ROS message."""
    return hasattr(value, '__slots__') and hasattr(value, 'SLOT_TYPES')


def type_name_of(value_type):
    """Name of a rosidl_parser type as ros2cli shows it in ``--no-arr`` abbreviations."""
    if isinstance(value_type, BasicType):
        return value_type.typename
    if isinstance(value_type, AbstractWString):
        return 'wstring'
    if isinstance(value_type, AbstractGenericString):
        return 'string'
    if isinstance(value_type, NamespacedType):
        return '/'.join(value_type.namespaced_name())
    return type(value_type).__name__


def abbreviate_array(value, field_type):
    value_type_name = type_name_of(field_type.value_type)
    if isinstance(field_type, AbstractSequence):
        return f'<sequence type: {value_type_name}, length: {len(value)}>'
    if isinstance(field_type, Array):
        return f'<array type: {value_type_name}[{len(value)}]>'
    return '<unknown length array>'


def _convert_value(value, *, field_type=None, truncate_length=None, no_arr=False, no_str=False):
    if isinstance(value, bytes):
        chars = value if truncate_length is None else value[:truncate_length]
        text = ''.join(chr(c) for c in chars)
        if truncate_length is not None and len(value) > truncate_length:
            text += '...'
        return text
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, (array.array, numpy.ndarray)):
        # Numeric only: tolist() gives plain Python ints and floats.
        value = value.tolist()
        if no_arr and field_type is not None:
            return abbreviate_array(value, field_type)
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + ['...']
        return value
    if isinstance(value, (list, tuple)):
        if no_arr and field_type is not None:
            return abbreviate_array(value, field_type)
        items = value
        if truncate_length is not None and len(value) > truncate_length:
            items = value[:truncate_length]
        converted = [
            _convert_value(v, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
            for v in items]
        if len(items) < len(value):
            converted.append('...')
        return converted
    if isinstance(value, numpy.generic):
        return value.item()
    if is_message(value):
        return message_to_ordereddict(
            value, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
    return value


def message_to_ordereddict(msg, *, truncate_length=None, no_arr=False, no_str=False):
    """Convert a message to an OrderedDict of plain Python values (fields in .msg order)."""
    result = OrderedDict()
    for slot, field_type in zip(msg.__slots__, msg.SLOT_TYPES):
        value = getattr(msg, slot, None)
        result[slot[1:]] = _convert_value(
            value, field_type=field_type, truncate_length=truncate_length,
            no_arr=no_arr, no_str=no_str)
    return result


def value_to_yaml(value, *, flow_style=False):
    """Dump already converted plain values (dicts, lists, scalars) the way ros2cli does."""
    return yaml.dump(
        value, Dumper=_MessageDumper, allow_unicode=True, width=sys.maxsize,
        default_flow_style=flow_style)


def message_to_yaml(msg, *, truncate_length=None, no_arr=False, no_str=False, flow_style=False):
    """Return the YAML text ``ros2 topic echo`` prints for a message (ends with a newline)."""
    return value_to_yaml(
        message_to_ordereddict(
            msg, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str),
        flow_style=flow_style)


# ---------------------------------------------------------------------------------------------
# YAML / dict -> message


def parse_yaml_mapping(text, what='values'):
    """Parse a YAML string given on the command line into a dict ({} for empty input)."""
    if text is None or not text.strip():
        return {}
    try:
        values = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise MessageFieldError(f'Could not parse the {what} as YAML: {exc}') from exc
    if values is None:
        return {}
    if not isinstance(values, dict):
        raise MessageFieldError(
            f'The passed {what} need to be a dictionary in YAML format '
            f"(e.g. \"{{data: 1}}\"), got {type(values).__name__}: {text!r}")
    return values


def message_class_for(namespaced_type):
    """Import the Python class of a NamespacedType from SLOT_TYPES (e.g. std_msgs/msg/Header)."""
    module = importlib.import_module('.'.join(namespaced_type.namespaces))
    return getattr(module, namespaced_type.name)


def full_type_name(msg_or_class):
    """'pkg/msg/Name' of a message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    parts = cls.__module__.split('.')
    return f'{parts[0]}/{parts[1]}/{cls.__name__}'


def _join(path, name):
    return f'{path}.{name}' if path else name


def _basic_value(field_type, value, path):
    typename = field_type.typename
    if typename in FLOAT_TYPES:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise MessageFieldError(f"Field '{path}' expects a number ({typename}), got {value!r}")
        return float(value)
    if typename == 'boolean':
        if isinstance(value, bool):
            return value
        if isinstance(value, int) and value in (0, 1):
            return bool(value)
        raise MessageFieldError(f"Field '{path}' expects true or false, got {value!r}")
    if typename == 'octet':
        if isinstance(value, bytes) and len(value) == 1:
            return value
        if isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= 255:
            return bytes([value])
        if isinstance(value, str) and len(value) == 1 and ord(value) < 256:
            return value.encode('latin-1')
        raise MessageFieldError(f"Field '{path}' expects a byte (0..255), got {value!r}")
    if typename in INTEGER_RANGES:
        if isinstance(value, str) and len(value) == 1 and typename in ('char', 'uint8'):
            value = ord(value)
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise MessageFieldError(
                f"Field '{path}' expects an integer ({typename}), got {value!r}")
        low, high = INTEGER_RANGES[typename]
        if not low <= value <= high:
            raise MessageFieldError(
                f"Field '{path}' value {value} is out of range for {typename} [{low}, {high}]")
        return value
    raise MessageFieldError(f"Field '{path}' has an unsupported type {typename}")


def _string_value(field_type, value, path):
    if isinstance(value, (dict, list)):
        raise MessageFieldError(f"Field '{path}' expects a string, got {value!r}")
    # Like ros2cli (str(field_value)): YAML turns `data: 12` into an int.
    text = value if isinstance(value, str) else str(value)
    maximum = getattr(field_type, 'maximum_size', None)
    if maximum is not None and len(text) > maximum:
        raise MessageFieldError(
            f"Field '{path}' is a bounded string of at most {maximum} characters, "
            f'got {len(text)}')
    return text


class _StampSetter:
    """Records fields given as 'now' (Time) or 'auto' (Header) to stamp at publish time."""

    def __init__(self):
        self.targets = []

    def add(self, msg, field_name, kind):
        self.targets.append((msg, field_name, kind))

    def __call__(self, stamp):
        for msg, field_name, kind in self.targets:
            if kind == 'time':
                setattr(msg, field_name, stamp)
            else:
                getattr(msg, field_name).stamp = stamp

    def __bool__(self):
        return bool(self.targets)


def _element_value(value_type, value, path, stamps):
    if isinstance(value_type, NamespacedType):
        cls = message_class_for(value_type)
        sub = cls()
        _fill_message(sub, value, path, stamps)
        return sub
    if isinstance(value_type, AbstractGenericString):
        return _string_value(value_type, value, path)
    if isinstance(value_type, BasicType):
        return _basic_value(value_type, value, path)
    raise MessageFieldError(f"Field '{path}' has an unsupported type {value_type!r}")


def _nested_value(field_type, value, path, stamps):
    value_type = field_type.value_type
    if isinstance(value, (bytes, bytearray)) and isinstance(value_type, BasicType):
        value = list(value)
    if isinstance(value, (array.array, numpy.ndarray)):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise MessageFieldError(
            f"Field '{path}' expects a list ({type_name_of(value_type)} items), got {value!r}")
    if isinstance(field_type, Array) and len(value) != field_type.size:
        raise MessageFieldError(
            f"Field '{path}' is a fixed array of {field_type.size} items, got {len(value)}")
    if isinstance(field_type, BoundedSequence) and len(value) > field_type.maximum_size:
        raise MessageFieldError(
            f"Field '{path}' is a bounded sequence of at most {field_type.maximum_size} "
            f'items, got {len(value)}')
    return [
        _element_value(value_type, item, f'{path}[{index}]', stamps)
        for index, item in enumerate(value)]


def _fill_message(msg, values, path, stamps):
    if is_message(values):
        values = message_to_ordereddict(values)
    if not isinstance(values, dict):
        where = f"Field '{path}'" if path else 'The message'
        raise MessageFieldError(
            f'{where} ({full_type_name(msg)}) expects a mapping of field names to values, '
            f'got {values!r}')
    slot_types = dict(zip((s[1:] for s in msg.__slots__), msg.SLOT_TYPES))
    for name, value in values.items():
        field_path = _join(path, str(name))
        if name not in slot_types:
            known = ', '.join(slot_types) or '(none)'
            raise MessageFieldError(
                f"Unknown field '{field_path}' for {full_type_name(msg)} (fields: {known})")
        field_type = slot_types[name]
        if isinstance(field_type, NamespacedType):
            namespaced = field_type.namespaced_name()
            if stamps is not None and namespaced == TIME_TYPE and value == 'now':
                stamps.add(msg, name, 'time')
                continue
            if stamps is not None and namespaced == HEADER_TYPE and value == 'auto':
                stamps.add(msg, name, 'header')
                continue
        if isinstance(field_type, AbstractNestedType):
            converted = _nested_value(field_type, value, field_path, stamps)
        else:
            converted = _element_value(field_type, value, field_path, stamps)
        try:
            setattr(msg, name, converted)
        except (AssertionError, TypeError, ValueError) as exc:
            raise MessageFieldError(f"Field '{field_path}': {exc}") from exc


def set_message_fields(msg, values, *, allow_stamps=False):
    """Fill ``msg`` in place from a dict (parsed YAML); unknown fields raise MessageFieldError.

    With ``allow_stamps``, a builtin_interfaces/Time field given as ``now`` or a
    std_msgs/Header given as ``auto`` is left to be stamped later: the returned callable
    takes a builtin_interfaces/Time and writes it to all such fields (falsy if none).
    """
    stamps = _StampSetter() if allow_stamps else None
    _fill_message(msg, values, '', stamps)
    return stamps if stamps is not None else _StampSetter()


def message_from_yaml(msg_class, text, *, allow_stamps=False):
    """Build a message of ``msg_class`` from a YAML mapping string; return (msg, stamper)."""
    msg = msg_class()
    stamper = set_message_fields(msg, parse_yaml_mapping(text), allow_stamps=allow_stamps)
    return msg, stamper
