"""The stable step of SPEC eq. 7's explicit viscosity on the rest lattice (spacing s = 2r,
h = 2s, Mueller's viscosity kernel lap W = 45 / (pi h^6) (h - r)), in units of s^2 / nu
(docs/method.md (M22)): forward Euler on a_i = nu sum_j V (v_j - v_i) lap W_ij is stable for
dt |lambda| <= 2, lambda(k) = nu sum_j V lap W_ij (cos k.r_ij - 1) the operator's Fourier
modes; Gershgorin's bound dt <= 1 / (nu sum_j V lap W_ij) is what (M22) computes per step.
Compared with (M8)'s 0.125 h^2 / nu. Plain Python."""
import itertools
import math

S = 1.0
H = 2 * S
MASS_SUM = 1.0098  # (M9): m = rho0 s^3 / S, so V = m / rho0 = s^3 / 1.0098


def lap_w(r):
    return 45 / (math.pi * H**6) * (H - r) if r < H else 0.0


NEIGHBOURS = [
    (i, j, k)
    for i, j, k in itertools.product(range(-2, 3), repeat=3)
    if 0 < math.sqrt(i * i + j * j + k * k) * S < H
]
V = S**3 / MASS_SUM
WEIGHTS = [V * lap_w(math.sqrt(i * i + j * j + k * k) * S) for i, j, k in NEIGHBOURS]


def eigenvalue(kx, ky, kz):
    return sum(
        w * (math.cos(kx * i + ky * j + kz * k) - 1)
        for w, (i, j, k) in zip(WEIGHTS, NEIGHBOURS)
    )


def main():
    steps = 24
    grid = [math.pi * n / steps for n in range(steps + 1)]
    lowest = min(eigenvalue(a, b, c) for a in grid for b in grid for c in grid)
    fourier = 2 / abs(lowest)
    gershgorin = 1 / sum(WEIGHTS)
    m8 = 0.125 * H * H
    print(f"lowest mode lambda = {lowest:.4f} nu / s^2")
    print(f"Fourier boundary  dt = {fourier:.4f} s^2 / nu = {fourier / m8:.3f} of (M8)")
    print(f"Gershgorin (M22)  dt = {gershgorin:.4f} s^2 / nu = {gershgorin / m8:.3f} of (M8)")
    print(f"(M8)              dt = {m8:.4f} s^2 / nu")


if __name__ == "__main__":
    main()
