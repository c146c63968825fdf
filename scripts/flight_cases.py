#!/usr/bin/env python3
"""Write the eight recorded-flight validation cases (problems/validation/flights/*.toml).

Every number is RocketPy's flight notebook's (RocketPy-Team/RocketPy, commit d41dd11e,
docs/examples/<rocket>_flight_sim.ipynb), converted here to karman's vehicle file: positions from
RocketPy's rocket coordinates (tail_to_nose or nose_to_tail) to metres from the nose tip; the
motor's grains (density, radii, height, number, separation) to the propellant mass and a solid
cylinder at the grains' centre of mass; a motor dry mass added to the dry airframe with the
parallel-axis theorem; RocketPy's rail-button rule (free after rail_length - |nozzle - upper
button| of travel) to [launch] upper_button_offset. Run from the repository root:
    python3 scripts/flight_cases.py
"""
import math
import os

SHARED = "../../../../shared/data/flights"
NOTEBOOK = "RocketPy-Team/RocketPy, commit d41dd11e, docs/examples/{}_flight_sim.ipynb"
COMPARISON = SHARED + "/datcom/apogee_comparison_training.csv"

# One rule for every rocket, set before any comparison:
# - fin section: RocketPy's Missile DATCOM decks (docs/examples/datcom/comparison_data/rockets/
#   <rocket>_coast_for005.dat) give every fin set SECTYP = HEX, ZUPPER = ZLOWER = 0.01 (total
#   thickness 2 % of the chord), LMAXU = LMAXL = 0.05 (5 % bevels), LER = 0: a double wedge with
#   sharp edges; karman's fin has one thickness, so 2 % and 5 % of the ROOT chord.
# - surface: OpenRocket's default finish, regular paint (60 um), on every component.
# - rail buttons: two per rocket at RocketPy's positions (the notebooks give no size): 1010-size
#   buttons, 11.3 mm outer diameter, 9.5 mm above the body.
THICKNESS_RATIO = 0.02
BEVEL_RATIO = 0.05
BUTTON_D, BUTTON_H = 0.0113, 0.0095
# [atmosphere] sections (the reanalysis route of the vehicle file); False flies US76.
ATMOSPHERE = True


def grains(n, rho, ro, ri, h, sep):
    m = n * rho * math.pi * (ro**2 - ri**2) * h
    return m, n * h + (n - 1) * sep


R = {}

