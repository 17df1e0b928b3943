"""A small OpenEXR reader and writer in pure Python + NumPy (zlib from the standard library).

Scope: single-part scanline files with HALF, FLOAT or UINT channels and NONE, RLE, ZIPS or ZIP
compression. That covers what Himalaya's C++ writer (io/src/exr.cpp, OpenEXR's default ZIP,
16 lines per block) and most renderers write by default. Tiled, multi-part, deep, and PIZ / PXR24 /
B44 / DWA files raise ExrError naming what is unsupported. The GPU machine has only torch + numpy,
so this module must not need OpenEXR or OpenImageIO bindings.

    read_exr(path)  -> (H x W x C float32 array, [channel names in file order])
    read_rgb(path)  -> H x W x 3 float32 (R,G,B or X,Y,Z, or Y repeated; see read_rgb)
    write_exr(path, H x W x C array, channels=("R","G","B"), half=True, compression="zip")
"""
import struct
import zlib

import numpy as np

MAGIC = 20000630

_NONE, _RLE, _ZIPS, _ZIP = 0, 1, 2, 3
_COMPRESSION_NAMES = {0: "none", 1: "rle", 2: "zips", 3: "zip", 4: "piz", 5: "pxr24", 6: "b44", 7: "b44a",
                      8: "dwaa", 9: "dwab"}
_LINES_PER_BLOCK = {_NONE: 1, _RLE: 1, _ZIPS: 1, _ZIP: 16}
# pixel type -> (numpy dtype, bytes)
_PIXEL_TYPES = {0: ("<u4", 4), 1: ("<f2", 2), 2: ("<f4", 4)}


class ExrError(ValueError):
    pass


# --------------------------------------------------------------------------------------------------
# Byte-level transforms shared by ZIP/ZIPS/RLE (the OpenEXR predictor and byte interleave)

def _undo_predictor_and_interleave(buf):
    d = np.frombuffer(buf, dtype=np.uint8).copy()
    if d.size == 0:
        return b""
    d[1:] -= np.uint8(128)  # wraps modulo 256
    t = np.cumsum(d, dtype=np.uint8)
    half = (t.size + 1) // 2
    out = np.empty_like(t)
    out[0::2] = t[:half]
    out[1::2] = t[half:]
    return out.tobytes()


def _apply_interleave_and_predictor(raw):
    t = np.frombuffer(raw, dtype=np.uint8)
    if t.size == 0:
        return b""
    inter = np.concatenate([t[0::2], t[1::2]])
    d = inter.copy()
    d[1:] = inter[1:] - inter[:-1] + np.uint8(128)
    return d.tobytes()


def _rle_decode(buf, expected):
    out = bytearray()
    i, n = 0, len(buf)
    while i < n:
        count = struct.unpack_from("b", buf, i)[0]
        i += 1
        if count < 0:
            out += buf[i:i - count]
            i -= count
        else:
            if i >= n:
                raise ExrError("corrupt RLE data")
            out += bytes([buf[i]]) * (count + 1)
            i += 1
    if len(out) != expected:
        raise ExrError("corrupt RLE data (%d bytes instead of %d)" % (len(out), expected))
    return bytes(out)


# --------------------------------------------------------------------------------------------------
# Reading

def _parse_header(data):
    if len(data) < 8:
        raise ExrError("file too short for an EXR header")
    magic, version = struct.unpack_from("<iI", data, 0)
    if magic != MAGIC:
        raise ExrError("not an OpenEXR file (bad magic number)")
    flags = version & ~0xFF
    if version & 0xFF != 2:
        raise ExrError("unsupported EXR version %d" % (version & 0xFF))
    if flags & 0x200:
        raise ExrError("tiled EXR files are unsupported")
    if flags & 0x800:
        raise ExrError("deep EXR files are unsupported")
    if flags & 0x1000:
        raise ExrError("multi-part EXR files are unsupported")
    pos = 8
    attrs = {}
    while True:
        end = data.index(b"\0", pos)
        name = data[pos:end].decode("latin-1")
        pos = end + 1
        if not name:
            break
        end = data.index(b"\0", pos)
        type_name = data[pos:end].decode("latin-1")
        pos = end + 1
        (size,) = struct.unpack_from("<i", data, pos)
        pos += 4
        attrs[name] = (type_name, data[pos:pos + size])
        pos += size
    return attrs, pos


