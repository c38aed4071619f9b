"""The loop's two messages as the bytes DDS carries, packed and read without rclpy's objects.

Building a sensor_msgs/JointState or std_msgs/Float64MultiArray in Python, having rclpy
serialize it, and having rclpy turn received bytes back into one cost a lockstep step more
than all the rest of its work (bench/README.md, figure 3). So the sim and the smc publish
these `bytes` (rclpy sends them as they are) and subscribe raw, and pack and read the CDR
here: XCDR1 little endian, what rmw_fastrtps writes, exact length with zero padding. Any
reader, rclpy's deserializer and bag readers included, gets the same message as before.

Reading is for the layouts written here, and says None for anything else (another joint
order, a frame_id, big endian, XCDR2, ...): the node then hands the bytes to rclpy's
deserializer, so a message from any publisher is still understood.
"""

import struct


CDR_LE = b'\x00\x01\x00\x00'  # encapsulation: plain CDR, little endian, no options
_LITTLE_ENDIAN_CDR = CDR_LE[:2]
_UINT32 = struct.Struct('<I')
_DOUBLE_FIELDS = ('position', 'velocity', 'effort')  # JointState's sequences of float64


class _Layout:
    """A message's CDR as constant bytes and runs of float64, offsets from the data start
    (after the 4-byte encapsulation header), where CDR aligns each primitive."""

    def __init__(self, position):
        self.position = position
        self.format = ''
        self.constants = []
        self._constant = b''

    def _add(self, data):
        self._constant += data
        self.position += len(data)

    def align(self, size):
        self._add(b'\0' * (-self.position % size))

    def uint32(self, value):
        self.align(4)
        self._add(_UINT32.pack(value))

    def string(self, text):
        data = text.encode() + b'\0'
        self.uint32(len(data))
        self._add(data)

    def doubles(self, count):
        self.align(8)
        self._end_constant()
        self.format += f'{count}d'
        self.position += 8 * count

    def _end_constant(self):
        self.format += f'{len(self._constant)}s'
        self.constants.append(self._constant)
        self._constant = b''

    def finish(self):
        if self._constant:
            self._end_constant()


class JointStateWire:
    """sensor_msgs/JointState with these `names` and `frame_id`, and len(names) values in
    each of `fields` (the other float64 sequences empty)."""

    def __init__(self, names, fields=_DOUBLE_FIELDS, frame_id=''):
        unknown = set(fields) - set(_DOUBLE_FIELDS)
        if unknown or not names:
            raise ValueError(f'need joint names and fields among {_DOUBLE_FIELDS}, got '
                             f'{names} and {fields}')
        self.fields = tuple(field for field in _DOUBLE_FIELDS if field in fields)
        self.width = len(names)
        layout = _Layout(position=8)  # after the stamp: int32 sec, uint32 nanosec
        layout.string(frame_id)
        layout.uint32(len(names))
        for name in names:
            layout.string(name)
        for field in _DOUBLE_FIELDS:
            present = field in self.fields
            layout.uint32(len(names) if present else 0)
            if present:
                layout.doubles(len(names))
        layout.finish()
        self._struct = struct.Struct('<4siI' + layout.format)
        self._constants = tuple(layout.constants)
        self.size = self._struct.size

    def pack(self, stamp_ns, *values):
        """The message stamped `stamp_ns` (int, >= 0) with one sequence of `width` floats
        per field, in the order position, velocity, effort."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        items = [CDR_LE, sec, nanosec]
        for constant, field_values in zip(self._constants, values):
            items.append(constant)
            items.extend(field_values)
        items.extend(self._constants[len(values):])
        return self._struct.pack(*items)

    def unpack(self, data):
        """(stamp ns, one tuple per field) of a message in this layout, else None."""
        if len(data) != self.size or data[:2] != _LITTLE_ENDIAN_CDR:
            return None
        items = self._struct.unpack(data)
        stamp_ns = items[1] * 1_000_000_000 + items[2]
        fields = []
        at = 3
        for constant in self._constants:
            if items[at] != constant:
                return None
            at += 1
            if len(fields) < len(self.fields):
                fields.append(items[at:at + self.width])
                at += self.width
        return stamp_ns, tuple(fields)


def pack_float64_array(values, label):
    """std_msgs/Float64MultiArray: `values` with one layout dimension labelled `label`
    (size and stride len(values)), data_offset 0."""
    text = label.encode() + b'\0'
    count = len(values)
    position = 8 + len(text)  # dim count, label length, label
    label_padding = b'\0' * (-position % 4)
    position += len(label_padding) + 16  # size, stride, data_offset, data count
    return b''.join((CDR_LE, struct.pack('<II', 1, len(text)), text, label_padding,
                     struct.pack('<4I', count, count, 0, count), b'\0' * (-position % 8),
                     struct.pack(f'<{count}d', *values)))


def unpack_float64_array(data):
    """(data, label of the first layout dimension or None) of a little-endian XCDR1
    Float64MultiArray, else None (a layout this does not read, or bytes that are not one)."""
    if data[:2] != _LITTLE_ENDIAN_CDR:
        return None
    try:
        (dims,) = _UINT32.unpack_from(data, 4)
        at = 8
        first_label = None
        for dim in range(dims):
            at += -(at - 4) % 4
            (length,) = _UINT32.unpack_from(data, at)
            if length == 0 or at + 4 + length > len(data):
                return None
            if dim == 0:
                first_label = bytes(data[at + 4:at + 3 + length]).decode()
            at += 4 + length
            at += -(at - 4) % 4 + 8  # size, stride
        at += -(at - 4) % 4 + 4  # data_offset
        (count,) = _UINT32.unpack_from(data, at)
        at += 4
        at += -(at - 4) % 8
        if at + 8 * count > len(data):
            return None
        return struct.unpack_from(f'<{count}d', data, at), first_label
    except (struct.error, UnicodeDecodeError):
        return None
