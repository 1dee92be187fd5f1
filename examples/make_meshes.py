#!/usr/bin/env python3
"""Writes the OBJ meshes of the moving-wall examples (run from anywhere; files land next to
their scenes). Every mesh is closed and consistently oriented: triangles counter-clockwise seen
from outside, so the normals point out (polywall validates this when it loads them)."""

import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def write_obj(path, vertices, triangles, comment):
    with open(os.path.join(HERE, path), "w") as f:
        f.write(f"# {comment}\n# written by examples/make_meshes.py\n")
        for v in vertices:
            f.write("v {:.6f} {:.6f} {:.6f}\n".format(*v))
        for t in triangles:
            f.write("f {} {} {}\n".format(*(i + 1 for i in t)))


def box(lo, hi):
    """Axis-aligned box; vertex i takes hi on axis k when bit k of i is set."""
    vertices = [
        tuple(hi[k] if i >> k & 1 else lo[k] for k in range(3)) for i in range(8)
    ]
    quads = [
        (0, 4, 6, 2),  # -x
        (1, 3, 7, 5),  # +x
        (0, 1, 5, 4),  # -y
        (2, 6, 7, 3),  # +y
        (0, 2, 3, 1),  # -z
        (4, 5, 7, 6),  # +z
    ]
    triangles = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return vertices, triangles


def cylinder(radius, height, segments):
    """Closed cylinder about the z axis from z = 0 to height, capped by fans."""
    vertices = []
    for z in (0.0, height):
        for i in range(segments):
            a = 2.0 * math.pi * i / segments
            vertices.append((radius * math.cos(a), radius * math.sin(a), z))
    bottom, top = 2 * segments, 2 * segments + 1
    vertices += [(0.0, 0.0, 0.0), (0.0, 0.0, height)]
    triangles = []
    for i in range(segments):
        j = (i + 1) % segments
        b0, b1, t0, t1 = i, j, segments + i, segments + j
        triangles += [(b0, b1, t1), (b0, t1, t0)]  # side, normal radial out
        triangles.append((bottom, b1, b0))  # normal -z
        triangles.append((top, t0, t1))  # normal +z
    return vertices, triangles


if __name__ == "__main__":
    # paddle: a blade through the z axis (the rotation axis in the scene), poking out of the water
    write_obj("paddle/paddle.obj", *box((-0.1, -0.01, 0.02), (0.1, 0.01, 0.2)),
              "paddle blade, 0.2 x 0.02 x 0.18 m")
    # wave_tank: a piston reaching through the tank's side walls and floor, so that no fluid
    # sees one of its side faces next to a tank wall (the two walls would both count there)
    write_obj("wave_tank/piston.obj", *box((0.05, -0.02, -0.02), (0.07, 0.14, 0.3)),
              "piston, 0.02 x 0.16 x 0.32 m")
    # spinning_bucket: 48-sided cylinder, used as a container
    write_obj("spinning_bucket/bucket.obj", *cylinder(0.08, 0.2, 48),
              "bucket, radius 0.08 m, height 0.2 m, 48 sides")
