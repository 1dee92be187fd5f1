"""The peer's hydrostatic-tank metrics (its sph_run.py hydro_analysis) on the last frame of a
polywall run of bench/peer_tank_dfsph.toml (z up, tank [0, 1]^3, r = 0.02):

    target/release/polywall run bench/peer_tank_dfsph.toml --out target/peer_tank --overwrite
    target/ci-venv/bin/python bench/peer_tank.py target/peer_tank

Prints, for the last frame, the settled surface, rms and largest speed, the density error near
the walls (within h of the floor or a side), in the bulk and in the surface band, the lowest
interior layer's pressure against rho0 g depth, the bulk fit of p(z), the smallest gaps to the
walls, the nearest pair of all particles (issue 13: none closer than r) and the bulk's packing; then the mean and range of the main figures over the frames of
the last 0.5 s (the peer's hydro_window: 11 snapshots over 2.5-3 s), since one frame's
pressure and speed are those of one step."""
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


def frame_time(path):
    """The simulated time a frame's header records."""
    head = open(path, "rb").read(4096).split(b"end_header")[0].decode()
    return float(next(l.split()[-1] for l in head.splitlines() if l.startswith("comment polywall time")))


def metrics(f, with_packing):
    """The peer's figures of one frame, by name (the bulk's packing, an O(n^2) search, only
    `with_packing`)."""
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
    m = {"particles": len(f), "surface": surface, "rms": np.sqrt((speed ** 2).mean()),
         "largest": speed.max()}
    for name, sel in [("near", near), ("bulk", bulk), ("band", band)]:
        m[name + "_mean"], m[name + "_max"] = 100 * err[sel].mean(), 100 * np.abs(err[sel]).max()
        m[name + "_n"] = sel.sum()
    bottom = (x[:, 2] < x[:, 2].min() + R) & (horiz > H)
    m["lowest"] = p[bottom].mean() / (RHO0 * G * (surface - x[bottom, 2].mean()))
    slope, intercept = np.polyfit(x[bulk, 2], p[bulk], 1)
    m["dpdz"], m["floor"] = slope, intercept / (RHO0 * G * surface)
    m["gap_floor"], m["gap_side"] = x[:, 2].min(), horiz.min()
    m["nearest_pair"] = nearest_pair(x) / R
    if with_packing:
        m["nearest"], m["within"] = packing(x, bulk)
    return m


def main(out_dir):
    frames = sorted(glob.glob(os.path.join(out_dir, "frames", "frame_*.ply")))
    last = frames[-1]
    # the peer's hydro_window: the frames of the last 0.5 s, the last one with its packing
    end = frame_time(last)
    in_window = [p for p in frames if frame_time(p) >= end - 0.5 - 1e-6]
    window = [metrics(read_ply(p), p == last) for p in in_window]
    m = window[-1]
    print(f"{last}: {m['particles']} particles, surface {m['surface']:.4f} m")
    print(f"rms speed {m['rms']:.4f} m/s, largest {m['largest']:.3f} m/s")
    for name, key in [("near walls", "near"), ("bulk", "bulk"), ("surface band", "band")]:
        print(f"density error {name}: mean {m[key + '_mean']:+.3f} %, "
              f"max |e| {m[key + '_max']:.3f} % (n {m[key + '_n']})")
    print(f"lowest interior layer: p / rho0 g depth {m['lowest']:.3f}")
    print(f"bulk fit: dp/dz {m['dpdz']:.0f} Pa/m (-rho0 g = {-RHO0 * G:.0f}), "
          f"at the floor {m['floor']:.3f} rho0 g H")
    print(f"smallest gap: floor {m['gap_floor']:.4f} m, sides {m['gap_side']:.4f} m")
    print(f"nearest pair of all particles: {m['nearest_pair']:.3f} r")
    print(f"bulk packing: mean nearest neighbour {m['nearest']:.3f} x 2r, "
          f"{m['within']:.1f} neighbours within h (itself excluded)")
    print(f"over the last 0.5 s ({len(window)} frames), mean (least-largest):")
    for key, label, fmt in [("rms", "rms speed, m/s", ".4f"), ("near_mean", "near-wall mean, %", "+.3f"),
                            ("near_max", "near-wall max |e|, %", ".2f"),
                            ("bulk_max", "bulk max |e|, %", ".3f"),
                            ("nearest_pair", "nearest pair, r", ".3f"),
                            ("lowest", "lowest layer / rho0 g depth", ".3f"),
                            ("dpdz", "bulk dp/dz, Pa/m", ".0f"), ("floor", "bulk fit at the floor", ".3f")]:
        vals = np.array([w[key] for w in window])
        print(f"  {label}: {vals.mean():{fmt}} ({vals.min():{fmt}} - {vals.max():{fmt}})")


def nearest_pair(x):
    """The smallest distance between two particles, the free surface included (in blocks of
    rows, so that the distance matrix stays small)."""
    best = np.inf
    for start in range(0, len(x), 500):
        d = np.linalg.norm(x[start:start + 500, None, :] - x[None, :, :], axis=2)
        rows = np.arange(len(d))
        d[rows, start + rows] = np.inf
        best = min(best, d.min())
    return best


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
