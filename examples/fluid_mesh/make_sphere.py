#!/usr/bin/env python3
"""Writes sphere.obj next to this script: an icosphere of radius 1 about the origin (an
icosahedron subdivided 3 times, 1280 triangles, vertices pushed onto the sphere). Closed and
consistently oriented, normals out; the scene scales and places it."""

import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def icosahedron():
    t = (1.0 + math.sqrt(5.0)) / 2.0
    vertices = [
        (-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0),
        (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
        (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1),
    ]
    faces = [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ]
    return [unit(v) for v in vertices], faces


def unit(v):
    n = math.sqrt(sum(c * c for c in v))
    return tuple(c / n for c in v)


def subdivide(vertices, faces):
    """Splits every triangle into four at its edge midpoints, shared between neighbours."""
    midpoint = {}

    def mid(a, b):
        key = (min(a, b), max(a, b))
        if key not in midpoint:
            p = tuple((vertices[a][k] + vertices[b][k]) / 2.0 for k in range(3))
            vertices.append(unit(p))
            midpoint[key] = len(vertices) - 1
        return midpoint[key]

    out = []
    for a, b, c in faces:
        ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
        out += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    return vertices, out


def main():
    vertices, faces = icosahedron()
    for _ in range(3):
        vertices, faces = subdivide(vertices, faces)
    with open(os.path.join(HERE, "sphere.obj"), "w") as f:
        f.write("# icosphere, radius 1, 1280 triangles, normals out\n")
        f.write("# written by examples/fluid_mesh/make_sphere.py\n")
        for v in vertices:
            f.write("v {:.6f} {:.6f} {:.6f}\n".format(*v))
        for t in faces:
            f.write("f {} {} {}\n".format(*(i + 1 for i in t)))


if __name__ == "__main__":
    main()
