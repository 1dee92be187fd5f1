"""The central-force viscosity a_i = 10 nu sum_j V (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) grad W_ij
(Monaghan's form, SPlisHSPlasH's "standard" viscosity; zero for every rigid rotation) on the
rest lattice (spacing s = 2r, h = 2s, V = s^3 / 1.0098 by (M9)), against nu lap v for long
shear waves v = u cos(k . x), k -> 0: the ratio by the wave's direction k and polarisation u,
with the spiky gradient and with poly6's, and SPEC eq. 7 (Mueller's lap W) for comparison.
A ratio of 1 is exact; the central form on this coarse lattice is anisotropic. Plain Python."""
import itertools
import math

S = 1.0
H = 2 * S
V = S**3 / 1.0098
K = 1e-3  # a long wave


def spiky_grad(r):
    return 45 / (math.pi * H**6) * (H - r) ** 2 if r < H else 0.0


def poly6_grad(r):
    return 945 / (32 * math.pi * H**9) * r * (H * H - r * r) ** 2 if r < H else 0.0


def lap_w(r):
    return 45 / (math.pi * H**6) * (H - r) if r < H else 0.0


def neighbours():
    n = math.ceil(H / S)
    for i, j, k in itertools.product(range(-n, n + 1), repeat=3):
        x = (i * S, j * S, k * S)
        r = math.sqrt(sum(c * c for c in x))
        if 0 < r < H:
            yield x, r


def dot(a, b):
    return sum(p * q for p, q in zip(a, b))


def central(u, kd, grad):
    """(a . u) / (-k^2) for particle i at the origin, v_i = u, v_j = u cos(k kd . x_j)."""
    a = [0.0, 0.0, 0.0]
    for x, r in neighbours():
        vij = [c * (1 - math.cos(K * dot(kd, x))) for c in u]
        xij = [-c for c in x]  # x_i - x_j
        coef = 10 * V * dot(vij, xij) / (r * r + 0.01 * H * H) * -grad(r) / r
        a = [p + coef * q for p, q in zip(a, xij)]
    return dot(a, u) / (-K * K)


def eq7(kd):
    return sum(V * (math.cos(K * dot(kd, x)) - 1) * lap_w(r) for x, r in neighbours()) / (-K * K)


h = 1 / math.sqrt(2)
CASES = {
    "u = x, k along z": ((1, 0, 0), (0, 0, 1)),
    "u = x, k along (0, 1, 1)": ((1, 0, 0), (0, h, h)),
    "u = (1, 1, 0), k along (1, -1, 0)": ((h, h, 0), (h, -h, 0)),
}
for name, (u, kd) in CASES.items():
    print(
        f"{name}: central (spiky) {central(u, kd, spiky_grad):.3f}, "
        f"central (poly6) {central(u, kd, poly6_grad):.3f}, eq. 7 {eq7(kd):.3f}"
    )
