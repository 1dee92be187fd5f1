"""A small, independent reader of Houdini's classic binary geometry (.bgeo, magic "Bgeo",
version 5), optionally gzip-compressed, used by tests/readers.rs to check polywall's bgeo
frames with code that shares nothing with the writer (splashsurf_lib's encoder).

Written from the layout of the classic format as documented by readers such as Disney's
partio (BGEO.cpp): all numbers big endian;
  header: b"Bgeo", b"V", int32 version, then int32 counts: points, primitives, point groups,
          primitive groups, point attributes, vertex attributes, primitive attributes,
          detail attributes;
  per point attribute: uint16 name length, name, uint16 size (components), int32 type
          (0 float, 1 int, 4 indexed string, 5 vector), then the defaults: size x 4 bytes
          (for indexed strings: int32 count and that many uint16-length strings);
  per point: P as 4 float32 (x, y, z, w), then each attribute's size x 4 bytes in order;
  primitives (none here: a file with primitives is refused), then the trailer 0x00 0xff.
No pip package reads this format independently of splashsurf (pip's `partio` has no
installable distribution here), hence this file.

Usage: python bgeo_reader.py FILE  -> JSON on stdout:
  {"points": N, "P": [[x,y,z,w],...], "attributes": {name: {"type": t, "size": s,
   "values": [...]}}}
"""

import gzip
import json
import struct
import sys

TYPES = {0: "float", 1: "int", 4: "index", 5: "vector"}


class Reader:
    def __init__(self, data):
        self.data = data
        self.pos = 0

    def take(self, n):
        if self.pos + n > len(self.data):
            raise ValueError(f"truncated at byte {self.pos} (wanted {n} more)")
        b = self.data[self.pos:self.pos + n]
        self.pos += n
        return b

    def unpack(self, fmt):
        return struct.unpack(">" + fmt, self.take(struct.calcsize(">" + fmt)))


def read_bgeo(path):
    with open(path, "rb") as f:
        data = f.read()
    if data[:2] == b"\x1f\x8b":
        data = gzip.decompress(data)
    r = Reader(data)
    if r.take(4) != b"Bgeo":
        raise ValueError("not a classic bgeo file (magic)")
    if r.take(1) != b"V":
        raise ValueError("not a classic bgeo file (version char)")
    (version,) = r.unpack("i")
    if version != 5:
        raise ValueError(f"unsupported version {version}")
    (n_points, n_prims, n_point_groups, n_prim_groups,
     n_point_attr, n_vertex_attr, n_prim_attr, n_detail_attr) = r.unpack("8i")
    if n_prims or n_point_groups or n_prim_groups or n_vertex_attr or n_prim_attr or n_detail_attr:
        raise ValueError("primitives, groups and non-point attributes are not supported")
    attrs = []
    for _ in range(n_point_attr):
        (name_len,) = r.unpack("H")
        name = r.take(name_len).decode("ascii")
        (size,) = r.unpack("H")
        (typ,) = r.unpack("i")
        typ &= 0xFF  # high bits are flags in some writers
        if typ not in TYPES:
            raise ValueError(f"attribute {name}: unknown type {typ}")
        if TYPES[typ] == "index":
            (n_strings,) = r.unpack("i")
            for _ in range(n_strings):
                (sl,) = r.unpack("H")
                r.take(sl)
        else:
            r.take(4 * size)  # defaults
        attrs.append((name, TYPES[typ], size))
    P = []
    values = {name: [] for name, _, _ in attrs}
    for _ in range(n_points):
        P.append(list(r.unpack("4f")))
        for name, typ, size in attrs:
            fmt = f"{size}i" if typ in ("int", "index") else f"{size}f"
            v = list(r.unpack(fmt))
            values[name].append(v[0] if size == 1 else v)
    trailer = r.take(2)
    if trailer != b"\x00\xff":
        raise ValueError(f"bad trailer {trailer!r}")
    if r.pos != len(data):
        raise ValueError(f"{len(data) - r.pos} bytes after the trailer")
    return {
        "points": n_points,
        "P": P,
        "attributes": {name: {"type": typ, "size": size, "values": values[name]}
                       for name, typ, size in attrs},
    }


if __name__ == "__main__":
    json.dump(read_bgeo(sys.argv[1]), sys.stdout)
