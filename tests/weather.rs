//! The user atmosphere (issue 21 §1; docs/models/weather.md, docs/vehicle-file.md
//! `[atmosphere]`): the NetCDF-3 reader on a file written here byte by byte, the profile
//! against US76 in flight, the ERA5 extraction against a hand computation, bad input.

use crate::common::{karman_bin, rel, repo};
use karman::atmosphere::StandardAtmosphere;
use karman::trajectory::vehicle::AtmosphereModel;
use karman::vehicle::file::load;
use karman::weather::netcdf::NetCdf;
use karman::weather::reanalysis::{Query, earth_radius, extract, extract_from};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn dir(name: &str) -> PathBuf {
    let d =
        crate::common::test_root().join(format!("karman-weather-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A file of `../shared/data/flights/weather/`, or `None` with a message (test skipped).
fn weather_file(name: &str) -> Option<PathBuf> {
    let p = repo("../shared/data/flights/weather").join(name);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipped: {} is absent (public flight data)", p.display());
        None
    }
}

/// Data of a variable for [`write_nc`]: doubles, or shorts packed by (scale, offset).
enum Data {
    Int(Vec<i32>),
    Float(Vec<f32>),
    Packed(Vec<f64>, f64, f64),
}

/// A NetCDF-3 file, 64-bit offset (version 2), no record dimension, written by the
/// specification (Unidata NetCDF classic format): dimensions, variables with `units` (and the
/// packing attributes), data in the order of the variables.
fn write_nc(dims: &[(&str, u32)], vars: &[(&str, &[usize], &str, Data)]) -> Vec<u8> {
    fn w32(b: &mut Vec<u8>, v: u32) {
        b.extend(v.to_be_bytes());
    }
    fn pad(b: &mut Vec<u8>) {
        while !b.len().is_multiple_of(4) {
            b.push(0);
        }
    }
    fn name(b: &mut Vec<u8>, s: &str) {
        w32(b, s.len() as u32);
        b.extend(s.as_bytes());
        pad(b);
    }
    let data: Vec<Vec<u8>> = vars
        .iter()
        .map(|(_, _, _, d)| {
            let mut b = Vec::new();
            match d {
                Data::Int(v) => v.iter().for_each(|x| b.extend(x.to_be_bytes())),
                Data::Float(v) => v.iter().for_each(|x| b.extend(x.to_be_bytes())),
                Data::Packed(v, s, o) => v
                    .iter()
                    .for_each(|x| b.extend((((x - o) / s).round() as i16).to_be_bytes())),
            }
            pad(&mut b);
            b
        })
        .collect();
    let mut h = Vec::new();
    h.extend(b"CDF\x02");
    w32(&mut h, 0);
    w32(&mut h, 0x0A);
    w32(&mut h, dims.len() as u32);
    for (n, l) in dims {
        name(&mut h, n);
        w32(&mut h, *l);
    }
    w32(&mut h, 0);
    w32(&mut h, 0);
    w32(&mut h, 0x0B);
    w32(&mut h, vars.len() as u32);
    let mut begins = Vec::new();
    for ((n, d, units, data_of), bytes) in vars.iter().zip(&data) {
        name(&mut h, n);
        w32(&mut h, d.len() as u32);
        d.iter().for_each(|&i| w32(&mut h, i as u32));
        w32(&mut h, 0x0C);
        let packed = matches!(data_of, Data::Packed(..));
        w32(&mut h, if packed { 3 } else { 1 });
        name(&mut h, "units");
        w32(&mut h, 2);
        name(&mut h, units);
        if let Data::Packed(_, s, o) = data_of {
            for (a, v) in [("scale_factor", s), ("add_offset", o)] {
                name(&mut h, a);
                w32(&mut h, 6);
                w32(&mut h, 1);
                h.extend(v.to_be_bytes());
            }
        }
        let ty = match data_of {
            Data::Int(_) => 4,
            Data::Float(_) => 5,
            Data::Packed(..) => 3,
        };
        w32(&mut h, ty);
        w32(&mut h, bytes.len() as u32);
        begins.push(h.len());
        h.extend(0u64.to_be_bytes());
    }
    let mut at = h.len() as u64;
    for (b, bytes) in begins.iter().zip(&data) {
        h[*b..*b + 8].copy_from_slice(&at.to_be_bytes());
        at += bytes.len() as u64;
    }
    data.iter().for_each(|d| h.extend(d));
    h
}

const G0: f64 = 9.80665;
const LEVELS: [i32; 3] = [500, 850, 1000];
/// Geopotential height at 0 deg, 0 deg of each level, m'.
const H0: [f64; 3] = [5500.0, 1500.0, 100.0];

/// An ERA5-like file: times 2023-10-13 13Z and 14Z, levels 500/850/1000 hPa, latitudes 40/39
/// (descending, as ERA5), longitudes -9/-8; fields bilinear in latitude and longitude, so that
/// the bilinear interpolation reproduces them exactly.
fn era5_like() -> (Vec<u8>, impl Fn(usize, usize, f64, f64) -> [f64; 4]) {
    let f = |ti: usize, l: usize, la: f64, lo: f64| {
        let s = ti as f64;
        [
            G0 * (H0[l] + 10.0 * la + 5.0 * lo + 0.1 * la * lo + 3.0 * s),
            [250.0, 280.0, 290.0][l] + 0.5 * la - 0.2 * lo + s,
            [20.0, 8.0, 2.0][l] + 0.3 * lo + s,
            [5.0, -3.0, 1.0][l] - 0.1 * la,
        ]
    };
    let (lat, lon) = ([40.0, 39.0], [-9.0, -8.0]);
    let mut fields = vec![Vec::new(); 4];
    for ti in 0..2 {
        for l in 0..3 {
            for la in lat {
                for lo in lon {
                    for (k, v) in f(ti, l, la, lo).iter().enumerate() {
                        fields[k].push(*v);
                    }
                }
            }
        }
    }
    let dims4: &[usize] = &[3, 2, 1, 0];
    let b = write_nc(
        &[("longitude", 2), ("latitude", 2), ("level", 3), ("time", 2)],
        &[
            (
                "longitude",
                &[0],
                "degrees_east",
                Data::Float(vec![-9.0, -8.0]),
            ),
            (
                "latitude",
                &[1],
                "degrees_north",
                Data::Float(vec![40.0, 39.0]),
            ),
            ("level", &[2], "millibars", Data::Int(LEVELS.to_vec())),
            (
                "time",
                &[3],
                "hours since 1900-01-01 00:00:00.0",
                Data::Int(vec![1_085_053, 1_085_054]),
            ),
            (
                "z",
                dims4,
                "m**2 s**-2",
                Data::Float(fields[0].iter().map(|&x| x as f32).collect()),
            ),
            (
                "t",
                dims4,
                "K",
                Data::Packed(fields[1].clone(), 2e-3, 275.0),
            ),
            (
                "u",
                dims4,
                "m s**-1",
                Data::Packed(fields[2].clone(), 1e-3, 0.0),
            ),
            (
                "v",
                dims4,
                "m s**-1",
                Data::Packed(fields[3].clone(), 1e-3, 0.0),
            ),
        ],
    );
    (b, f)
}

#[test]
fn reader_and_extraction_on_a_generated_era5_file() {
    let (bytes, f) = era5_like();
    let nc = NetCdf::from_bytes("gen.nc", bytes).unwrap();
    assert_eq!(nc.version, 2);
    assert_eq!(nc.raw("level").unwrap(), vec![500.0, 850.0, 1000.0]);
    let (la, lo) = (39.388692, -8.287814);
    for (time, ti) in [
        ("2023-10-13T13:20:00Z", 0),
        ("2023-10-13T13:30:00Z", 0), // a tie: the earlier, as RocketPy
        ("2023-10-13T13:40:00Z", 1),
        ("2023-10-13T16:00:00+02:00", 1),
    ] {
        let q = Query {
            time: time.into(),
            latitude_deg: la,
            longitude_deg: lo,
        };
        let e = extract_from(&nc, &q).unwrap();
        assert_eq!(
            e.time_used,
            ["2023-10-13T13:00:00Z", "2023-10-13T14:00:00Z"][ti]
        );
        let lv = e.profile.levels();
        // levels sorted by altitude: 1000, 850, 500 hPa
        let r = earth_radius(la);
        for (k, l) in [2, 1, 0].into_iter().enumerate() {
            let [z, t, u, v] = f(ti, l, la, lo);
            let h = z / G0;
            let want_z = r * h / (r - h);
            assert!(
                (lv[k].altitude - want_z).abs() < 1e-3,
                "{time} level {l}: {lv:?}"
            );
            assert!((lv[k].pressure - LEVELS[l] as f64 * 100.0).abs() < 1e-9);
            assert!((lv[k].temperature - t).abs() < 2e-3, "{t} {lv:?}");
            assert!((lv[k].wind_u - u).abs() < 1e-3 && (lv[k].wind_v - v).abs() < 1e-3);
        }
    }
    // outside the file: the key, the value and the valid range
    let q = |t: &str, la: f64, lo: f64| Query {
        time: t.into(),
        latitude_deg: la,
        longitude_deg: lo,
    };
    for (query, words) in [
        (
            q("2023-10-13T15:00:00Z", 39.5, -8.5),
            ["`time`", "2023-10-13T13:00:00Z to 2023-10-13T14:00:00Z"],
        ),
        (
            q("2023-10-13T13:00:00Z", 41.0, -8.5),
            ["`latitude_deg`", "40 to 39"],
        ),
        (
            q("2023-10-13T13:00:00Z", 39.5, 7.0),
            ["`longitude_deg`", "-9 to -8"],
        ),
        (q("13 Oct 2023", 39.5, -8.5), ["`time`", "RFC 3339"]),
    ] {
        let e = extract_from(&nc, &query).unwrap_err().to_string();
        assert!(e.starts_with("gen.nc"), "{e}");
        for w in words {
            assert!(e.contains(w), "{e} lacks {w}");
        }
    }
}

/// The CSV of a profile at `levels` from US76's own p and T, with wind columns when given.
fn us76_csv(levels: impl Iterator<Item = f64>, wind: Option<(f64, f64)>) -> String {
    let mut s = String::from("# US76 p and T at 1 km levels\naltitude,pressure,temperature");
    s += if wind.is_some() {
        ",wind_u,wind_v\n"
    } else {
        "\n"
    };
    for z in levels {
        let a = StandardAtmosphere::get().at(z).unwrap();
        write!(s, "{z},{:.6},{:.6}", a.pressure, a.temperature).unwrap();
        if let Some((u, v)) = wind {
            write!(s, ",{u},{v}").unwrap();
        }
        s.push('\n');
    }
    s
}

/// min-diameter-shape.toml written into `d` with `extra` appended (data paths made absolute).
fn shape_vehicle(d: &Path, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(repo("problems/vehicles/min-diameter-shape.toml"))
        .unwrap()
        .replace("\"../../data/", &format!("\"{}/", repo("data").display()));
    let p = d.join("vehicle.toml");
    std::fs::write(&p, format!("{text}\n{extra}\n")).unwrap();
    p
}

#[test]
fn a_us76_profile_flies_as_the_standard_atmosphere() {
    let d = dir("us76");
    std::fs::write(
        d.join("us76.csv"),
        us76_csv((0..=40).map(|k| k as f64 * 1000.0), None),
    )
    .unwrap();
    std::fs::write(
        d.join("us76_wind.csv"),
        us76_csv((0..=40).map(|k| k as f64 * 1000.0), Some((4.0, -3.0))),
    )
    .unwrap();
    let standard = load(&repo("problems/vehicles/min-diameter-shape.toml"))
        .unwrap()
        .fly()
        .unwrap();
    let profile = load(&shape_vehicle(
        &d,
        "[atmosphere]\nkind = \"profile\"\nfile = \"us76.csv\"",
    ))
    .unwrap()
    .fly()
    .unwrap();
    let a0 = standard.apogee.unwrap();
    let a1 = profile.apogee.unwrap();
    let m0 = standard.max_mach.unwrap().value;
    let m1 = profile.max_mach.unwrap().value;
    eprintln!(
        "apogee AGL standard {:.2} m, profile {:.2} m ({:+.4} %); max Mach {m0:.5} / {m1:.5}",
        a0.altitude,
        a1.altitude,
        100.0 * (a1.altitude / a0.altitude - 1.0)
    );
    assert!(a0.altitude > 3000.0);
    assert!(rel(a1.altitude, a0.altitude) < 1e-3);
    assert!(rel(a1.time, a0.time) < 1e-3);
    assert!(rel(m1, m0) < 1e-3);
    // the profile's wind against the same wind as [wind]: 5 m/s from 306.87 deg (towards
    // east 4 m/s and north -3 m/s)
    let with_profile_wind = load(&shape_vehicle(
        &d,
        "[atmosphere]\nkind = \"profile\"\nfile = \"us76_wind.csv\"",
    ))
    .unwrap();
    let w = with_profile_wind.wind.at(500.0f64);
    assert!(
        (w.0 - 4.0).abs() < 1e-12 && (w.1 + 3.0).abs() < 1e-12,
        "{w:?}"
    );
    let from = (-4.0f64).atan2(3.0).to_degrees().rem_euclid(360.0);
    let with_wind = load(&shape_vehicle(
        &d,
        &format!("[wind]\nspeed = 5.0\nfrom_deg = {from}"),
    ))
    .unwrap();
    let (r0, r1) = (with_wind.fly().unwrap(), with_profile_wind.fly().unwrap());
    let (b0, b1) = (r0.apogee.unwrap(), r1.apogee.unwrap());
    eprintln!(
        "with wind: [wind] {:.2} m, profile wind {:.2} m",
        b0.altitude, b1.altitude
    );
    assert!(rel(b1.altitude, b0.altitude) < 1e-3);
    assert!(
        rel(b1.altitude, a1.altitude) > 1e-4,
        "the wind changes the flight"
    );
}

#[test]
fn reanalysis_at_a_euroc_time_is_physical_and_matches_a_hand_computation() {
    let Some(f) = weather_file("euroc_2023_all_windows.nc") else {
        return;
    };
    // Cavour's launch (RocketPy's cavour_flight_sim.ipynb): 2023-10-13 13 UTC, site 150 m
    let q = Query {
        time: "2023-10-13T13:00:00Z".into(),
        latitude_deg: 39.388692,
        longitude_deg: -8.287814,
    };
    let e = extract(&f, &q).unwrap();
    assert_eq!(e.time_used, "2023-10-13T13:00:00Z");
    assert!(e.dropped_levels.is_empty());
    let p = &e.profile;
    assert_eq!(p.levels().len(), 37);
    let (t, pr) = p.temperature_pressure(160.0f64).unwrap();
    eprintln!("at 160 m: {:.2} hPa, {t:.2} K", pr / 100.0);
    assert!((99_000.0..=101_000.0).contains(&pr), "{pr}");
    assert!((280.0..=305.0).contains(&t), "{t}");
    // 850 hPa by scripts/era5_level_by_hand.py (struct-level decoding, independent of the
    // reader): euroc_2023_all_windows.nc 1085053 39.388692 -8.287814 850
    let l = p
        .levels()
        .into_iter()
        .find(|l| l.pressure == 85_000.0)
        .unwrap();
    assert!((l.altitude - 1560.667770).abs() < 1e-5, "{l:?}");
    assert!((l.temperature - 288.676534).abs() < 1e-5, "{l:?}");
    assert!((l.wind_u - 8.908017).abs() < 1e-5 && (l.wind_v - 7.179177).abs() < 1e-5);
    // the top: 1 hPa near 48 km
    let top = *p.levels().last().unwrap();
    assert_eq!(top.pressure, 100.0);
    assert!((40e3..55e3).contains(&top.altitude), "{top:?}");
}

#[test]
fn every_shared_weather_file_is_read() {
    // three NetCDF-3 files of the old CDS layout (`level`) and one NetCDF-4 / HDF5 file of the
    // new one (`pressure_level`, `valid_time`, scalar `number`, 1-D `expver`)
    for (name, level, lev, version) in [
        ("bella_lui_weather_data_ERA5.nc", "level", 14, 2),
        ("euroc_2023_all_windows.nc", "level", 37, 2),
        ("ndrt_2020_weather_data_ERA5.nc", "level", 14, 2),
        ("euroc_2022_all_windows.nc", "pressure_level", 37, 4),
    ] {
        let Some(f) = weather_file(name) else {
            continue;
        };
        let nc = NetCdf::open(&f).unwrap();
        assert_eq!(nc.version, version, "{name}");
        assert_eq!(nc.raw(level).unwrap().len(), lev, "{name}");
        assert!(nc.values("t").unwrap().iter().all(|v| v.is_some()));
    }
}

#[test]
fn reanalysis_of_a_netcdf4_file_at_andromedas_launch_matches_h5py() {
    let Some(f) = weather_file("euroc_2022_all_windows.nc") else {
        return;
    };
    let nc = NetCdf::open(&f).unwrap();
    // the new CDS layout: `expver` is per time, not a dimension of the fields; `number` scalar
    let z = nc.variable("z").unwrap();
    assert_eq!(
        nc.dimension_names(z),
        ["valid_time", "pressure_level", "latitude", "longitude"]
    );
    assert_eq!(nc.shape(z), [40, 37, 5, 5]);
    assert_eq!(nc.shape(nc.variable("expver").unwrap()), [40]);
    assert!(nc.shape(nc.variable("number").unwrap()).is_empty());
    assert_eq!(
        nc.variable("valid_time").unwrap().text_attribute("units"),
        Some("seconds since 1970-01-01")
    );
    // Andromeda's launch (EuRoC 2022): 2022-10-14 14 UTC, site 160 m
    let q = Query {
        time: "2022-10-14T14:00:00Z".into(),
        latitude_deg: 39.388692,
        longitude_deg: -8.287814,
    };
    let e = extract(&f, &q).unwrap();
    assert_eq!(e.time_used, "2022-10-14T14:00:00Z");
    assert!(e.dropped_levels.is_empty());
    let p = &e.profile;
    assert_eq!(p.levels().len(), 37);
    let (t, pr) = p.temperature_pressure(160.0f64).unwrap();
    eprintln!("at 160 m: {:.2} hPa, {t:.2} K", pr / 100.0);
    assert!((98_000.0..=102_000.0).contains(&pr), "{pr}");
    assert!((280.0..=305.0).contains(&t), "{t}");
    // 850 hPa by scripts/era5_nc4_level.py (h5py, the HDF5 C library: independent of the
    // reader): euroc_2022_all_windows.nc 1665756000 39.388692 -8.287814 850
    let l = p
        .levels()
        .into_iter()
        .find(|l| l.pressure == 85_000.0)
        .unwrap();
    assert!((l.altitude - 1576.899031).abs() < 1e-5, "{l:?}");
    assert!((l.temperature - 289.506745).abs() < 1e-5, "{l:?}");
    assert!((l.wind_u + 1.319246).abs() < 1e-5 && (l.wind_v + 1.197248).abs() < 1e-5);
}

#[test]
fn karman_fly_with_a_reanalysis_atmosphere() {
    let Some(f) = weather_file("euroc_2023_all_windows.nc") else {
        return;
    };
    let d = dir("fly-reanalysis");
    let v = shape_vehicle(
        &d,
        &format!(
            "[atmosphere]\nkind = \"reanalysis\"\nfile = \"{}\"\ntime = \"2023-10-13T13:00:00Z\"\n\
             latitude_deg = 39.388692\nlongitude_deg = -8.287814",
            f.display()
        ),
    )
    .to_string_lossy()
    .into_owned();
    let text = std::fs::read_to_string(&v)
        .unwrap()
        .replace("site_altitude = 1401.0", "site_altitude = 150.0");
    std::fs::write(&v, text).unwrap();
    let loaded = load(Path::new(&v)).unwrap();
    let air = AtmosphereModel::<f64>::air(&loaded.earth, 150.0).unwrap();
    assert!((99_000.0..101_500.0).contains(&air.pressure));
    let w = loaded.wind.at(1560.667770 - 150.0); // the 850 hPa level
    assert!(
        (w.0 - 8.908017).abs() < 1e-5 && (w.1 - 7.179177).abs() < 1e-5,
        "{w:?}"
    );
    let o = std::process::Command::new(karman_bin())
        .args(["fly", &v, "--format", "json", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("apogee"), "{out}");
}

#[test]
fn bad_atmosphere_input_is_a_named_error() {
    let d = dir("bad");
    let csv = |name: &str, body: &str| std::fs::write(d.join(name), body).unwrap();
    csv(
        "ok.csv",
        &us76_csv((0..=30).map(|k| k as f64 * 1000.0), Some((1.0, 2.0))),
    );
    csv(
        "calm.csv",
        &us76_csv((0..=30).map(|k| k as f64 * 1000.0), None),
    );
    csv(
        "hot.csv",
        "altitude,pressure,temperature\n0,101325,288\n1000,89876,450\n2000,79500,275\n",
    );
    csv(
        "down.csv",
        "altitude,pressure,temperature\n0,101325,288\n2000,89876,281\n1000,79500,275\n",
    );
    csv(
        "halfwind.csv",
        "altitude,pressure,temperature,wind_u\n0,101325,288,1\n3000,70000,270,2\n",
    );
    csv(
        "high.csv",
        "altitude,pressure,temperature\n3000,70000,270\n9000,30000,230\n",
    );
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            "[atmosphere]\nkind = \"profile\"\nfile = \"ok.csv\"\n[wind]\nspeed = 3.0\nfrom_deg = 90.0"
                .into(),
            vec!["`wind`", "[atmosphere]", "remove [wind]"],
        ),
        (
            "[atmosphere]\nkind = \"profile\"\nfile = \"hot.csv\"".into(),
            vec!["atmosphere.temperature", "hot.csv:3", "450", "[100, 400] K"],
        ),
        (
            "[atmosphere]\nkind = \"profile\"\nfile = \"down.csv\"".into(),
            vec!["atmosphere.altitude", "down.csv:4", "increase strictly"],
        ),
        (
            "[atmosphere]\nkind = \"profile\"\nfile = \"halfwind.csv\"".into(),
            vec!["wind_u", "wind_v", "both wind columns or neither"],
        ),
        (
            "[atmosphere]\nkind = \"profile\"\nfile = \"high.csv\"".into(),
            vec!["launch.site_altitude", "1401", "3000 to 9000 m"],
        ),
        (
            "[atmosphere]\nkind = \"profile\"\nfile = \"calm.csv\"\ntemperature = \"T\"".into(),
            vec!["atmosphere.temperature", "unknown column `T`"],
        ),
        (
            "[atmosphere]\nkind = \"profile\"\nfile = \"absent.csv\"".into(),
            vec!["atmosphere.file", "absent.csv"],
        ),
        (
            "[atmosphere]\nkind = \"sounding\"\nfile = \"ok.csv\"".into(),
            vec!["sounding", "standard", "profile", "reanalysis"],
        ),
        (
            "[atmosphere]\nkind = \"reanalysis\"\nfile = \"ok.csv\"\ntime = \"2023-10-13T13:00:00Z\"\nlongitude_deg = -8.3".into(),
            vec!["atmosphere.file", "ok.csv", "not a readable NetCDF file"],
        ),
    ];
    for (extra, words) in cases {
        let e = match load(&shape_vehicle(&d, &extra)) {
            Ok(_) => panic!("{extra}: loaded"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("vehicle.toml"), "{extra}: {e}");
        for w in words {
            assert!(e.contains(w), "{extra}: `{e}` lacks `{w}`");
        }
    }
    // a calm profile with [wind] is fine
    let v = load(&shape_vehicle(
        &d,
        "[atmosphere]\nkind = \"profile\"\nfile = \"calm.csv\"\n[wind]\nspeed = 3.0\nfrom_deg = 90.0",
    ))
    .unwrap();
    assert!((v.wind.at(100.0f64).0 + 3.0).abs() < 1e-12);
    // reanalysis outside the file's window, on the shared file
    if let Some(f) = weather_file("euroc_2023_all_windows.nc") {
        let e = load(&shape_vehicle(
            &d,
            &format!(
                "[atmosphere]\nkind = \"reanalysis\"\nfile = \"{}\"\ntime = \"2022-10-14T14:00:00Z\"\nlongitude_deg = -8.287814",
                f.display()
            ),
        ))
        .err()
        .unwrap()
        .to_string();
        assert!(
            e.contains("atmosphere.time")
                && e.contains("2023-10-12T08:00:00Z to 2023-10-15T18:00:00Z"),
            "{e}"
        );
    }
}
