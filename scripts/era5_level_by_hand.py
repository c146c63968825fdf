#!/usr/bin/env python3
"""Hand computation, independent of karman's reader, of one ERA5 pressure level at a site: the
reference value of tests/weather.rs `reanalysis_level_matches_a_hand_computation`.

Reads the NetCDF-3 header with `struct` only (Unidata's classic-format specification), takes the
packed shorts of `z`, `t`, `u`, `v` at the time index and the four grid points around the site,
unpacks them (scale_factor, add_offset), interpolates bilinearly in latitude and longitude and
turns geopotential into geometric altitude as RocketPy does (H = z/g0, r H / (r - H), r the WGS84
geocentric radius at the site's latitude).

usage: era5_level_by_hand.py FILE.nc HOURS_SINCE_1900 LAT LON LEVEL_HPA
"""
import math
import struct
import sys

path, hours, lat, lon, level = sys.argv[1], float(sys.argv[2]), *map(float, sys.argv[3:6])
b = open(path, "rb").read()
assert b[:3] == b"CDF", "not NetCDF-3"
ver, pos = b[3], 8


def u32():
    global pos
    pos += 4
    return struct.unpack(">I", b[pos - 4:pos])[0]


def name():
    global pos
    n = u32()
    s = b[pos:pos + n].decode()
    pos += (n + 3) // 4 * 4
    return s


SIZE = {1: 1, 2: 1, 3: 2, 4: 4, 5: 4, 6: 8}
FMT = {1: "b", 2: "c", 3: "h", 4: "i", 5: "f", 6: "d"}


def atts():
    global pos
    u32()
    out = {}
    for _ in range(u32()):
        k, t, n = name(), u32(), u32()
        raw = b[pos:pos + n * SIZE[t]]
        pos += (n * SIZE[t] + 3) // 4 * 4
        out[k] = raw.decode() if t == 2 else struct.unpack(">%d%s" % (n, FMT[t]), raw)
    return out


dims = []
u32()
for _ in range(u32()):
    dims.append((name(), u32()))
atts()
var = {}
u32()
for _ in range(u32()):
    nm = name()
    ids = [u32() for _ in range(u32())]
    a = atts()
    t, _vsize = u32(), u32()
    begin = u32() if ver == 1 else struct.unpack(">Q", b[pos:pos + 8])[0]
    pos += 4 if ver == 1 else 8
    var[nm] = (ids, a, t, begin)


def values(nm):
    ids, a, t, begin = var[nm]
    n = math.prod(dims[i][1] for i in ids)
    return struct.unpack(">%d%s" % (n, FMT[t]), b[begin:begin + n * SIZE[t]]), a


lats, lons = values("latitude")[0], values("longitude")[0]
levels, times = values("level")[0], values("time")[0]
ti, li = times.index(hours), levels.index(level)
i = next(k for k in range(1, len(lats)) if (lats[k - 1] - lat) * (lats[k] - lat) <= 0)
j = next(k for k in range(1, len(lons)) if (lons[k - 1] - lon) * (lons[k] - lon) <= 0)
na, no, nl = len(lats), len(lons), len(levels)
x1, x2, y1, y2 = lats[i - 1], lats[i], lons[j - 1], lons[j]
out = {}
for nm in "ztuv":
    raw, a = values(nm)
    at = lambda la, lo: raw[((ti * nl + li) * na + la) * no + lo] * a["scale_factor"][0] + a["add_offset"][0]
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