# tail_to_nose unless said: x_karman = nose_tip - x_rocketpy
R["andromeda"] = dict(
    name="Andromeda (UPWR, EuRoC 2022)", tip=2.4996, csys=1, radius=0.07535,
    nose=("haack", 0.3, 0.0), body=[("tube", 2.1996)], tail=None,
    fins=dict(n=3, span=0.185, root=0.23, tip=0.11, pos=0.3546, sweep_angle=None),
    mass=20.9767, inertia=(11.249, 0.12377), cg=1.3998,
    motor=dict(file=SHARED + "/rockets/andromeda/thrust_curve.csv", csv=True, pos=0.0,
               g=grains(1, 1468.9079097925262, 0.0375, 0.01875, 0.893, 0), gcm=0.5613903872259161,
               nozzle_r=0.028125, dry=0.0, dry_cm=0.5, mcsys=1),
    buttons=(1.5998, 0.8998), rail=12.0, incl=84.0, heading=133.0, elev=160.0,
    lat=39.388692, lon=-8.287814, time="2022-10-14T13:00:00Z", local="2022-10-14 14:00 Portugal (UTC+1)",
    weather="euroc_2022_all_windows.nc",
    drag=dict(power_off=SHARED + "/rockets/andromeda/drag_coefficient.csv"),
    rp="andromeda",
)
R["astra"] = dict(
    name="Astra (EuRoC 2022)", tip=2.5214, csys=1, radius=0.047,
    nose=("haack", 0.27, 0.0), body=None, tail=None,
    fins=dict(n=4, span=0.117, root=0.2, tip=0.118, pos=0.9134, sweep_angle=None),
    mass=10.6462, inertia=(6.6986, 0.040824), cg=1.3957,
    motor=dict(file=SHARED + "/motors/cesaroni/Cesaroni_4263L1350-P.eng", csv=False, pos=0.7146163949,
               g=grains(1, 1256.7753406541794, 0.0375, 0.01875, 0.486, 0), gcm=0.243,
               nozzle_r=0.028125, dry=0.0, dry_cm=0.0, mcsys=1),
    buttons=(1.5957, 1.1957), rail=12.0, incl=84.0, heading=133.0, elev=160.0,
    lat=39.3897, lon=-8.2889639, time="2022-10-13T15:00:00Z", local="2022-10-13 16:00 Portugal (UTC+1)",
    weather="euroc_2022_all_windows.nc",
    drag=dict(power_off=SHARED + "/rockets/astra/drag_coefficient.csv"),
    rp="astra",
)
R["bella_lui"] = dict(
    name="Bella Lui (EPFL Rocket Team, 2020)", tip=1.3 + 0.242, csys=1, radius=0.156 / 2,
    nose=("tangent_ogive", 0.242, 0.0), body=None, tail=(0.156 / 2, 0.135 / 2, 0.05, -1.0856),
    fins=dict(n=3, span=0.2, root=0.28, tip=0.125, pos=-0.75, sweep_angle=None),
    mass=18.227 - 0.001, inertia=(0.78267, 0.064244), cg=0.0,
    motor=dict(file=SHARED + "/motors/aerotech/AeroTech_K828FJ.eng", csv=False, pos=-1.1356,
               g=grains(3, 782.4, 85.598 / 2000, 33.147 / 1000, 152.4 / 1000, 3 / 1000), gcm=0.3,
               nozzle_r=44.45 / 1000, dry=0.001, dry_cm=0.3, mcsys=1, burn=2.43),
    buttons=(0.1, -0.5), rail=4.2, incl=89.0, heading=45.0, elev=407.0,
    lat=47.213476, lon=9.003336, time="2020-02-22T13:00:00Z", local="2020-02-22 13:00 (the notebook's date, UTC)",
    weather="bella_lui_weather_data_ERA5.nc",
    drag=dict(mach=[0.01, 0.02, 0.04, 0.28, 0.29, 0.45, 0.49], cd=[0.51, 0.46, 0.43, 0.43, 0.44, 0.44, 0.46]),
    rp="bella_lui",
)
R["cavour"] = dict(
    name="Cavour (Skyward / PoliTo, EuRoC 2023)", tip=2.7224, csys=1, radius=0.052,
    nose=("haack", 0.52, 0.0), body=None, tail=None,
    fins=dict(n=4, span=0.1, root=0.2, tip=0.07, pos=0.2104, sweep_angle=None),
    mass=8.219, inertia=(4.449, 0.014634), cg=1.1994,
    motor=dict(file=SHARED + "/motors/cesaroni/Cesaroni_3618L995-P.eng", csv=False, pos=0.0,
               g=grains(3, 1653.53, 0.0325, 0.011375, 0.13244, 0.001), gcm=0.19966000000000006,
               nozzle_r=0.0335, dry=0.0, dry_cm=1.1994, mcsys=1),
    buttons=(1.0954, 0.005400000000000071), rail=12.0, incl=84.0, heading=133.0, elev=150.0,
    lat=39.388692, lon=-8.287814, time="2023-10-13T12:00:00Z", local="2023-10-13 13:00 Portugal (UTC+1)",
    weather="euroc_2023_all_windows.nc",
    drag=dict(power_off=SHARED + "/rockets/polito/drag_coefficient_power_off.csv",
              power_on=SHARED + "/rockets/polito/drag_coefficient_power_on.csv"),
    rp="cavour",
)
R["genesis"] = dict(
    name="GENESIS (EuRoC 2023)", tip=2.372, csys=1, radius=0.047,
    nose=("haack", 0.27, 0.0), body=None, tail=None,
    fins=dict(n=4, span=0.105, root=0.2, tip=0.11, pos=0.25, sweep_angle=None),
    mass=9.214, inertia=(7.5046, 0.042241), cg=0.895,
    motor=dict(file=SHARED + "/motors/cesaroni/Cesaroni_3618L995-P.eng", csv=False, pos=0.0,
               g=grains(3, 1815, 0.033, 0.015, 0.12, 0.005), gcm=0.243,
               nozzle_r=0.042354, dry=0.0, dry_cm=0.895, mcsys=1),
    buttons=(0.98, 0.095), rail=12.0, incl=84.0, heading=133.0, elev=160.0,
    lat=39.38895, lon=-8.28837, time="2023-10-12T13:00:00Z", local="2023-10-12 14:00 Portugal (UTC+1)",
    weather="euroc_2023_all_windows.nc",
    drag=dict(power_off=SHARED + "/rockets/genesis/drag_coefficient_power_off.csv",
              power_on=SHARED + "/rockets/genesis/drag_coefficient_power_on.csv"),
    rp="genesis",
)
R["lince"] = dict(
    name="Lince (EuRoC 2023)", tip=2.109417, csys=1, radius=0.052,
    nose=("haack", 0.28, 0.0), body=None, tail=(0.052, 0.04852, 0.022, 0.0),
    fins=dict(n=4, span=0.0825, root=0.17, tip=0.0425, pos=0.17, sweep_angle=None),
    mass=10.6851352, inertia=(4.9939475, 0.0213204), cg=1.061,
    motor=dict(file=SHARED + "/motors/cesaroni/Cesaroni_M1101.eng", csv=False, pos=0.0,
               g=grains(4, 1363, 0.035, 0.01, 0.16, 0.0), gcm=0.315533,
               nozzle_r=0.0335, dry=0.0, dry_cm=1.061, mcsys=1),
    buttons=(1.54049, 0.13549), rail=12.0, incl=84.0, heading=133.0, elev=158.0,
    lat=39.3897, lon=-8.288964, time="2023-10-12T10:00:00Z", local="2023-10-12 11:00 Portugal (UTC+1)",
    weather="euroc_2023_all_windows.nc",
    drag=dict(power_off=SHARED + "/rockets/lince/drag_coefficient_power_off.csv",
              power_on=SHARED + "/rockets/lince/drag_coefficient_power_on.csv"),
    rp="lince",
)
R["valetudo"] = dict(
    name="Valetudo (Projeto Jupiter, LASC 2019)", tip=1.134, csys=1, radius=40.45 / 1000,
    nose=("tangent_ogive", 0.274, 0.0), body=None, tail=None,
    fins=dict(n=3, span=0.077, root=0.058, tip=0.018, pos=-0.906, sweep_angle=None),
    mass=8.257, inertia=(3.675, 0.007), cg=0.0,
    motor=dict(file=SHARED + "/motors/projeto-jupiter/keron_thrust_curve.csv", csv=True, pos=-1.024,
               g=grains(6, 1707, 21.4 / 1000, 9.65 / 1000, 120 / 1000, 6 / 1000), gcm=0.42,
               nozzle_r=21.642 / 1000, dry=0.001, dry_cm=0.42, mcsys=1),
    buttons=(0.224, -0.93), rail=5.7, incl=84.7, heading=53.0, elev=668.0,
    lat=-23.363611, lon=-48.011389, time="2019-08-10T21:00:00Z", local="2019-08-10 21:00 (the notebook's date)",
    weather=None,
    drag=dict(power_off=SHARED + "/rockets/valetudo/Cd_PowerOff_RASAero.csv",
              power_on=SHARED + "/rockets/valetudo/Cd_PowerOn_RASAero.csv"),
    rp="valetudo",
)
# nose_to_tail: x_karman = x_rocketpy - nose tip (0)
R["ndrt_2020"] = dict(
    name="NDRT 2020 (Notre Dame Rocket Team)", tip=0.0, csys=-1, radius=0.1015,
    nose=("tangent_ogive", 0.610, 0.0), body=None, tail=None, transition=(0.1015, 0.0775, 0.127, 1.2),
    fins=dict(n=4, span=0.165, root=0.152, tip=0.0762, pos=3.050, sweep_angle=13.0),
    mass=18.998, inertia=(73.316, 0.15982), cg=1.3,
    motor=dict(file=SHARED + "/motors/cesaroni/Cesaroni_4895L1395-P.eng", csv=False, pos=3.391,
               g=grains(5, 1519.708, 0.033, 0.015, 0.12, 0.003), gcm=-0.35,
               nozzle_r=0.02475, dry=1.848, dry_cm=-0.35, mcsys=-1, burn=3.433),
    buttons=(1.5, 2.0), rail=3.353, incl=90.0, heading=181.0, elev=206.0,
    lat=41.775447, lon=-86.572467, time="2020-02-23T16:00:00Z", local="2020-02-23 16:00 (the notebook's date, UTC)",
    weather="ndrt_2020_weather_data_ERA5.nc",
    drag=dict(cd=0.44),
    rp="ndrt_2020",
)

