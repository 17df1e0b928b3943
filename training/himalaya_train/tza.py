"""TZA ("tensor archive", OIDN's weights and dataset container), as oidn-compat.md §1 specifies.

    write_tza(path, [(name, array, layout), ...], dtype="h")   streams tensors to disk
    read_tza(path, mmap=True) -> {name: (array, layout)}        arrays are views of a memmap
"""
import struct

import numpy as np

MAGIC = 0x41D7
_DTYPES = {"f": "<f4", "h": "<f2", "b": "i1", "B": "u1"}


def _pad_to_64(f):
    pos = f.tell()
    pad = (-pos) % 64
    if pad:
        f.write(b"\0" * pad)
    return pos + pad


def write_tza(path, tensors, dtype="h"):
    """Writes an iterable of (name, array, layout) in order. Arrays are converted to `dtype`
    ('h' float16, 'f' float32); layout has one char per dimension ('oihw', 'x', 'hwc')."""
    np_type = _DTYPES[dtype]
    entries = []
    with open(path, "wb") as f:
        f.write(struct.pack("<HBBQ", MAGIC, 2, 0, 0))
        for name, array, layout in tensors:
            a = np.ascontiguousarray(np.asarray(array).astype(np_type))
            if len(layout) != a.ndim:
                raise ValueError("tensor %s: layout %r for %d dimensions" % (name, layout, a.ndim))
            offset = _pad_to_64(f)
            f.write(a.tobytes())
            entries.append((name, a.shape, layout, offset))
        table = _pad_to_64(f)
        f.write(struct.pack("<I", len(entries)))
        for name, shape, layout, offset in entries:
            raw = name.encode("utf-8")
            f.write(struct.pack("<H", len(raw)) + raw)
            f.write(struct.pack("<B", len(shape)) + struct.pack("<%dI" % len(shape), *shape))
            f.write(layout.encode("ascii") + dtype.encode("ascii") + struct.pack("<Q", offset))
        f.seek(4)
        f.write(struct.pack("<Q", table))


def read_tza(path, mmap=True):
    """{name: (array, layout)} in table order. With mmap the arrays are read-only views of the file."""
    data = np.memmap(path, dtype=np.uint8, mode="r") if mmap else np.fromfile(path, dtype=np.uint8)
    size = data.size
    head = bytes(data[:12])
    if len(head) < 12:
        raise ValueError("%s: too short for a TZA file" % path)
    magic, major, _minor, table = struct.unpack("<HBBQ", head)
    if magic != MAGIC or major != 2:
        raise ValueError("%s: not a TZA 2.x file" % path)
    if table + 4 > size:
        raise ValueError("%s: table offset beyond the end of the file" % path)
    blob = bytes(data[table:])
    (count,) = struct.unpack_from("<I", blob, 0)
    pos = 4
    out = {}
    for _ in range(count):
        (n,) = struct.unpack_from("<H", blob, pos)
        pos += 2
        name = blob[pos:pos + n].decode("utf-8")
        pos += n
        ndims = blob[pos]
        pos += 1
        dims = struct.unpack_from("<%dI" % ndims, blob, pos)
        pos += 4 * ndims
        layout = blob[pos:pos + ndims].decode("ascii")
        pos += ndims
        dtype = chr(blob[pos])
        pos += 1
        (offset,) = struct.unpack_from("<Q", blob, pos)
        pos += 8
        if dtype not in _DTYPES:
            raise ValueError("%s: tensor %s has unknown dtype %r" % (path, name, dtype))
        np_type = np.dtype(_DTYPES[dtype])
        count_el = int(np.prod(dims)) if dims else 1
        end = offset + count_el * np_type.itemsize
        if end > size:
            raise ValueError("%s: tensor %s extends beyond the end of the file" % (path, name))
        out[name] = (data[offset:end].view(np_type).reshape(dims), layout)
    return out
