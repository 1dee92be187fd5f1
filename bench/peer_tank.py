"""The peer's hydrostatic-tank metrics (its sph_run.py hydro_analysis) on the last frame of a
polywall run of bench/peer_tank_dfsph.toml (z up, tank [0, 1]^3, r = 0.02):

    target/release/polywall run bench/peer_tank_dfsph.toml --out target/peer_tank --overwrite
    target/ci-venv/bin/python bench/peer_tank.py target/peer_tank

Prints the settled surface, rms and largest speed, the density error near the walls (within
h of the floor or a side), in the bulk and in the surface band, the lowest interior layer's
pressure against rho0 g depth, the bulk fit of p(z), the smallest gaps to the walls and the
bulk's packing."""
import glob
import os
import sys

import numpy as np

RHO0, G, R = 1000.0, 9.81, 0.02
H = 4 * R


def read_ply(path):
    """A binary little-endian PLY of float and uint vertex properties, as polywall writes."""
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    n = int(next(l for l in header if l.startswith("element vertex")).split()[-1])
    kinds = {"float": "<f4", "uint": "<u4"}
    fields = [(l.split()[2], kinds[l.split()[1]]) for l in header if l.startswith("property")]
    return np.frombuffer(data[end:], dtype=np.dtype(fields), count=n)


def main(out_dir):
    last = sorted(glob.glob(os.path.join(out_dir, "frames", "frame_*.ply")))[-1]
    f = read_ply(last)
    x = np.stack([f["x"], f["y"], f["z"]], 1).astype(float)
    v = np.stack([f["vx"], f["vy"], f["vz"]], 1).astype(float)
    rho, p = f["rho"].astype(float), f["p"].astype(float)
    horiz = np.minimum.reduce([x[:, 0], 1 - x[:, 0], x[:, 1], 1 - x[:, 1]])
    near = np.minimum(horiz, x[:, 2]) < H
    top = x[:, 2] > np.percentile(x[:, 2], 99.5) - R
    surface = x[top, 2].mean() + R
    band = ~near & (x[:, 2] > surface - H)
    bulk = ~near & ~band
    err = rho / RHO0 - 1
    speed = np.linalg.norm(v, axis=1)
    print(f"{last}: {len(f)} particles, surface {surface:.4f} m")
    print(f"rms speed {np.sqrt((speed ** 2).mean()):.4f} m/s, largest {speed.max():.3f} m/s")
    for name, m in [("near walls", near), ("bulk", bulk), ("surface band", band)]:
        print(f"density error {name}: mean {100 * err[m].mean():+.3f} %, "
              f"max |e| {100 * np.abs(err[m]).max():.3f} % (n {m.sum()})")
    bottom = (x[:, 2] < x[:, 2].min() + R) & (horiz > H)
    depth = surface - x[bottom, 2].mean()
    slope, intercept = np.polyfit(x[bulk, 2], p[bulk], 1)
    print(f"lowest interior layer: p / rho0 g depth {p[bottom].mean() / (RHO0 * G * depth):.3f}")
    print(f"bulk fit: dp/dz {slope:.0f} Pa/m (-rho0 g = {-RHO0 * G:.0f}), "
          f"at the floor {intercept / (RHO0 * G * surface):.3f} rho0 g H")
    print(f"smallest gap: floor {x[:, 2].min():.4f} m, sides {horiz.min():.4f} m")
    nearest, within = packing(x, bulk)
    print(f"bulk packing: mean nearest neighbour {nearest:.3f} x 2r, "
          f"{within:.1f} neighbours within h (itself excluded)")


def packing(x, sel):
    """Mean nearest-neighbour distance / 2r and mean neighbours within h of the selected
    particles: a liquid's nearest neighbour sits near the spacing 2r, a paired one's closer."""
    nearest, within = [], []
    for i in np.flatnonzero(sel):
        d = np.linalg.norm(x - x[i], axis=1)
        d[i] = np.inf
        nearest.append(d.min())
        within.append((d < H).sum())
    return np.mean(nearest) / (2 * R), np.mean(within)


if __name__ == "__main__":
    main(sys.argv[1])
