#!/usr/bin/env python3
"""Reference, independent of karman's reader, of one ERA5 pressure level at a site in a NetCDF-4
(HDF5) file of the new CDS layout (valid_time in seconds since 1970, pressure_level): the
reference value of tests/weather.rs
`reanalysis_of_a_netcdf4_file_at_andromedas_launch_matches_h5py`.

Decodes the file with h5py (the HDF5 C library), takes `z`, `t`, `u`, `v` at the time index and
the four grid points around the site, interpolates bilinearly in latitude and longitude and turns
geopotential into geometric altitude as RocketPy does (H = z/g0, r H / (r - H), r the WGS84
geocentric radius at the site's latitude), as scripts/era5_level_by_hand.py does for NetCDF-3.

usage: era5_nc4_level.py FILE.nc SECONDS_SINCE_1970 LAT LON LEVEL_HPA   (needs h5py)
"""
import math
import sys

import h5py

path, seconds, lat, lon, level = sys.argv[1], int(sys.argv[2]), *map(float, sys.argv[3:6])
f = h5py.File(path, "r")
lats, lons = list(f["latitude"][:]), list(f["longitude"][:])
times, levels = list(f["valid_time"][:]), list(f["pressure_level"][:])
ti, li = times.index(seconds), levels.index(level)
i = next(k for k in range(1, len(lats)) if (lats[k - 1] - lat) * (lats[k] - lat) <= 0)
j = next(k for k in range(1, len(lons)) if (lons[k - 1] - lon) * (lons[k] - lon) <= 0)
x1, x2, y1, y2 = lats[i - 1], lats[i], lons[j - 1], lons[j]
out = {}
for nm in "ztuv":
    d = f[nm]
    assert [dim[0].name.lstrip("/") for dim in d.dims] == ["valid_time", "pressure_level", "latitude", "longitude"]
    at = lambda la, lo: float(d[ti, li, la, lo])
    z11, z12, z21, z22 = at(i - 1, j - 1), at(i - 1, j), at(i, j - 1), at(i, j)
    out[nm] = (z11 * (x2 - lat) * (y2 - lon) + z21 * (lat - x1) * (y2 - lon)
               + z12 * (x2 - lat) * (lon - y1) + z22 * (lat - x1) * (lon - y1)) / ((x2 - x1) * (y2 - y1))
A, F = 6378137.0, 1 / 298.257223563
B = A * (1 - F)
c, s = math.cos(math.radians(lat)), math.sin(math.radians(lat))
r = math.sqrt(((c * A * A) ** 2 + (s * B * B) ** 2) / ((c * A) ** 2 + (s * B) ** 2))
h = out["z"] / 9.80665
print("grid", x1, x2, y1, y2)
print("altitude_m %.6f temperature_K %.6f u %.6f v %.6f" % (r * h / (r - h), out["t"], out["u"], out["v"]))
