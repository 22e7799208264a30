"""PNG validation with the standard library only (so the check does not trust the library
that wrote the file): signature, chunk CRCs, IHDR/IDAT/IEND order, the zlib stream's size,
every scanline's filter byte, and a count of distinct pixel colours."""

import struct
import zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"
# Bytes per pixel for 8-bit samples, by colour type: grey, RGB, palette, grey+alpha, RGBA.
BYTES_PER_PIXEL = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


class PngError(Exception):
    pass


def _chunks(data):
    pos = len(SIGNATURE)
    while pos < len(data):
        if pos + 8 > len(data):
            raise PngError(f"truncated chunk header at byte {pos}")
        length, ctype = struct.unpack(">I4s", data[pos:pos + 8])
        end = pos + 12 + length
        if end > len(data):
            raise PngError(f"chunk {ctype!r} at byte {pos} runs past the end of the file")
        body = data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:end])
        if zlib.crc32(ctype + body) & 0xFFFFFFFF != crc:
            raise PngError(f"bad CRC in chunk {ctype!r} at byte {pos}")
        yield ctype, body
        pos = end


def _paeth(a, b, c):
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def _unfilter(ftype, line, prev, bpp):
    out = bytearray(line)
    n = len(out)
    if ftype == 1:
        for i in range(bpp, n):
            out[i] = (out[i] + out[i - bpp]) & 0xFF
    elif ftype == 2:
        for i in range(n):
            out[i] = (out[i] + prev[i]) & 0xFF
    elif ftype == 3:
        for i in range(n):
            left = out[i - bpp] if i >= bpp else 0
            out[i] = (out[i] + ((left + prev[i]) >> 1)) & 0xFF
    elif ftype == 4:
        for i in range(n):
            left = out[i - bpp] if i >= bpp else 0
            upleft = prev[i - bpp] if i >= bpp else 0
            out[i] = (out[i] + _paeth(left, prev[i], upleft)) & 0xFF
    return out


def check_png(path, enough_colours=None):
    """Validates the PNG at `path`; returns (width, height, distinct colours). With
    `enough_colours`, decoding stops once that many colours are found."""
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(SIGNATURE):
        raise PngError("no PNG signature")
    chunks = list(_chunks(data))
    if not chunks or chunks[0][0] != b"IHDR":
        raise PngError("the first chunk is not IHDR")
    if chunks[-1][0] != b"IEND":
        raise PngError("the last chunk is not IEND")
    width, height, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", chunks[0][1])
    if width == 0 or height == 0:
        raise PngError(f"empty image {width}x{height}")
    if depth != 8 or ctype not in BYTES_PER_PIXEL or interlace != 0:
        raise PngError(f"unsupported PNG: bit depth {depth}, colour type {ctype}, interlace {interlace}")
    raw = zlib.decompress(b"".join(body for t, body in chunks if t == b"IDAT"))
    bpp = BYTES_PER_PIXEL[ctype]
    stride = width * bpp
    if len(raw) != height * (stride + 1):
        raise PngError(f"image data has {len(raw)} bytes, {width}x{height} needs {height * (stride + 1)}")
    filters = raw[::stride + 1]
    if any(f > 4 for f in filters):
        raise PngError("a scanline has an unknown filter type")
    colours = set()
    prev = bytearray(stride)
    for r in range(height):
        start = r * (stride + 1)
        line = _unfilter(raw[start], raw[start + 1:start + 1 + stride], prev, bpp)
        colours.update(bytes(line[i:i + bpp]) for i in range(0, stride, bpp))
        if enough_colours is not None and len(colours) >= enough_colours:
            break
        prev = line
    return width, height, len(colours)


def text_chunks(path):
    """The PNG's uncompressed text chunks (tEXt: Latin-1 keyword, NUL, Latin-1 text) as a dict;
    the report writes a figure's facts there for a test to check (e.g. a zoomed time axis)."""
    with open(path, "rb") as f:
        data = f.read()
    if not data.startswith(SIGNATURE):
        raise PngError("no PNG signature")
    texts = {}
    for ctype, body in _chunks(data):
        if ctype == b"tEXt":
            key, sep, value = body.partition(b"\0")
            if not sep:
                raise PngError("a tEXt chunk without its NUL separator")
            texts[key.decode("latin-1")] = value.decode("latin-1")
    return texts
