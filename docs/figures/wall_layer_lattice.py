"""The wall layer of a cubic lattice (spacing 2r, h = 4r, poly6, mass from the lattice sum)
next to a flat wall at distance r, against the exact wall density F_rho: the layer's fluid sum,
F_rho, their total, and d rho_i / dz_i with the neighbours fixed (docs/dfsph.md, "Why the guard
holds the wall layer"). Units: rho0 = 1, h = 1."""
import math

H = 1.0
S = H / 2  # lattice spacing 2r
R = S / 2
C = 315 / (64 * math.pi * H**9)


def w(q2):
    return C * (H * H - q2) ** 3 if q2 < H * H else 0.0


def dw_dz(x, y, z):
    """d/dz_i of W(|x_i - x_j|) for x_j - x_i = (x, y, z)."""
    q2 = x * x + y * y + z * z
    return C * 3 * (H * H - q2) ** 2 * 2 * z if q2 < H * H else 0.0


def plane_integral(t):
    return 315 / (256 * H**9) * (H * H - t * t) ** 4 if t < H else 0.0


def f_rho(d, n=4000):
    return sum(plane_integral(d + (H - d) * (k + 0.5) / n) for k in range(n)) * (H - d) / n


sites = [(i, j, k) for i in range(-3, 4) for j in range(-3, 4) for k in range(-3, 4)]
lattice_sum = sum(w((i * S) ** 2 + (j * S) ** 2 + (k * S) ** 2) for i, j, k in sites) * S**3
m = S**3 / lattice_sum
layer = [(i, j, k) for i, j, k in sites if k >= 0]
fluid = sum(m * w((i * S) ** 2 + (j * S) ** 2 + (k * S) ** 2) for i, j, k in layer)
grad = sum(m * dw_dz(i * S, j * S, k * S) for i, j, k in layer)
print(f"lattice sum {lattice_sum:.4f}; wall layer at d = r: fluid {fluid:.4f}, F_rho {f_rho(R):.4f}, "
      f"total {fluid + f_rho(R):.4f}")
print(f"d rho_i/dz_i = fluid {grad:+.4f} + wall {-plane_integral(R):+.4f} = {grad - plane_integral(R):+.4f}; "
      f"(M1) balances a uniform pressure if dF/dd = {-2 * grad:.4f}")

# The wall layer's density as one particle moves along the normal, its neighbours fixed on the
# lattice: with the exact F_rho, and with the lattice-consistent profile (the same lattice
# continued behind the wall, averaged along it: a midpoint sum of plane integrals); beside it an
# interior particle moved as far from its site (docs/dfsph.md, "The wall layer's density is flat
# along the normal").
others = [(i, j, k) for i, j, k in sites if (i, j, k) != (0, 0, 0)]
layer_others = [(i, j, k) for i, j, k in others if k >= 0]


def f_lattice(d):
    return S * sum(plane_integral(d + R + k * S) for k in range(4)) / lattice_sum


def moved_sum(points, dz):
    return m * w(0.0) + sum(m * w((i * S) ** 2 + (j * S) ** 2 + (k * S - dz) ** 2) for i, j, k in points)


print("d / r | interior moved by r - d | wall layer, exact F_rho | wall layer, lattice profile")
for dd in [1.2, 1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1]:
    d = dd * R
    fluid = moved_sum(layer_others, d - R)
    print(f"{dd:.1f} | {moved_sum(others, d - R):.4f} | {fluid + f_rho(d):.4f} | {fluid + f_lattice(d):.4f}")