RECORDED = {
    "andromeda": (3443.0, "notebook reported apogee"),
    "astra": (3250.0, "notebook reported apogee"),
    "bella_lui": (458.971, "telemetry AGL maximum"),
    "cavour": (2789.0, "notebook reported apogee"),
    "genesis": (2916.0, "notebook reported apogee"),
    "lince": (3587.0, "notebook reported apogee"),
    "ndrt_2020": (1316.736, "notebook reported apogee"),
    "valetudo": (860.0, "saved measured-apogee summary (the flight recordings were lost)"),
}


def f(x):
    return f"{x:.6f}".rstrip("0").rstrip(".") if isinstance(x, float) else str(x)


def case(key, r):
    tip, s = r["tip"], r["csys"]
    k = (lambda x: tip - x) if s == 1 else (lambda x: x - tip)
    d = 2 * r["radius"]
    m = r["motor"]
    # motor coordinates to rocket coordinates: the motor's axis points to the nose
    # (nozzle_to_combustion_chamber, +1) or to the tail (combustion_chamber_to_nozzle, -1)
    # (all eight have the motor axis along the rocket's: x_motor adds to the motor position)
    assert s * m["mcsys"] == 1
    nozzle = k(m["pos"])
    prop_cg = k(m["pos"] + m["gcm"])
    prop_m, prop_len = m["g"]
    # dry airframe plus motor dry mass (parallel axis)
    cg0, m0, (it0, ia0) = k(r["cg"]), r["mass"], r["inertia"]
    mdry, cgd = m["dry"], k(m["pos"] + m["dry_cm"])
    mt = m0 + mdry
    cg = (m0 * cg0 + mdry * cgd) / mt
    it = it0 + m0 * (cg0 - cg) ** 2 + mdry * (cgd - cg) ** 2
    # shape
    nose_kind, nose_len, nose_par = r["nose"]
    parts = []
    x = nose_len
    aft = nozzle
    if r.get("tail"):
        top_r, bot_r, tl, tpos = r["tail"]
        tail_top = k(tpos)
        parts.append(("tube", tail_top - x, d, None))
        parts.append(("transition", tl, 2 * top_r, 2 * bot_r))
        aft = tail_top + tl
    elif r.get("transition"):
        top_r, bot_r, tl, tpos = r["transition"]
        t_top = k(tpos)
        parts.append(("tube", t_top - x, d, None))
        parts.append(("transition", tl, 2 * top_r, 2 * bot_r))
        parts.append(("tube", nozzle - t_top - tl, 2 * bot_r, None))
    fin = r["fins"]
    fin_pos = k(fin["pos"])
    # the body ends at the nozzle exit, or at the fins' trailing edge when that lies behind it
    # (Astra's, 1.2 mm)
    base = max(nozzle, fin_pos + fin["root"])
    if not (r.get("tail") or r.get("transition")):
        parts.append(("tube", base - x, d, None))
    up = k(r["buttons"][0])
    lo = k(r["buttons"][1])
    offset = abs(nozzle - up)
    rec, rec_src = RECORDED[key]
    w = []
    w.append(f"# {r['name']}: a recorded flight for validating karman's own aerodynamics")
    w.append("# (docs/validation.md, \"Recorded flights\"). Written by scripts/flight_cases.py; edit that, not this.")
    w.append(f"# Sources: geometry, masses, motor, rail, site and launch time from RocketPy's notebook")
    w.append(f"#   {NOTEBOOK.format(key)};")
    w.append(f"#   data files (motor, supplied drag, weather) from ../shared/data/flights/ (its README:")
    w.append(f"#   copied unchanged from RocketPy's data/ folder, same commit). Recorded apogee and the RocketPy")
    w.append(f"#   and Missile DATCOM predictions: ../shared/data/flights/datcom/apogee_comparison_training.csv.")
    w.append(f"# Conversions (RocketPy {'tail_to_nose' if s == 1 else 'nose_to_tail'} coordinates, nose tip at {f(tip)} m):")
    w.append(f"#   x from the nose tip = {'%s - x' % f(tip) if s == 1 else 'x'}; nozzle exit at motor position {f(m['pos'])} -> {f(nozzle)} m.")
    if base > nozzle + 1e-9:
        w.append(f"#   The fins' root trailing edge lies {1000 * (base - nozzle):.1f} mm behind the nozzle exit: the body ends there.")
    w.append(f"#   Propellant: {prop_m:.4f} kg = grains' volume x density; a solid cylinder (karman's")
    w.append(f"#   dry-plus-motor) of the grains' outer radius and stack length at the grains' centre of mass,")
    w.append(f"#   burning in proportion to impulse with a fixed CG (as RocketPy's SolidMotor); its inertia is")
    w.append(f"#   a solid cylinder's, not the hollow grains' of RocketPy.")
    if mdry > 0:
        w.append(f"#   Motor dry mass {mdry} kg at {f(cgd)} m added to the airframe (parallel axis).")
    w.append(f"#   Rail: RocketPy frees the rocket after rail_length - |nozzle - upper button| of travel;")
    w.append(f"#   upper button at {f(up)} m -> upper_button_offset {f(offset)} m.")
    w.append(f"# Stated rules, the same for every case, set before any comparison: fins a double wedge of")
    w.append(f"#   thickness 2 % and bevels 5 % of the root chord (RocketPy's DATCOM decks: HEX section,")
    w.append(f"#   t/c 2 %, 5 % bevels, for every rocket; no measured section is published); OpenRocket's")
    w.append(f"#   default finish (regular paint); two 1010 rail buttons (11.3 mm, 9.5 mm high) at RocketPy's")
    w.append(f"#   button positions; fin sweep {'13 deg (notebook)' if fin['sweep_angle'] else 'RocketPy default (trailing edge square to the body)'}.")
    if r["weather"] is None:
        w.append("# Weather: the notebook's Environment has no atmospheric model (its reanalysis file is not")
        w.append("#   public): RocketPy's default, the standard atmosphere, calm; karman flies US76, calm.")
    else:
        w.append(f"# Weather: ERA5 reanalysis {r['weather']} at {r['time']} (UTC), read as RocketPy's")
        w.append("#   Environment reads it (Reanalysis, ECMWF dictionary): pressure, temperature and wind u, v.")
    w.append(f"# Launch time: {r['local']}.")
    w.append('schema = "karman/vehicle/v1"')
    w.append(f'name = "{r["name"]}"')
    w.append("")
    w.append("[launch]")
    w.append(f"rail_length = {f(float(r['rail']))}")
    w.append(f"upper_button_offset = {f(offset)}")
    w.append(f"elevation_deg = {f(r['incl'])}")
    w.append(f"heading_deg = {f(r['heading'])}")
    w.append(f"site_altitude = {f(r['elev'])}")
    w.append(f"latitude_deg = {f(r['lat'])}")
    w.append("")
    if r["weather"] and ATMOSPHERE:
        w.append("[atmosphere]")
        w.append('kind = "reanalysis"')
        w.append(f'file = "{SHARED}/weather/{r["weather"]}"')
        w.append(f'time = "{r["time"]}"')
        w.append(f"latitude_deg = {f(r['lat'])}")
        w.append(f"longitude_deg = {f(r['lon'])}")
        w.append("")
    elif ATMOSPHERE:
        w.append("[atmosphere]")
        w.append('kind = "standard"                  # US76, calm (the notebook sets no atmosphere)')
        w.append("")
    w.append("[motor]")
    w.append(f'thrust_curve = "{m["file"]}"')
    if m["csv"]:
        w.append('time_column = "1"                    # no header row: columns by number')
        w.append('thrust_column = "2"')
    w.append(f"propellant_mass = {prop_m:.6f}")
    w.append('interpolation = "linear"           # as RocketPy interpolates a thrust curve')
    w.append(f"exit_position = {f(nozzle)}")
    w.append("")
    w.append("[mass]")
    w.append('kind = "dry-plus-motor"')
    w.append(f"dry_mass = {f(mt)}")
    w.append(f"dry_cg = {f(cg)}")
    w.append(f"dry_inertia_axial = {f(ia0)}")
    w.append(f"dry_inertia_transverse = {f(it)}")
    w.append(f"propellant_cg = {f(prop_cg)}")
    w.append(f"propellant_radius = {f(m['g'] and RAD[key])}")
    w.append(f"propellant_length = {f(prop_len)}")
    w.append("")
    w.append("[shape]")
    w.append(f"nozzle_exit_diameter = {f(2 * m['nozzle_r'])}")
    w.append('finish = "regular_paint"')
    w.append("")
    w.append("[nose]")
    w.append(f'kind = "{nose_kind}"')
    w.append(f"length = {f(nose_len)}")
    w.append(f"diameter = {f(d)}")
    if nose_kind == "haack":
        w.append("shape_parameter = 0.0              # von Karman")
    for p in parts:
        w.append("")
        w.append("[[body]]")
        if p[0] == "tube":
            w.append('kind = "tube"')
            w.append(f"length = {f(p[1])}")
            w.append(f"diameter = {f(p[2])}")
        else:
            w.append('kind = "transition"')
            w.append(f"length = {f(p[1])}")
            w.append(f"fore_diameter = {f(p[2])}")
            w.append(f"aft_diameter = {f(p[3])}")
    w.append("")
    w.append("[[fins]]")
    w.append(f"count = {fin['n']}")
    w.append(f"root_chord = {f(fin['root'])}")
    w.append(f"tip_chord = {f(fin['tip'])}")
    w.append(f"span = {f(fin['span'])}")
    if fin["sweep_angle"] is not None:
        w.append(f"sweep_angle_deg = {f(fin['sweep_angle'])}")
    else:
        w.append(f"sweep_length = {f(fin['root'] - fin['tip'])}")
    w.append(f"position = {f(fin_pos)}")
    w.append(f"thickness = {f(THICKNESS_RATIO * fin['root'])}")
    w.append('cross_section = "double_wedge"')
    w.append(f"bevel_length = {f(BEVEL_RATIO * fin['root'])}")
    w.append("")
    w.append("[[rail_buttons]]")
    w.append("count = 2")
    w.append(f"outer_diameter = {BUTTON_D}")
    w.append(f"height = {BUTTON_H}")
    w.append(f"position = {f(min(up, lo))}")
    w.append("")
    w.append("[recorded]")
    w.append(f"apogee_agl = {f(rec)}")
    w.append(f'source = "{rec_src}, RocketPy {key}_flight_sim.ipynb"')
    w.append(f'comparison = {{ file = "{COMPARISON}", rocket = "{r["rp"]}" }}')
    w.append("")
    w.append("[recorded.supplied_drag]   # flown only for the supplied-curve column")
    dr = r["drag"]
    if "power_off" in dr:
        w.append(f'power_off = "{dr["power_off"]}"')
        if "power_on" in dr:
            w.append(f'power_on = "{dr["power_on"]}"')
    elif "mach" in dr:
        w.append("# the notebook's own curve (a Function of Mach, linear, held beyond)")
        w.append(f"mach = {dr['mach']}")
        w.append(f"cd = {dr['cd']}")
    else:
        w.append("# the notebook's constant drag coefficient")
        w.append(f"cd = {dr['cd']}")
    return "\n".join(w) + "\n", dict(mass0=mt + prop_m, cg0=(mt * cg + prop_m * prop_cg) / (mt + prop_m))


RAD = {"andromeda": 0.0375, "astra": 0.0375, "bella_lui": 85.598 / 2000, "cavour": 0.0325, "genesis": 0.033,
       "lince": 0.035, "valetudo": 21.4 / 1000, "ndrt_2020": 0.033}

if __name__ == "__main__":
    out = "problems/validation/flights"
    os.makedirs(out, exist_ok=True)
    for key, r in R.items():
        text, lift = case(key, r)
        with open(os.path.join(out, f"{key}.toml"), "w") as fh:
            fh.write(text)
        print(f"{key}: lift-off mass {lift['mass0']:.4f} kg, CG {lift['cg0']:.4f} m from the nose tip")
