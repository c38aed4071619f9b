"""Exact CDR bytes of rclpy messages, from what `serialize_message` returns.

`rclpy.serialization.serialize_message` (rmw_fastrtps) returns a buffer of the *estimated*
size: the CDR data followed by a few bytes of garbage when the estimate is high (empty
sequences of 8-byte types, ...), and its alignment padding is left uninitialized. What a raw
subscription receives is the exact data with zero padding, and strict readers (rosbags) refuse
the longer form, so messages written directly are cut to their length and their padding
zeroed. The layout follows the message's rosidl slot types (XCDR1: primitives aligned to their
size, at most 8, from the end of the 4-byte encapsulation header).
"""

_SIZES = {
    'boolean': 1, 'octet': 1, 'char': 1, 'int8': 1, 'uint8': 1,
    'short': 2, 'unsigned short': 2, 'int16': 2, 'uint16': 2, 'wchar': 2,
    'long': 4, 'unsigned long': 4, 'int32': 4, 'uint32': 4, 'float': 4,
    'long long': 8, 'unsigned long long': 8, 'int64': 8, 'uint64': 8, 'double': 8,
}


class _Unsupported(Exception):
    pass


def _align(position, size, gaps):
    aligned = (position + size - 1) // size * size
    if aligned != position:
        gaps.append((position, aligned))
    return aligned


def _size(value, slot_type, position, gaps):
    from rosidl_parser import definition

    if isinstance(slot_type, definition.BasicType):
        size = _SIZES.get(slot_type.typename)
        if size is None:
            raise _Unsupported(slot_type.typename)
        return _align(position, min(size, 8), gaps) + size
    if isinstance(slot_type, definition.AbstractWString):
        raise _Unsupported('wstring')
    if isinstance(slot_type, definition.AbstractString):
        return _align(position, 4, gaps) + 4 + len(value.encode('utf-8')) + 1
    if isinstance(slot_type, definition.NamespacedType):
        return _message_size(value, position, gaps)
    if isinstance(slot_type, definition.AbstractSequence):
        position = _align(position, 4, gaps) + 4
    elif not isinstance(slot_type, definition.Array):
        raise _Unsupported(type(slot_type).__name__)
    element = slot_type.value_type
    if isinstance(element, definition.BasicType) and len(value):
        size = _SIZES.get(element.typename)
        if size is None:
            raise _Unsupported(element.typename)
        return _align(position, min(size, 8), gaps) + size * len(value)
    for item in value:
        position = _size(item, element, position, gaps)
    return position


def _message_size(message, position, gaps):
    names = list(type(message).get_fields_and_field_types())
    if not names:  # rosidl gives an empty structure one uint8 member
        return position + 1
    for name, slot_type in zip(names, type(message).SLOT_TYPES):
        position = _size(getattr(message, name), slot_type, position, gaps)
    return position


def _layout(message):
    """(length with header, padding ranges relative to the data) or None."""
    gaps = []
    try:
        return 4 + _message_size(message, 0, gaps), gaps
    except (_Unsupported, AttributeError, TypeError):
        return None


def trim(data, message):
    """`data` (serialize_message of `message`) cut to the exact CDR length, padding zeroed."""
    layout = _layout(message)
    if layout is None or layout[0] > len(data):
        return data
    length, gaps = layout
    exact = bytearray(data[:length])
    for start, end in gaps:
        exact[4 + start:4 + end] = bytes(end - start)
    return bytes(exact)