def _parse_channels(blob):
    channels = []
    pos = 0
    while pos < len(blob) and blob[pos] != 0:
        end = blob.index(b"\0", pos)
        name = blob[pos:end].decode("utf-8")
        pos = end + 1
        ptype, _linear, xs, ys = struct.unpack_from("<iB3xii", blob, pos)
        pos += 16
        if ptype not in _PIXEL_TYPES:
            raise ExrError("channel %r has unknown pixel type %d" % (name, ptype))
        if xs != 1 or ys != 1:
            raise ExrError("channel %r is subsampled, which is unsupported" % name)
        channels.append((name, ptype))
    return channels


def read_exr(path):
    """All channels of a scanline EXR as float32 H x W x C, with their names (file order, which
    OpenEXR keeps alphabetical)."""
    with open(path, "rb") as f:
        data = f.read()
    try:
        return _read_exr_bytes(data)
    except ExrError as e:
        raise ExrError("%s: %s" % (path, e)) from None
    except (struct.error, IndexError, ValueError, zlib.error) as e:
        raise ExrError("%s: corrupt or truncated EXR file (%s)" % (path, e)) from None


def _read_exr_bytes(data):
    attrs, pos = _parse_header(data)
    for required in ("channels", "compression", "dataWindow"):
        if required not in attrs:
            raise ExrError("header lacks the %r attribute" % required)
    if "type" in attrs and attrs["type"][1].rstrip(b"\0") not in (b"scanlineimage",):
        raise ExrError("unsupported part type %r" % attrs["type"][1])
    channels = _parse_channels(attrs["channels"][1])
    compression = attrs["compression"][1][0]
    if compression not in _LINES_PER_BLOCK:
        raise ExrError("compression %s is unsupported (only none, rle, zips, zip)" %
                       _COMPRESSION_NAMES.get(compression, str(compression)))
    xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"][1])
    width, height = xmax - xmin + 1, ymax - ymin + 1
    if width <= 0 or height <= 0:
        raise ExrError("empty data window")
    lines = _LINES_PER_BLOCK[compression]
    nblocks = (height + lines - 1) // lines
    offsets = struct.unpack_from("<%dQ" % nblocks, data, pos)

    out = np.zeros((height, width, len(channels)), dtype=np.float32)
    line_bytes = [width * _PIXEL_TYPES[p][1] for _, p in channels]
    row_bytes = sum(line_bytes)
    for off in offsets:
        y, size = struct.unpack_from("<ii", data, off)
        chunk = data[off + 8:off + 8 + size]
        if len(chunk) != size:
            raise ExrError("truncated chunk at y=%d" % y)
        y0 = y - ymin
        if y0 < 0 or y0 >= height:
            raise ExrError("chunk with y=%d outside the data window" % y)
        n = min(lines, height - y0)
        expected = row_bytes * n
        if size == expected:
            raw = chunk  # stored uncompressed (also what a compressor does when it would not shrink)
        elif compression == _NONE:
            raise ExrError("chunk at y=%d has %d bytes, expected %d" % (y, size, expected))
        elif compression == _RLE:
            raw = _undo_predictor_and_interleave(_rle_decode(chunk, expected))
        else:
            raw = _undo_predictor_and_interleave(zlib.decompress(chunk))
        if len(raw) != expected:
            raise ExrError("chunk at y=%d decodes to %d bytes, expected %d" % (y, len(raw), expected))
        # Per line: every channel's `width` values in turn.
        if len({p for _, p in channels}) == 1:  # one pixel type: a single reshape
            dt = _PIXEL_TYPES[channels[0][1]][0]
            block = np.frombuffer(raw, dtype=dt).reshape(n, len(channels), width)
            out[y0:y0 + n] = block.transpose(0, 2, 1)
            continue
        pos = 0
        for line in range(n):
            for c, (_, ptype) in enumerate(channels):
                dt = _PIXEL_TYPES[ptype][0]
                out[y0 + line, :, c] = np.frombuffer(raw, dtype=dt, count=width, offset=pos)
                pos += line_bytes[c]
    return out, [name for name, _ in channels]


