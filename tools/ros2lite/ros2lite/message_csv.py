"""One-line CSV rendering of a message (``ros2 topic echo --csv``), as ros2cli does it."""

import array

import numpy

from ros2lite.message_yaml import abbreviate_array, is_message


def _to_text(value, field_type, truncate_length, no_arr, no_str):
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if truncate_length is not None and len(value) > truncate_length:
            value = value[:truncate_length]
        if no_arr and field_type is not None:
            return abbreviate_array(value, field_type)
        return ','.join(_to_text(v, None, truncate_length, no_arr, no_str) for v in value)
    if is_message(value):
        return message_to_csv(value, truncate_length=truncate_length, no_arr=no_arr,
                              no_str=no_str)
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            value = value[:truncate_length] + b'...'
        return str(value)
    if isinstance(value, numpy.generic):
        return str(value.item())
    return str(value)


def message_to_csv(msg, *, truncate_length=None, no_arr=False, no_str=False):
    """All fields of ``msg``, recursively, joined by commas."""
    return ','.join(
        _to_text(getattr(msg, slot), field_type, truncate_length, no_arr, no_str)
        for slot, field_type in zip(msg.__slots__, msg.SLOT_TYPES))
