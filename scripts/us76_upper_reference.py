#!/usr/bin/env python3
"""Independent reference for the U.S. Standard Atmosphere 1976 above 86 km.

Integrates the standard's number-density equations (NOAA/NASA/USAF, U.S. Standard Atmosphere,
1976, sec. 1.3: its Eqs. for N2, O, O2, Ar, He with molecular and eddy diffusion, the
vertical-flux terms of its Table 7 and the thermal diffusion of He; the eddy term's weight is M0
to 100 km and, above, the mean mass of each species' diffusion background: N2 for O and O2,
N2 + O + O2 for Ar and He; H by the flux equation from
500 km down to 150 km, diffusive equilibrium above) with scipy's DOP853 at rtol 1e-12 on every
segment between the standard's joins, and prints T, p, rho, N and M on a grid as CSV.

Written for karman from the standard's text, independently of src/atmosphere.rs (which uses a
fixed-step Runge-Kutta and a C1 table); tests/atmosphere.rs compares the two.

Usage: python3 scripts/us76_upper_reference.py > tests/data/us76_upper_reference.csv
(needs numpy and scipy).
"""
import numpy as np
from scipy.integrate import solve_ivp

R = 8.31432e3  # J/(kmol K)
G0 = 9.80665
R0 = 6356.766  # km
NA = 6.022169e26  # 1/kmol
KB = R / NA
M0 = 28.9644
MASS = dict(N2=28.0134, O=15.9994, O2=31.9988, Ar=39.948, He=4.0026, H=1.00797)
ALPHA = dict(O=0.0, O2=0.0, Ar=0.0, He=-0.40, H=-0.25)
A = dict(O=6.986e20, O2=4.863e20, Ar=4.487e20, He=1.7e21, H=3.305e21)
B = dict(O=0.75, O2=0.75, Ar=0.87, He=0.691, H=0.5)
Q = dict(O=-5.809644e-4, O2=1.366212e-4, Ar=9.434079e-5, He=-2.457369e-4)
U = dict(O=56.90311, O2=86.0, Ar=86.0, He=86.0)
W = dict(O=2.706240e-5, O2=8.333333e-5, Ar=8.333333e-5, He=6.666667e-4)
Q_O, U_O, W_O = -3.416248e-3, 97.0, 5.008765e-4
SPECIES = ["N2", "O", "O2", "Ar", "He"]
N86 = [1.129794e20, 8.6e16, 3.030898e19, 1.351400e18, 7.5817e14]
H500, PHI = 8.0e10, 7.2e11


def temperature(z):
    """Kinetic temperature [K] and slope [K/km] at z [km] (the standard's four segments)."""
    if z < 91:
        return 186.8673, 0.0
    if z < 110:
        s = (z - 91) / -19.9429
        r = np.sqrt(1 - s * s)
        return 263.1905 - 76.3232 * r, -76.3232 * (-s / r) / -19.9429
    if z < 120:
        return 240 + 12 * (z - 110), 12.0
    xi = (z - 120) * (R0 + 120) / (R0 + z)
    e = np.exp(-0.01875 * xi)
    return 1000 - 640 * e, 640 * 0.01875 * ((R0 + 120) / (R0 + z)) ** 2 * e


def gravity(z):
    return G0 * (R0 / (R0 + z)) ** 2


def eddy(z):
    if z < 95:
        return 120.0
    if z < 115:
        return 120.0 * np.exp(1 - 400 / (400 - (z - 95) ** 2))
    return 0.0


def rhs(z, y):
    """d ln n_i / dz [1/km]; segments end on the joins, so z <= 100 means the mixed branch."""
    n = np.exp(y)
    t, dt = temperature(z)
    g = gravity(z) * 1e3 / (R * t)
    k = eddy(z)
    mixed = M0 if z <= 100 else MASS["N2"]
    out = np.empty(5)
    out[0] = -dt / t - mixed * g
    for j, s in enumerate(SPECIES[1:], 1):
        if k > 0:
            if s in ("O", "O2"):
                nb, weight = n[0], mixed
            else:
                nb = n[0] + n[1] + n[2]
                mean = (n[0] * MASS["N2"] + n[1] * MASS["O"] + n[2] * MASS["O2"]) / nb
                weight = M0 if z <= 100 else mean
            d = A[s] / nb * (t / 273.15) ** B[s]
            w = d / (d + k)
            f = g * w * (MASS[s] + weight * k / d) + w * ALPHA[s] * dt / t
        else:
            f = g * MASS[s] + ALPHA[s] * dt / t
        v = 0.0
        if z <= 150:
            v = Q[s] * (z - U[s]) ** 2 * np.exp(-W[s] * (z - U[s]) ** 3)
            if s == "O" and z <= 97:
                v += Q_O * (U_O - z) ** 2 * np.exp(-W_O * (U_O - z) ** 3)
        out[j] = -dt / t - f - v
    return out


JOINS = [86, 91, 95, 97, 100, 110, 115, 120, 150, 500, 1000]
SEGMENTS = []
y = np.log(N86)
for z0, z1 in zip(JOINS[:-1], JOINS[1:]):
    sol = solve_ivp(rhs, (z0, z1), y, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    SEGMENTS.append((z0, z1, sol.sol))
    y = sol.y[:, -1]


def major(z):
    for z0, z1, s in SEGMENTS:
        if z0 <= z <= z1:
            return np.exp(s(z))
    raise ValueError(z)


def rhs_h(z, y):
    t, dt = temperature(z)
    g = gravity(z) * 1e3 / (R * t)
    out = -y[0] * ((1 + ALPHA["H"]) * dt / t + MASS["H"] * g)
    if z <= 500:
        d = A["H"] / major(z).sum() * (t / 273.15) ** B["H"]
        out -= PHI / d * 1e3
    return [out]


H_DOWN = solve_ivp(rhs_h, (500, 150), [H500], method="DOP853", rtol=1e-12, atol=1e-3,
                   dense_output=True).sol
H_UP = solve_ivp(rhs_h, (500, 1000), [H500], method="DOP853", rtol=1e-12, atol=1e-3,
                 dense_output=True).sol


def state(z):
    n = list(major(z))
    n.append(0.0 if z < 150 else float((H_DOWN if z <= 500 else H_UP)(z)[0]))
    n = np.array(n)
    t, _ = temperature(z)
    total = n.sum()
    mass = (n * np.array([MASS[s] for s in SPECIES + ["H"]])).sum()
    return t, total * KB * t, mass / NA, total, mass / total


if __name__ == "__main__":
    grid = list(np.arange(86, 200, 1.0)) + list(np.arange(200, 1000.001, 5.0))
    print("z_km,temperature_K,pressure_Pa,density_kg_m3,number_density_m3,molar_mass_kg_kmol")
    for z in grid:
        t, p, rho, total, m = state(float(z))
        print(f"{z:.1f},{t:.6f},{p:.9e},{rho:.9e},{total:.9e},{m:.7f}")