def _find(names, wanted):
    # Channel by short name (after the last dot), case-insensitive.
    for i, name in enumerate(names):
        if name.rsplit(".", 1)[-1].upper() == wanted:
            return i
    return None


def read_rgb(path):
    """H x W x 3 float32: channels R,G,B, else X,Y,Z, else a single channel repeated (as OIDN
    reads 1-channel images). Raises ExrError for anything else."""
    img, names = read_exr(path)
    for triple in ("RGB", "XYZ"):
        idx = [_find(names, c) for c in triple]
        if all(i is not None for i in idx):
            return np.ascontiguousarray(img[:, :, idx])
    if len(names) == 1:
        return np.repeat(img, 3, axis=2)
    raise ExrError("%s: no R,G,B or X,Y,Z channels (has %s)" % (path, ", ".join(names)))


# --------------------------------------------------------------------------------------------------
# Writing

def _attr(name, type_name, payload):
    return name.encode() + b"\0" + type_name.encode() + b"\0" + struct.pack("<i", len(payload)) + payload


def write_exr(path, image, channels=("R", "G", "B"), half=True, compression="zip"):
    """Writes H x W x C (C == len(channels)) as a scanline EXR, HALF or FLOAT, compression
    'none', 'zips' or 'zip'. Channels are stored in sorted order, as OpenEXR requires."""
    image = np.asarray(image, dtype=np.float32)
    if image.ndim == 2:
        image = image[:, :, None]
    h, w, c = image.shape
    if c != len(channels):
        raise ValueError("%d channels but %d names" % (c, len(channels)))
    comp = {"none": _NONE, "zips": _ZIPS, "zip": _ZIP}[compression]
    order = sorted(range(c), key=lambda i: channels[i])
    ptype = 1 if half else 2
    dt = "<f2" if half else "<f4"

    chlist = b"".join(channels[i].encode() + b"\0" + struct.pack("<iB3xii", ptype, 0, 1, 1) for i in order) + b"\0"
    header = struct.pack("<iI", MAGIC, 2)
    header += _attr("channels", "chlist", chlist)
    header += _attr("compression", "compression", bytes([comp]))
    header += _attr("dataWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1))
    header += _attr("displayWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1))
    header += _attr("lineOrder", "lineOrder", bytes([0]))
    header += _attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
    header += _attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
    header += _attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
    header += b"\0"

    planar = np.ascontiguousarray(image[:, :, order].astype(dt).transpose(0, 2, 1))  # h x c x w
    lines = _LINES_PER_BLOCK[comp]
    chunks = []
    for y in range(0, h, lines):
        raw = planar[y:y + lines].tobytes()
        if comp != _NONE:
            packed = zlib.compress(_apply_interleave_and_predictor(raw), 6)
            if len(packed) < len(raw):
                raw = packed
        chunks.append(struct.pack("<ii", y, len(raw)) + raw)
    pos = len(header) + 8 * len(chunks)
    offsets = []
    for ch in chunks:
        offsets.append(pos)
        pos += len(ch)
    with open(path, "wb") as f:
        f.write(header)
        f.write(struct.pack("<%dQ" % len(offsets), *offsets))
        for ch in chunks:
            f.write(ch)


def read_size(path):
    """(height, width) from the header alone (reads at most the first 64 KiB)."""
    with open(path, "rb") as f:
        data = f.read(65536)
    try:
        attrs, _ = _parse_header(data)
        xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"][1])
    except ExrError as e:
        raise ExrError("%s: %s" % (path, e)) from None
    except (struct.error, KeyError, ValueError) as e:
        raise ExrError("%s: corrupt EXR header (%s)" % (path, e)) from None
    return ymax - ymin + 1, xmax - xmin + 1
