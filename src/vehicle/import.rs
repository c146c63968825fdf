//! OpenRocket import: an `.ork` design (a zip holding one XML document `rocket.ork`, or the
//! plain XML) mapped to a karman vehicle file (`docs/import.md`, `docs/vehicle-file.md`):
//! the outer shape by components, the dry mass, CG and inertias built up by OpenRocket's
//! rules (material density x volume, given masses, mass and CG overrides), the motor's thrust
//! curve (a user's `.eng` / `.rse` file or the saved simulation's Thrust series), the launch
//! conditions and the recovery devices of the saved simulation.
//!
//! What karman cannot represent (tube, free-form and elliptical fins, clusters, pods, parallel
//! or multiple stages, non-conical transitions, canted fins) is an [`Error::Config`] naming the
//! component, never a silent drop.

use crate::Error;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::io::Read as _;
use std::path::Path;

/// Divisions of the shell integration of noses and transitions (OpenRocket's
/// `SymmetricComponent.DIVISIONS`).
const DIVISIONS: usize = 128;

/// What the import needs besides the design.
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// A RASP `.eng` or RockSim `.rse` thrust curve of the motor (else the saved simulation's
    /// Thrust series).
    pub motor_file: Option<std::path::PathBuf>,
    /// 1-based index of the saved simulation giving the motor configuration, the launch
    /// conditions and (without `motor_file`) the thrust curve; default 1.
    pub simulation: Option<usize>,
    /// File name the vehicle file gives for the thrust-curve CSV written beside it.
    pub thrust_csv_name: String,
    /// Path of the motor file as the vehicle file should name it (relative to the vehicle
    /// file); default the path given.
    pub motor_file_as_written: Option<String>,
    /// File name of a `[drag]` CSV of the saved simulation's drag coefficient against Mach
    /// (power off from the coast, power on from the burn), written beside the vehicle file;
    /// `None`: karman's own aerodynamics.
    pub drag_csv_name: Option<String>,
}

/// Mass properties of a part: mass, CG from the nose tip, inertias about its own CG.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MassPoint {
    /// Mass, kg.
    pub mass: f64,
    /// CG from the nose tip, m.
    pub cg: f64,
    /// Axial (roll) moment of inertia about the axis, kg m^2.
    pub axial: f64,
    /// Transverse moment of inertia about the part's CG, kg m^2.
    pub transverse: f64,
}

impl MassPoint {
    fn add(self, o: MassPoint) -> MassPoint {
        let m = self.mass + o.mass;
        if m <= 0.0 {
            return MassPoint {
                cg: self.cg,
                ..Default::default()
            };
        }
        let cg = (self.mass * self.cg + o.mass * o.cg) / m;
        MassPoint {
            mass: m,
            cg,
            axial: self.axial + o.axial,
            transverse: self.transverse
                + self.mass * (self.cg - cg).powi(2)
                + o.transverse
                + o.mass * (o.cg - cg).powi(2),
        }
    }
    fn scaled(self, m: f64) -> MassPoint {
        let k = if self.mass > 0.0 { m / self.mass } else { 0.0 };
        MassPoint {
            mass: m,
            cg: self.cg,
            axial: self.axial * k,
            transverse: self.transverse * k,
        }
    }
}

/// What OpenRocket's saved simulation says at lift-off and over the flight (the reference an
/// import is compared with).
#[derive(Debug, Clone, Default)]
pub struct SavedSimulation {
    /// Simulation name.
    pub name: String,
    /// `<flightdata maxaltitude>`, m.
    pub max_altitude: Option<f64>,
    /// Mass at t = 0, kg.
    pub mass0: Option<f64>,
    /// CG location at t = 0, m from the nose tip.
    pub cg0: Option<f64>,
    /// Motor mass at t = 0 and at the end of the record, kg.
    pub motor_mass: Option<(f64, f64)>,
    /// Longitudinal moment of inertia at t = 0, kg m^2.
    pub transverse_inertia0: Option<f64>,
    /// (Mach, CP location m) at the ascent's point of least angle of attack with Mach in
    /// [0.03, 0.3] (OpenRocket's CP moves forward with incidence; any ascent point otherwise).
    pub cp_low_mach: Option<(f64, f64)>,
    /// The Thrust series, (time s, thrust N).
    pub thrust: Vec<(f64, f64)>,
    /// The ascent's (Mach, drag coefficient, thrusting) points.
    pub drag: Vec<(f64, f64, bool)>,
    /// (deployment, apogee) times when a recovery device opened before apogee (a motor
    /// delay too short): OpenRocket's apogee is then lowered by it.
    pub deployed_before_apogee: Option<(f64, f64)>,
}

/// The result of an import.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The vehicle file (TOML).
    pub vehicle_toml: String,
    /// The thrust curve CSV to write beside the vehicle file (its name in the options), when
    /// it comes from the saved simulation.
    pub thrust_csv: Option<String>,
    /// The `[drag]` CSV to write beside the vehicle file, when asked for.
    pub drag_csv: Option<String>,
    /// Dry mass (structure, inner components, motor hardware), CG and inertias.
    pub dry: MassPoint,
    /// The loaded motor at lift-off (hardware and propellant).
    pub motor: MassPoint,
    /// Propellant mass, kg.
    pub propellant_mass: f64,
    /// The lift-off vehicle (dry plus propellant).
    pub liftoff: MassPoint,
    /// Body length, nose tip to base, m.
    pub length: f64,
    /// The motor's designation in the simulated configuration.
    pub motor_designation: String,
    /// The saved simulation used.
    pub simulation: SavedSimulation,
    /// What the vehicle file does not carry (said to the user).
    pub notes: Vec<String>,
}

fn err(file: &str, key: &str, message: impl Into<String>) -> Error {
    Error::Config {
        file: file.to_string(),
        line: 0,
        key: key.to_string(),
        message: message.into(),
    }
}

/// Read an `.ork` file: a zip holding `rocket.ork` (or any single `.ork`/`.xml` entry), or
/// the XML itself.
pub fn read_ork(path: &Path) -> Result<String, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let file = path.display().to_string();
    if bytes.starts_with(b"PK") {
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(&bytes))
            .map_err(|e| err(&file, "", format!("not a readable OpenRocket zip: {e}")))?;
        let names: Vec<String> = z
            .file_names()
            .filter_map(|n| n.ok().map(|n| n.to_string()))
            .collect();
        let name = names
            .iter()
            .find(|n| n.as_str() == "rocket.ork")
            .or_else(|| {
                names
                    .iter()
                    .find(|n| n.ends_with(".ork") || n.ends_with(".xml"))
            })
            .ok_or_else(|| {
                err(
                    &file,
                    "",
                    "the zip holds no `rocket.ork` XML document (not an OpenRocket design)",
                )
            })?
            .clone();
        let mut s = String::new();
        z.by_name(&name)
            .map_err(|e| err(&file, "", format!("reading `{name}` in the zip: {e}")))?
            .read_to_string(&mut s)
            .map_err(|e| err(&file, "", format!("reading `{name}` in the zip: {e}")))?;
        Ok(s)
    } else {
        let s = String::from_utf8(bytes).map_err(|_| {
            err(
                &file,
                "",
                "neither a zip nor UTF-8 XML (not an OpenRocket design)",
            )
        })?;
        if !s.trim_start().starts_with('<') {
            return Err(err(
                &file,
                "",
                "neither a zip nor XML (not an OpenRocket design)",
            ));
        }
        Ok(s)
    }
}

type Node<'a, 'i> = roxmltree::Node<'a, 'i>;

fn elems<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}
fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    elems(n).find(|c| c.tag_name().name() == tag)
}
fn text<'a>(n: Node<'a, '_>, tag: &str) -> Option<&'a str> {
    child(n, tag).and_then(|c| c.text()).map(str::trim)
}
fn comp_name(n: Node) -> String {
    text(n, "name").unwrap_or("").to_string()
}

/// Whether `<tag>` is missing or `auto` (OpenRocket then sizes it from its neighbours).
fn is_auto(n: Node, tag: &str) -> bool {
    text(n, tag).is_none_or(|t| t.starts_with("auto"))
}

/// The reading context: file name for messages.
struct Ctx<'f> {
    file: &'f str,
}

impl Ctx<'_> {
    fn fail(&self, n: Node, message: impl Into<String>) -> Error {
        err(
            self.file,
            "",
            format!(
                "component `{}` ({}): {}",
                comp_name(n),
                kind_name(n.tag_name().name()),
                message.into()
            ),
        )
    }
    /// A number, `auto` followed by its current value, or `auto` alone (None).
    fn num_opt(&self, n: Node, tag: &str) -> Result<Option<f64>, Error> {
        let Some(t) = text(n, tag) else {
            return Ok(None);
        };
        let t = t.strip_prefix("auto").unwrap_or(t).trim();
        if t.is_empty() {
            return Ok(None);
        }
        t.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(Some)
            .ok_or_else(|| self.fail(n, format!("<{tag}> `{t}` is not a number")))
    }
    /// A component's instances (rings, lugs, buttons): their count (at least 1) and the
    /// axial separation between them, m (default 0).
    fn instances(&self, n: Node) -> Result<(usize, f64), Error> {
        let count = self.num_opt(n, "instancecount")?.unwrap_or(1.0).max(1.0) as usize;
        Ok((count, self.num_opt(n, "instanceseparation")?.unwrap_or(0.0)))
    }
    /// A radius that OpenRocket sizes automatically when it is missing or `auto`: then `auto`.
    fn radius_or_auto(&self, n: Node, tag: &str, auto: f64) -> Result<f64, Error> {
        if is_auto(n, tag) {
            Ok(auto)
        } else {
            self.num(n, tag)
        }
    }
    fn num(&self, n: Node, tag: &str) -> Result<f64, Error> {
        self.num_opt(n, tag)?
            .ok_or_else(|| self.fail(n, format!("<{tag}> is missing")))
    }
    fn density(&self, n: Node, tag: &str) -> Result<f64, Error> {
        let m = child(n, tag).ok_or_else(|| self.fail(n, format!("<{tag}> is missing")))?;
        m.attribute("density")
            .and_then(|d| d.parse::<f64>().ok())
            .filter(|d| d.is_finite() && *d >= 0.0)
            .ok_or_else(|| self.fail(n, format!("<{tag}> has no valid density")))
    }
}

fn kind_name(tag: &str) -> &str {
    match tag {
        "nosecone" => "nose cone",
        "bodytube" => "body tube",
        "transition" => "transition",
        "trapezoidfinset" => "trapezoidal fin set",
        "ellipticalfinset" => "elliptical fin set",
        "freeformfinset" => "free-form fin set",
        "tubefinset" => "tube fin set",
        "launchlug" => "launch lug",
        "railbutton" => "rail button",
        "innertube" => "inner tube",
        "tubecoupler" => "tube coupler",
        "centeringring" => "centering ring",
        "bulkhead" => "bulkhead",
        "engineblock" => "engine block",
        "parachute" => "parachute",
        "streamer" => "streamer",
        "shockcord" => "shock cord",
        "masscomponent" => "mass component",
        "podset" => "pod set",
        "parallelstage" => "parallel stage (boosters)",
        "stage" => "stage",
        other => other,
    }
}

/// An outer component in karman's vocabulary, TOML text.
#[derive(Default)]
struct Shape {
    nose: Option<String>,
    body: Vec<String>,
    fins: Vec<String>,
    rail_buttons: Vec<String>,
    launch_lugs: Vec<String>,
    /// Aft end of the last body component, m.
    end: f64,
    /// Largest radius, m.
    max_radius: f64,
    /// Aft radius of the last outer component.
    aft_radius: f64,
}

struct MotorMount {
    /// Aft end of the motor, m from the nose tip.
    aft: f64,
    designation: String,
    manufacturer: String,
    diameter: f64,
    length: f64,
}

struct Walk<'f, 'c> {
    ctx: &'f Ctx<'f>,
    config: &'c str,
    shape: Shape,
    mount: Option<MotorMount>,
    parachutes: Vec<(String, f64, String, f64)>,
}

fn finish(ctx: &Ctx, n: Node) -> Result<Option<&'static str>, Error> {
    let Some(f) = text(n, "finish") else {
        return Ok(None);
    };
    Ok(Some(
        match f.to_ascii_lowercase().replace(['_', ' '], "").as_str() {
            "rough" => "rough",
            "roughunfinished" => "rough_unfinished",
            "unfinished" => "unfinished",
            "normal" => "regular_paint",
            "smooth" => "smooth_paint",
            "optimum" => "optimum_paint",
            "polished" => "polished",
            "finishpolished" => "finish_polished",
            "mirror" => "mirror",
            _ => return Err(ctx.fail(n, format!("unknown finish `{f}`"))),
        },
    ))
}

fn finish_line(f: Option<&str>) -> String {
    f.map(|f| format!("finish = \"{f}\"\n")).unwrap_or_default()
}

/// Hollow cylinder (ring) from x0 to x0 + l with outer and inner radii.
fn ring(density: f64, ro: f64, ri: f64, x0: f64, l: f64) -> MassPoint {
    let ri = ri.clamp(0.0, ro);
    let m = density * PI * (ro * ro - ri * ri) * l;
    MassPoint {
        mass: m,
        cg: x0 + l / 2.0,
        axial: m * (ro * ro + ri * ri) / 2.0,
        transverse: m * (3.0 * (ro * ro + ri * ri) + l * l) / 12.0,
    }
}

/// Profile radius of an OpenRocket transition shape at `x` in [0, length] from its narrow end
/// `r0 = 0` (a nose): OpenRocket's `Transition.Shape.getRadius`.
fn profile(shape: &str, x: f64, radius: f64, length: f64, k: f64) -> f64 {
    let u = (x / length).clamp(0.0, 1.0);
    match shape {
        "conical" => radius * u,
        "ogive" => {
            let (mut x, mut length) = (x, length);
            if length < radius {
                x *= radius / length;
                length = radius;
            }
            if k < 1e-3 {
                return radius * x / length;
            }
            let rc = ((length * length + radius * radius)
                * (((2.0 - k) * length).powi(2) + (k * radius).powi(2))
                / (4.0 * (k * radius).powi(2)))
            .sqrt();
            let l = length / k;
            let y0 = (rc * rc - l * l).max(0.0).sqrt();
            ((rc * rc - (l - x) * (l - x)).max(0.0)).sqrt() - y0
        }
        "ellipsoid" => radius * (2.0 * u - u * u).max(0.0).sqrt(),
        "power" => {
            if k <= 1e-5 {
                if x <= 1e-5 { 0.0 } else { radius }
            } else {
                radius * u.powf(k)
            }
        }
        "parabolic" => radius * (2.0 * u - k * u * u) / (2.0 - k),
        "haack" => {
            let th = (1.0 - 2.0 * u).clamp(-1.0, 1.0).acos();
            radius
                * ((th - (2.0 * th).sin() / 2.0 + k * th.sin().powi(3)) / PI)
                    .max(0.0)
                    .sqrt()
        }
        _ => radius * u,
    }
}

/// Shell of revolution by OpenRocket's integration (`SymmetricComponent.calculateProperties`):
/// `DIVISIONS` frusta, the wall's thickness measured normal to the surface.
fn shell(
    density: f64,
    r: impl Fn(f64) -> f64,
    length: f64,
    thickness: Option<f64>,
    x0: f64,
) -> MassPoint {
    let mut acc = MassPoint {
        cg: x0,
        ..Default::default()
    };
    let frustum = |l: f64, a: f64, b: f64| -> (f64, f64) {
        let v = PI * l / 3.0 * (a * a + a * b + b * b);
        let c = if v > 0.0 {
            l * (a * a + 2.0 * a * b + 3.0 * b * b) / (4.0 * (a * a + a * b + b * b))
        } else {
            l / 2.0
        };
        (v, c)
    };
    for n in 0..DIVISIONS {
        let x1 = n as f64 * length / DIVISIONS as f64;
        let x2 = (n + 1) as f64 * length / DIVISIONS as f64;
        let l = x2 - x1;
        let (r1o, r2o) = (r(x1), r(x2));
        let (r1i, r2i) = match thickness {
            None => (0.0, 0.0),
            Some(t) => {
                let h = t * (r2o - r1o).hypot(l) / l;
                ((r1o - h).max(0.0), (r2o - h).max(0.0))
            }
        };
        let (vo, co) = frustum(l, r1o, r2o);
        let (vi, ci) = frustum(l, r1i, r2i);
        let v = vo - vi;
        if v <= 0.0 {
            continue;
        }
        let c = (co * vo - ci * vi) / v;
        let m = density * v;
        let (ro, ri) = ((r1o + r2o) / 2.0, (r1i + r2i) / 2.0);
        acc = acc.add(MassPoint {
            mass: m,
            cg: x0 + x1 + c,
            axial: m * (ro * ro + ri * ri) / 2.0,
            transverse: m * (3.0 * (ro * ro + ri * ri) + l * l) / 12.0,
        });
    }
    acc
}

impl Walk<'_, '_> {
    /// Axial position of a child's fore end from the nose tip.
    fn place(
        &self,
        n: Node,
        parent_top: f64,
        parent_len: f64,
        len: f64,
        after: f64,
    ) -> Result<f64, Error> {
        let pos = child(n, "position").or_else(|| child(n, "axialoffset"));
        let Some(p) = pos else {
            return Ok(after);
        };
        let kind = p
            .attribute("type")
            .or_else(|| p.attribute("method"))
            .unwrap_or("after");
        let off: f64 = p
            .text()
            .map(str::trim)
            .unwrap_or("0")
            .parse()
            .map_err(|_| self.ctx.fail(n, "<position> is not a number"))?;
        Ok(match kind {
            "after" => after,
            "top" => parent_top + off,
            "middle" => parent_top + parent_len / 2.0 - len / 2.0 + off,
            "bottom" => parent_top + parent_len - len + off,
            "absolute" => off,
            other => return Err(self.ctx.fail(n, format!("unknown position type `{other}`"))),
        })
    }

    /// Mass of a component and its subcomponents, with the overrides applied; outer shape
    /// entries added on the way.
    fn component(
        &mut self,
        n: Node,
        parent: Option<(Node, f64, f64, f64)>,
        after: f64,
    ) -> Result<(MassPoint, f64, f64), Error> {
        let c = self.ctx;
        let tag = n.tag_name().name();
        let (ptop, plen, pinner) = parent.map(|p| (p.1, p.2, p.3)).unwrap_or((0.0, 0.0, 0.0));
        let unsupported = |what: &str| -> Error { c.fail(n, format!("{what} is not supported")) };
        let len = match tag {
            "nosecone" | "transition" | "bodytube" | "innertube" | "tubecoupler" | "launchlug"
            | "centeringring" | "bulkhead" | "engineblock" => c.num(n, "length")?,
            "trapezoidfinset" => c.num(n, "rootchord")?,
            "parachute" | "streamer" | "shockcord" | "masscomponent" => {
                c.num_opt(n, "packedlength")?.unwrap_or(0.0)
            }
            "railbutton" => c.num(n, "outerdiameter")?,
            "tubefinset" => {
                return Err(unsupported(
                    "a tube fin set (karman's fins are flat trapezoids)",
                ));
            }
            "freeformfinset" => {
                return Err(unsupported(
                    "a free-form fin set (karman's fins are trapezoidal)",
                ));
            }
            "ellipticalfinset" => {
                return Err(unsupported(
                    "an elliptical fin set (karman's fins are trapezoidal; approximate it by a trapezoidal set in OpenRocket)",
                ));
            }
            "podset" => return Err(unsupported("a pod set")),
            "parallelstage" => return Err(unsupported("a parallel stage (boosters)")),
            "stage" => return Err(unsupported("a stage inside a component")),
            other => {
                return Err(c.fail(
                    n,
                    format!("unknown component type <{other}> is not supported"),
                ));
            }
        };
        let top = self.place(n, ptop, plen, len, after)?;
        let mut own = MassPoint {
            cg: top + len / 2.0,
            ..Default::default()
        };
        // inner radius offered to the children (auto outer radii of rings, couplers)
        let mut inner_for_children = pinner;
        match tag {
            "nosecone" | "transition" => {
                let rho = c.density(n, "material")?;
                let shape_name = text(n, "shape").unwrap_or("conical").to_ascii_lowercase();
                let k = c.num_opt(n, "shapeparameter")?.unwrap_or(0.0);
                let filled = text(n, "thickness") == Some("filled");
                let t = if filled {
                    None
                } else {
                    Some(c.num(n, "thickness")?)
                };
                let aft_r = c.num(n, "aftradius")?;
                let fore_r = if tag == "nosecone" {
                    0.0
                } else if text(n, "foreradius").is_some_and(|t| t.starts_with("auto"))
                    && self.shape.aft_radius > 0.0
                {
                    self.shape.aft_radius
                } else {
                    c.num(n, "foreradius")?
                };
                if text(n, "isflipped") == Some("true") {
                    return Err(unsupported("a flipped nose cone (a tail cone)"));
                }
                if tag == "nosecone" {
                    if self.shape.nose.is_some() || !self.shape.body.is_empty() {
                        return Err(
                            c.fail(n, "a nose cone behind the first component is not supported")
                        );
                    }
                    own = shell(rho, |x| profile(&shape_name, x, aft_r, len, k), len, t, top);
                    let (kind, param) = match shape_name.as_str() {
                        "conical" => ("conical", None),
                        "ogive" if k >= 1.0 - 1e-9 => ("tangent_ogive", None),
                        "ogive" if k < 1e-3 => ("conical", None),
                        "ogive" => {
                            let (l, r) = (len.max(aft_r), aft_r);
                            if len < aft_r {
                                return Err(c.fail(n, "a secant ogive shorter than its radius (OpenRocket rescales it) is not supported"));
                            }
                            let rc = ((l * l + r * r)
                                * (((2.0 - k) * l).powi(2) + (k * r).powi(2))
                                / (4.0 * (k * r).powi(2)))
                            .sqrt();
                            ("secant_ogive", Some(rc))
                        }
                        "ellipsoid" => ("elliptical", None),
                        "power" => {
                            if k <= 0.0 {
                                return Err(c.fail(n, "a power-series nose of power 0 (a flat-faced cylinder) is not supported"));
                            }
                            ("power_series", Some(k))
                        }
                        "parabolic" => ("parabolic", Some(k)),
                        "haack" => ("haack", Some(k)),
                        other => return Err(c.fail(n, format!("unknown nose shape `{other}`"))),
                    };
                    let mut s = format!(
                        "[nose]\nkind = \"{kind}\"\nlength = {len}\ndiameter = {}\n",
                        2.0 * aft_r
                    );
                    if let Some(p) = param {
                        let _ = writeln!(s, "shape_parameter = {p}");
                    }
                    s += &finish_line(finish(c, n)?);
                    self.shape.nose = Some(s);
                } else {
                    if shape_name != "conical" {
                        return Err(c.fail(n, format!("a {shape_name} transition is not supported (karman's transitions are conical)")));
                    }
                    own = shell(rho, |x| fore_r + (aft_r - fore_r) * x / len, len, t, top);
                    if (top - self.shape.end).abs() > 1e-6 {
                        return Err(c.fail(n, "the outer components do not join"));
                    }
                    self.shape.body.push(format!(
                        "[[body]]\nkind = \"transition\"\nlength = {len}\nfore_diameter = {}\naft_diameter = {}\n{}",
                        2.0 * fore_r,
                        2.0 * aft_r,
                        finish_line(finish(c, n)?)
                    ));
                }
                // shoulders (inside, ahead of the fore end and behind the aft end)
                for (side, sign) in [("fore", -1.0), ("aft", 1.0)] {
                    let sl = c
                        .num_opt(n, &format!("{side}shoulderlength"))?
                        .unwrap_or(0.0);
                    let sr = c
                        .num_opt(n, &format!("{side}shoulderradius"))?
                        .unwrap_or(0.0);
                    let st = c
                        .num_opt(n, &format!("{side}shoulderthickness"))?
                        .unwrap_or(0.0);
                    let capped = text(n, &format!("{side}shouldercapped")) == Some("true");
                    let x0 = if sign < 0.0 { top - sl } else { top + len };
                    if sl > 1e-6 {
                        own = own.add(ring(rho, sr, sr - st, x0, sl));
                    }
                    if capped {
                        let xc = if sign < 0.0 {
                            top - sl
                        } else {
                            top + len + sl - st
                        };
                        own = own.add(ring(rho, (sr - st).max(0.0), 0.0, xc, st));
                    }
                }
                self.shape.end = top + len;
                self.shape.max_radius = self.shape.max_radius.max(aft_r).max(fore_r);
                self.shape.aft_radius = aft_r;
                inner_for_children = match t {
                    None => 0.0,
                    Some(t) => aft_r - t,
                };
            }
            "bodytube" => {
                let rho = c.density(n, "material")?;
                let auto_r = text(n, "radius").is_some_and(|t| t.starts_with("auto"));
                // an automatic radius follows the component ahead (its saved value may be stale)
                let r = if auto_r && self.shape.aft_radius > 0.0 {
                    self.shape.aft_radius
                } else {
                    c.num(n, "radius")?
                };
                let t = c.num(n, "thickness")?;
                if (top - self.shape.end).abs() > 1e-6 {
                    return Err(c.fail(n, "the outer components do not join"));
                }
                own = ring(rho, r, r - t, top, len);
                self.shape.body.push(format!(
                    "[[body]]\nkind = \"tube\"\nlength = {len}\ndiameter = {}\n{}",
                    2.0 * r,
                    finish_line(finish(c, n)?)
                ));
                self.shape.end = top + len;
                self.shape.max_radius = self.shape.max_radius.max(r);
                self.shape.aft_radius = r;
                inner_for_children = r - t;
            }
            "innertube" | "tubecoupler" => {
                let rho = c.density(n, "material")?;
                let ro = c.radius_or_auto(n, "outerradius", pinner)?;
                let t = c.num(n, "thickness")?;
                own = ring(rho, ro, ro - t, top, len);
                inner_for_children = ro - t;
                if tag == "innertube" {
                    let cluster = text(n, "clusterconfiguration").unwrap_or("single");
                    if cluster != "single" {
                        return Err(c.fail(n, format!("a motor cluster (`{cluster}`) is not supported (one motor on the axis)")));
                    }
                    if let Some(mm) = child(n, "motormount") {
                        let motor = elems(mm)
                            .filter(|m| m.tag_name().name() == "motor")
                            .find(|m| m.attribute("configid") == Some(self.config));
                        if let Some(m) = motor {
                            if self.mount.is_some() {
                                return Err(c.fail(n, "a second motor mount with a motor in the configuration is not supported (one motor)"));
                            }
                            let overhang = c.num_opt(mm, "overhang")?.unwrap_or(0.0);
                            self.mount = Some(MotorMount {
                                aft: top + len + overhang,
                                designation: text(m, "designation").unwrap_or("").to_string(),
                                manufacturer: text(m, "manufacturer").unwrap_or("").to_string(),
                                diameter: c.num(m, "diameter")?,
                                length: c.num(m, "length")?,
                            });
                        }
                    }
                }
            }
            "centeringring" | "bulkhead" | "engineblock" => {
                let rho = c.density(n, "material")?;
                let ro = c.radius_or_auto(n, "outerradius", pinner)?;
                let ri = match tag {
                    "bulkhead" => 0.0,
                    "engineblock" => ro - c.num(n, "thickness")?,
                    _ => {
                        if is_auto(n, "innerradius") {
                            self.inner_tube_radius(parent.map(|p| p.0), top, len, ptop, plen)?
                        } else {
                            c.num(n, "innerradius")?
                        }
                    }
                };
                let (count, sep) = c.instances(n)?;
                own = MassPoint {
                    cg: top,
                    ..Default::default()
                };
                for i in 0..count {
                    own = own.add(ring(rho, ro, ri, top + i as f64 * sep, len));
                }
            }
            "launchlug" => {
                let rho = c.density(n, "material")?;
                let r = c.num(n, "radius")?;
                let t = c.num(n, "thickness")?;
                let (count, sep) = c.instances(n)?;
                own = MassPoint {
                    cg: top,
                    ..Default::default()
                };
                for i in 0..count {
                    let mut m = ring(rho, r, r - t, top + i as f64 * sep, len);
                    // the lug rides on the body surface
                    let d = self.shape.aft_radius_at_parent(pinner) + r;
                    m.axial += m.mass * d * d;
                    m.transverse += m.mass * d * d / 2.0;
                    own = own.add(m);
                }
                if count > 1 && sep > len + 1e-9 {
                    return Err(c.fail(n, "several launch lugs spaced apart are not supported (one lug per component)"));
                }
                self.shape.launch_lugs.push(format!(
                    "[[launch_lugs]]\ncount = {count}\nouter_diameter = {}\ninner_diameter = {}\nlength = {len}\nposition = {top}\n{}",
                    2.0 * r,
                    2.0 * (r - t),
                    finish_line(finish(c, n)?)
                ));
            }
            "railbutton" => {
                let rho = c.density(n, "material")?;
                let od = c.num(n, "outerdiameter")?;
                let id = c.num(n, "innerdiameter")?;
                let h = c.num(n, "height")?;
                let hb = c.num_opt(n, "baseheight")?.unwrap_or(0.0);
                let hf = c.num_opt(n, "flangeheight")?.unwrap_or(0.0);
                let hs = c.num_opt(n, "screwheight")?.unwrap_or(0.0);
                let (count, sep) = c.instances(n)?;
                let v = PI * (od / 2.0).powi(2) * hf
                    + PI * (id / 2.0).powi(2) * (h - hb - hf).max(0.0)
                    + PI * (od / 2.0).powi(2) * hb
                    + 2.0 / 3.0 * PI * (od / 2.0).powi(2) * hs;
                own = MassPoint {
                    cg: top,
                    ..Default::default()
                };
                let d = self.shape.aft_radius_at_parent(pinner) + h / 2.0;
                for i in 0..count {
                    let m = rho * v;
                    own = own.add(MassPoint {
                        mass: m,
                        cg: top + i as f64 * sep + od / 2.0,
                        axial: m * d * d,
                        transverse: m * d * d / 2.0,
                    });
                }
                self.shape.rail_buttons.push(format!(
                    "[[rail_buttons]]\ncount = {count}\nouter_diameter = {od}\nheight = {h}\nposition = {top}\n{}",
                    finish_line(finish(c, n)?)
                ));
            }
            "trapezoidfinset" => {
                let rho = c.density(n, "material")?;
                let count = c
                    .num_opt(n, "fincount")?
                    .or(c.num_opt(n, "instancecount")?)
                    .unwrap_or(3.0) as usize;
                let cr = len;
                let ct = c.num(n, "tipchord")?;
                let span = c.num(n, "height")?;
                let sweep = c.num(n, "sweeplength")?;
                let t = c.num(n, "thickness")?;
                let cant = c.num_opt(n, "cant")?.unwrap_or(0.0);
                if cant.abs() > 1e-9 {
                    return Err(c.fail(n, format!("canted fins ({cant} deg) are not supported")));
                }
                if !(3..=8).contains(&count) {
                    return Err(c.fail(
                        n,
                        format!("{count} fins in a set are not supported (karman: 3 to 8)"),
                    ));
                }
                if c.num_opt(n, "radiusoffset")?.unwrap_or(0.0).abs() > 1e-9 {
                    return Err(c.fail(
                        n,
                        "fins off the body surface (radius offset) are not supported",
                    ));
                }
                if c.num_opt(n, "filletradius")?.unwrap_or(0.0) > 0.0 {
                    return Err(c.fail(n, "fin fillets are not supported"));
                }
                let cs = text(n, "crosssection")
                    .unwrap_or("square")
                    .to_ascii_lowercase();
                let rel_vol = match cs.as_str() {
                    "square" => 1.0,
                    "rounded" => 0.99,
                    "airfoil" => 0.85,
                    other => return Err(c.fail(n, format!("unknown cross section `{other}`"))),
                };
                let area = (cr + ct) / 2.0 * span;
                let xc =
                    (sweep * (cr + 2.0 * ct) + cr * cr + cr * ct + ct * ct) / (3.0 * (cr + ct));
                let yc = span * (cr + 2.0 * ct) / (3.0 * (cr + ct));
                let mf = rho * area * t * rel_vol;
                // the tab, below the root
                let th = c.num_opt(n, "tabheight")?.unwrap_or(0.0);
                let tl = c.num_opt(n, "tablength")?.unwrap_or(0.0);
                let tp = c.num_opt(n, "tabposition")?.unwrap_or(0.0);
                let rel = child(n, "tabposition")
                    .and_then(|p| p.attribute("relativeto"))
                    .unwrap_or("front");
                let tab_x = match rel {
                    "center" | "middle" => cr / 2.0 - tl / 2.0 + tp,
                    "end" | "bottom" => cr - tl + tp,
                    _ => tp,
                } + tl / 2.0;
                let mt = rho * th * tl * t;
                let rb = self.shape.aft_radius_at_parent(pinner);
                let each = MassPoint {
                    mass: mf,
                    cg: top + xc,
                    axial: 0.0,
                    transverse: 0.0,
                }
                .add(MassPoint {
                    mass: mt,
                    cg: top + tab_x,
                    ..Default::default()
                });
                let rr = if each.mass > 0.0 {
                    (mf * (rb + yc) + mt * (rb - th / 2.0)) / each.mass
                } else {
                    rb
                };
                let m = each.mass * count as f64;
                own = MassPoint {
                    mass: m,
                    cg: each.cg,
                    axial: m * (rr * rr + span * span / 18.0),
                    transverse: m * (rr * rr / 2.0 + cr * cr / 18.0),
                };
                let mut s = format!(
                    "[[fins]]\ncount = {count}\nroot_chord = {cr}\ntip_chord = {ct}\nspan = {span}\nsweep_length = {sweep}\nposition = {top}\nthickness = {t}\ncross_section = \"{cs}\"\n"
                );
                s += &finish_line(finish(c, n)?);
                self.shape.fins.push(s);
            }
            "parachute" | "streamer" | "shockcord" | "masscomponent" => {
                let m = match tag {
                    "masscomponent" => c.num(n, "mass")?,
                    "shockcord" => c.num(n, "cordlength")? * c.density(n, "material")?,
                    "streamer" => {
                        c.num(n, "striplength")?
                            * c.num(n, "stripwidth")?
                            * c.density(n, "material")?
                    }
                    _ => {
                        let d = c.num(n, "diameter")?;
                        let lines = c.num_opt(n, "linecount")?.unwrap_or(0.0)
                            * c.num_opt(n, "linelength")?.unwrap_or(0.0);
                        let line_rho = if lines > 0.0 {
                            c.density(n, "linematerial")?
                        } else {
                            0.0
                        };
                        c.density(n, "material")? * PI * d * d / 4.0 + lines * line_rho
                    }
                };
                let r = c.num_opt(n, "packedradius")?.unwrap_or(0.0);
                own = MassPoint {
                    mass: m,
                    cg: top + len / 2.0,
                    axial: m * r * r / 2.0,
                    transverse: m * (3.0 * r * r + len * len) / 12.0,
                };
                if tag == "parachute" {
                    let d = c.num(n, "diameter")?;
                    let cd = c.num_opt(n, "cd")?.unwrap_or(0.8);
                    let event = text(n, "deployevent").unwrap_or("ejection").to_string();
                    let alt = c.num_opt(n, "deployaltitude")?.unwrap_or(0.0);
                    self.parachutes
                        .push((comp_name(n), cd * PI * d * d / 4.0, event, alt));
                } else if tag == "streamer" {
                    self.parachutes
                        .push((comp_name(n), 0.0, "streamer".into(), 0.0));
                }
            }
            _ => {}
        }
        // own overrides
        let ov_mass = c.num_opt(n, "overridemass")?;
        let ov_sub_mass = text(n, "overridesubcomponentsmass") == Some("true");
        let ov_cg = c.num_opt(n, "overridecg")?;
        let ov_sub_cg = text(n, "overridesubcomponentscg") == Some("true");
        if let (Some(m), false) = (ov_mass, ov_sub_mass) {
            own = own.scaled(m);
        }
        if let (Some(x), false) = (ov_cg, ov_sub_cg) {
            own.cg = top + x;
        }
        let mut total = own;
        if let Some(subs) = child(n, "subcomponents") {
            for s in elems(subs) {
                let (m, _, _) = self.component(s, Some((n, top, len, inner_for_children)), top)?;
                total = total.add(m);
            }
        }
        if let (Some(m), true) = (ov_mass, ov_sub_mass) {
            total = total.scaled(m);
        }
        if let (Some(x), true) = (ov_cg, ov_sub_cg) {
            total.cg = top + x;
        }
        Ok((total, top, top + len))
    }

    /// Outer radius of an inner tube among the siblings that overlaps [x, x + len] (the auto
    /// inner radius of a centering ring), else 0.
    fn inner_tube_radius(
        &self,
        parent: Option<Node>,
        x: f64,
        len: f64,
        ptop: f64,
        plen: f64,
    ) -> Result<f64, Error> {
        let Some(p) = parent else { return Ok(0.0) };
        let Some(subs) = child(p, "subcomponents") else {
            return Ok(0.0);
        };
        let mut best: f64 = 0.0;
        for s in elems(subs).filter(|s| s.tag_name().name() == "innertube") {
            let l = self.ctx.num(s, "length")?;
            let top = self.place(s, ptop, plen, l, ptop)?;
            if top <= x + len + 1e-9 && top + l >= x - 1e-9 {
                best = best.max(self.ctx.num(s, "outerradius")?);
            }
        }
        Ok(best)
    }
}

impl Shape {
    /// The body radius at a child's parent: the last outer radius seen (children are read
    /// after their parent body tube).
    fn aft_radius_at_parent(&self, _inner: f64) -> f64 {
        self.aft_radius
    }
}

fn parse_num_list(s: &str) -> Vec<f64> {
    s.split(',')
        .map(|v| v.trim().parse::<f64>().unwrap_or(f64::NAN))
        .collect()
}

fn read_simulation(sim: Node) -> SavedSimulation {
    let mut out = SavedSimulation {
        name: text(sim, "name").unwrap_or("").to_string(),
        ..Default::default()
    };
    let Some(fd) = child(sim, "flightdata") else {
        return out;
    };
    out.max_altitude = fd.attribute("maxaltitude").and_then(|v| v.parse().ok());
    let Some(db) = child(fd, "databranch") else {
        return out;
    };
    let event = |kind: &str| {
        elems(db)
            .filter(|e| e.has_tag_name("event") && e.attribute("type") == Some(kind))
            .filter_map(|e| e.attribute("time")?.parse::<f64>().ok())
            .fold(None, |a: Option<f64>, t| Some(a.map_or(t, |a| a.min(t))))
    };
    if let (Some(d), Some(a)) = (event("recoverydevicedeployment"), event("apogee"))
        && d < a
    {
        out.deployed_before_apogee = Some((d, a));
    }
    let types: Vec<&str> = db.attribute("types").unwrap_or("").split(',').collect();
    let col = |name: &str| types.iter().position(|t| *t == name);
    let rows: Vec<Vec<f64>> = elems(db)
        .filter(|e| e.tag_name().name() == "datapoint")
        .filter_map(|e| e.text())
        .map(parse_num_list)
        .collect();
    let get = |row: &Vec<f64>, c: Option<usize>| {
        c.and_then(|c| row.get(c).copied())
            .filter(|v| v.is_finite())
    };
    let cd = col("Drag coefficient");
    let (t, thrust, mass, cg, cp, mach, mm, iy, vz) = (
        col("Time"),
        col("Thrust"),
        col("Mass"),
        col("CG location"),
        col("CP location"),
        col("Mach number"),
        col("Motor mass"),
        col("Longitudinal moment of inertia"),
        col("Vertical velocity"),
    );
    if let Some(r0) = rows.first() {
        out.mass0 = get(r0, mass);
        out.cg0 = get(r0, cg);
        out.transverse_inertia0 = get(r0, iy);
    }
    if let (Some(a), Some(b)) = (
        rows.first().and_then(|r| get(r, mm)),
        rows.last().and_then(|r| get(r, mm)),
    ) {
        out.motor_mass = Some((a, b));
    }
    let ascent = || {
        rows.iter()
            .take_while(|r| get(r, vz).is_none_or(|v| v >= 0.0))
    };
    let aoa = col("Angle of attack");
    let least_aoa = |lo: f64, hi: f64| {
        ascent()
            .filter_map(|r| Some((get(r, mach)?, get(r, cp)?, get(r, aoa)?)))
            .filter(|p| p.0 >= lo && p.0 <= hi)
            .min_by(|a, b| a.2.total_cmp(&b.2))
            .map(|p| (p.0, p.1))
    };
    out.cp_low_mach = least_aoa(0.03, 0.3).or_else(|| least_aoa(0.0, f64::INFINITY));
    // the axial drag at incidence below 0.05 rad (on and just off the rod, at walking speed,
    // OpenRocket's coefficient is that of the rocket broadside to a cross wind)
    out.drag = ascent()
        .filter(|r| get(r, col("Angle of attack")).is_some_and(|a| a.abs() <= 0.05))
        .filter_map(|r| {
            let f = get(r, thrust).unwrap_or(0.0);
            Some((get(r, mach)?, get(r, cd)?, f > 0.0))
        })
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .collect();
    let mut last_t = f64::NEG_INFINITY;
    for r in &rows {
        if let (Some(ti), Some(f)) = (get(r, t), get(r, thrust))
            && ti > last_t
        {
            out.thrust.push((ti, f.max(0.0)));
            last_t = ti;
        }
    }
    out
}

/// A user's motor file: total and propellant mass, kg (RASP header, or RockSim `.rse`
/// attributes in grams); the vehicle file names the motor file itself.
fn read_motor_file(path: &Path) -> Result<(f64, f64), Error> {
    let file = path.display().to_string();
    let s = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "rse" {
        let doc = roxmltree::Document::parse(&s)
            .map_err(|e| err(&file, "", format!("not a RockSim .rse XML file: {e}")))?;
        let eng = doc
            .descendants()
            .find(|n| n.has_tag_name("engine"))
            .ok_or_else(|| err(&file, "", "no <engine> element"))?;
        let g = |a: &str| -> Result<f64, Error> {
            eng.attribute(a)
                .and_then(|v| v.parse::<f64>().ok())
                .ok_or_else(|| err(&file, a, "missing or not a number in <engine>"))
        };
        // (the curve itself is read by `[motor]`, which takes `.rse` files: trajectory::rse)
        Ok((g("initWt")? / 1000.0, g("propWt")? / 1000.0))
    } else {
        let header = s
            .lines()
            .map(str::trim)
            .find(|l| !l.is_empty() && !l.starts_with(';'))
            .ok_or_else(|| err(&file, "", "empty motor file"))?;
        let f: Vec<&str> = header.split_whitespace().collect();
        if f.len() < 7 {
            return Err(err(
                &file,
                "",
                "the RASP header line (name diameter length delays propellant-mass total-mass maker) is missing",
            ));
        }
        let num = |i: usize, what: &str| -> Result<f64, Error> {
            f[i].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| {
                    err(
                        &file,
                        what,
                        format!("`{}` in the RASP header is not a positive number", f[i]),
                    )
                })
        };
        Ok((num(5, "total mass")?, num(4, "propellant mass")?))
    }
}

/// Import an OpenRocket design.
pub fn import(path: &Path, opts: &ImportOptions) -> Result<Imported, Error> {
    let xml = read_ork(path)?;
    let file = path.display().to_string();
    let doc = roxmltree::Document::parse(&xml)
        .map_err(|e| err(&file, "", format!("not well-formed XML: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "openrocket" {
        return Err(err(
            &file,
            "",
            format!(
                "the document is <{}>, not an OpenRocket <openrocket> design",
                root.tag_name().name()
            ),
        ));
    }
    let ctx = Ctx { file: &file };
    let rocket =
        child(root, "rocket").ok_or_else(|| err(&file, "", "no <rocket> in the design"))?;
    let name = text(rocket, "name")
        .unwrap_or("OpenRocket design")
        .to_string();
    let stages: Vec<Node> = child(rocket, "subcomponents")
        .map(|s| elems(s).collect())
        .unwrap_or_default();
    if stages.len() != 1 {
        let what = stages.get(1).map(|s| comp_name(*s)).unwrap_or_default();
        return Err(err(
            &file,
            "",
            format!(
                "component `{what}` (stage): {} stages; multi-stage rockets are not supported (one stage)",
                stages.len()
            ),
        ));
    }
    let stage = stages[0];
    if stage.tag_name().name() != "stage" {
        return Err(ctx.fail(stage, "not a stage under the rocket"));
    }
    // the simulation
    let sims: Vec<Node> = child(root, "simulations")
        .map(|s| elems(s).filter(|e| e.has_tag_name("simulation")).collect())
        .unwrap_or_default();
    let k = opts.simulation.unwrap_or(1);
    let sim = *sims.get(k.wrapping_sub(1)).ok_or_else(|| {
        err(
            &file,
            "",
            format!(
                "simulation {k} asked for; the design holds {} saved simulations (1 to {})",
                sims.len(),
                sims.len()
            ),
        )
    })?;
    let cond = child(sim, "conditions")
        .ok_or_else(|| err(&file, "", format!("simulation {k} has no <conditions>")))?;
    let config = text(cond, "configid").unwrap_or("").to_string();
    let saved = read_simulation(sim);

    let mut w = Walk {
        ctx: &ctx,
        config: &config,
        shape: Shape::default(),
        mount: None,
        parachutes: Vec::new(),
    };
    let mut dry = MassPoint::default();
    let mut after = 0.0;
    if let Some(subs) = child(stage, "subcomponents") {
        for s in elems(subs) {
            let (m, _, end) = w.component(s, None, after)?;
            dry = dry.add(m);
            after = end;
        }
    }
    // stage overrides
    if let Some(m) = ctx.num_opt(stage, "overridemass")? {
        dry = dry.scaled(m);
    }
    if let Some(x) = ctx.num_opt(stage, "overridecg")? {
        dry.cg = x;
    }
    if w.shape.nose.is_none() {
        return Err(err(
            &file,
            "",
            "the design has no nose cone as its first component",
        ));
    }
    let length = w.shape.end;
    let mount = w.mount.take().ok_or_else(|| {
        err(
            &file,
            "",
            format!("simulation {k}'s motor configuration puts no motor in any motor mount"),
        )
    })?;

    // the motor: masses and thrust
    let mut notes = Vec::new();
    let (motor_total, propellant, thrust_line, thrust_csv) = if let Some(mf) = &opts.motor_file {
        let (total, prop) = read_motor_file(mf)?;
        let written = opts
            .motor_file_as_written
            .clone()
            .unwrap_or_else(|| mf.display().to_string());
        (
            total,
            prop,
            format!("thrust_curve = \"{}\"\n", written.replace('\\', "/")),
            None,
        )
    } else {
        let (m0, m1) = saved.motor_mass.ok_or_else(|| {
            err(&file, "", format!("simulation {k} holds no Motor mass series; give the motor's curve with --motor FILE.eng"))
        })?;
        if saved.thrust.len() < 3 || saved.thrust.iter().all(|p| p.1 <= 0.0) {
            return Err(err(
                &file,
                "",
                format!(
                    "simulation {k} holds no Thrust series; give the motor's curve with --motor FILE.eng"
                ),
            ));
        }
        let mut csv = String::from("time_s,thrust_N\n");
        // up to the first zero after the burn
        let mut burning = false;
        for &(t, f) in &saved.thrust {
            let _ = writeln!(csv, "{t},{f}");
            if f > 0.0 {
                burning = true;
            } else if burning {
                break;
            }
        }
        notes.push(format!(
            "thrust curve: simulation {k}'s Thrust series ({} as OpenRocket flew it), written as {}",
            mount.designation, opts.thrust_csv_name
        ));
        (
            m0,
            m0 - m1,
            format!("thrust_curve = \"{}\"\n", opts.thrust_csv_name),
            Some(csv),
        )
    };
    if !(propellant > 0.0 && propellant < motor_total) {
        return Err(err(
            &file,
            "",
            format!(
                "motor {}: propellant mass {propellant} kg is not between 0 and its total mass {motor_total} kg",
                mount.designation
            ),
        ));
    }
    let motor_cg = mount.aft - mount.length / 2.0;
    let rm = mount.diameter / 2.0;
    let case = MassPoint {
        mass: motor_total - propellant,
        cg: motor_cg,
        axial: (motor_total - propellant) * rm * rm,
        transverse: (motor_total - propellant) * (6.0 * rm * rm + mount.length.powi(2)) / 12.0,
    };
    let prop_pt = MassPoint {
        mass: propellant,
        cg: motor_cg,
        axial: propellant * rm * rm / 2.0,
        transverse: propellant * (3.0 * rm * rm + mount.length.powi(2)) / 12.0,
    };
    let structure = dry;
    let dry = structure.add(case);
    let liftoff = dry.add(prop_pt);

    // launch conditions
    let num = |tag: &str, def: f64| -> f64 {
        text(cond, tag).and_then(|v| v.parse().ok()).unwrap_or(def)
    };
    let rail = num("launchrodlength", 1.0);
    let angle = num("launchrodangle", 0.0);
    let heading = num("launchroddirection", 90.0);
    let site = num("launchaltitude", 0.0);
    let lat = num("launchlatitude", 0.0);
    let wind_speed = num("windaverage", 0.0);
    let wind_dir = num("winddirection", 0.0).to_degrees();
    if let Some(wm) = text(cond, "windmodeltype")
        && !wm.eq_ignore_ascii_case("average")
    {
        notes.push(format!("wind: the simulation's `{wm}` wind model is flown as its average wind, {wind_speed} m/s"));
    }
    if let Some((d, a)) = saved.deployed_before_apogee {
        notes.push(format!("recovery: simulation {k} opens a recovery device at t = {d} s, before its apogee at {a} s (motor delay); karman flies to apogee without it"));
    }
    if num("windturbulence", 0.0) > 0.0 {
        notes.push("wind: turbulence intensity dropped (karman's wind is steady)".into());
    }

    // recovery
    let mut recovery = String::new();
    let chutes: Vec<_> = w.parachutes.iter().filter(|p| p.2 != "streamer").collect();
    for p in w.parachutes.iter().filter(|p| p.2 == "streamer") {
        notes.push(format!(
            "recovery: streamer `{}` dropped (karman's recovery is drogue + main parachute)",
            p.0
        ));
    }
    let drogue: Vec<_> = chutes.iter().filter(|p| p.2 != "altitude").collect();
    let main: Vec<_> = chutes.iter().filter(|p| p.2 == "altitude").collect();
    if !chutes.is_empty() {
        let dsum: f64 = drogue.iter().map(|p| p.1).sum();
        let msum: f64 = main.iter().map(|p| p.1).sum();
        let (d, m, alt) = match (dsum > 0.0, msum > 0.0) {
            (true, true) => (
                dsum,
                dsum + msum,
                main.iter().map(|p| p.3).fold(0.0, f64::max),
            ),
            (true, false) => (dsum, dsum, 0.0),
            (false, true) => {
                notes.push(
                    "recovery: no device opens at apogee; the main's drag area is used from apogee"
                        .into(),
                );
                (msum, msum, 0.0)
            }
            _ => (0.0, 0.0, 0.0),
        };
        if d > 0.0 {
            let _ = write!(
                recovery,
                "\n[recovery]            # {}\ndrogue_drag_area = {d}\ndrogue_delay = 0.0\nmain_drag_area = {m}\nmain_altitude = {alt}\n",
                chutes
                    .iter()
                    .map(|p| format!("`{}` ({}) C_D S {:.4} m^2", p.0, p.2, p.1))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }

    let s = &w.shape;
    let mut v = String::new();
    let _ = writeln!(
        v,
        "# Imported from the OpenRocket design `{}` by `karman import` (docs/import.md).\n\
         # Motor {} {} ({}), simulation {k} `{}`.\n\
         # Masses: OpenRocket's rules (material density x volume, given masses, overrides);\n\
         # structure {:.5} kg at {:.5} m, motor hardware {:.5} kg, propellant {:.5} kg at {:.5} m.",
        path.file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default(),
        mount.manufacturer,
        mount.designation,
        if opts.motor_file.is_some() {
            "curve from the given motor file"
        } else {
            "curve from the saved simulation"
        },
        saved.name,
        structure.mass,
        structure.cg,
        case.mass,
        propellant,
        motor_cg
    );
    for n in &notes {
        let _ = writeln!(v, "# {n}");
    }
    let _ = writeln!(
        v,
        "schema = \"karman/vehicle/v1\"\nname = {}\n",
        toml_str(&name)
    );
    let _ = writeln!(
        v,
        "[launch]\nrail_length = {rail}\nelevation_deg = {}\nheading_deg = {heading}\nsite_altitude = {site}\nlatitude_deg = {lat}\n",
        90.0 - angle
    );
    if wind_speed > 0.0 {
        let _ = writeln!(v, "[wind]\nspeed = {wind_speed}\nfrom_deg = {wind_dir}\n");
    }
    let _ = writeln!(
        v,
        "[motor]\n{thrust_line}propellant_mass = {propellant}\nexit_position = {}\n",
        mount.aft
    );
    let _ = writeln!(
        v,
        "[mass]\nkind = \"dry-plus-motor\"\ndry_mass = {}\ndry_cg = {}\ndry_inertia_axial = {}\ndry_inertia_transverse = {}\npropellant_cg = {motor_cg}\npropellant_radius = {rm}\npropellant_length = {}\n",
        dry.mass, dry.cg, dry.axial, dry.transverse, mount.length
    );
    let _ = writeln!(
        v,
        "[shape]\nreference_diameter = {}\nnozzle_exit_diameter = {}   # the motor's diameter (OpenRocket models no nozzle)\nfinish = \"regular_paint\"\n",
        2.0 * s.max_radius,
        mount.diameter.min(2.0 * s.aft_radius)
    );
    v += s.nose.as_deref().unwrap_or("");
    for part in s
        .body
        .iter()
        .chain(&s.fins)
        .chain(&s.rail_buttons)
        .chain(&s.launch_lugs)
    {
        v.push('\n');
        v += part;
    }
    v += &recovery;
    let mut drag_csv = None;
    if let Some(name) = &opts.drag_csv_name {
        let csv = drag_table(&saved.drag).ok_or_else(|| {
            err(&file, "", format!("simulation {k} holds no Drag coefficient and Mach number series over its ascent"))
        })?;
        let _ = write!(
            v,
            "\n[drag]                # simulation {k}'s drag coefficient (OpenRocket), coast and burn\nfile = \"{name}\"\nmach = \"mach\"\npower_off = \"power_off\"\npower_on = \"power_on\"\ninterpolation = \"linear\"\n"
        );
        drag_csv = Some(csv);
    }
    Ok(Imported {
        vehicle_toml: v,
        thrust_csv,
        drag_csv,
        dry,
        motor: case.add(prop_pt),
        propellant_mass: propellant,
        liftoff,
        length,
        motor_designation: mount.designation,
        simulation: saved,
        notes,
    })
}

/// Mach bins of the saved drag coefficient, 0.005 wide.
const DRAG_BIN: f64 = 0.005;

/// A CSV `mach,power_off,power_on` of the saved drag coefficient: the points of each phase
/// averaged in Mach bins, linearly interpolated onto the common bins and held beyond the
/// phase's own range (the burn alone gives both when there is no coast, and the reverse).
fn drag_table(points: &[(f64, f64, bool)]) -> Option<String> {
    let binned = |on: bool| -> Vec<(f64, f64)> {
        let mut bins: std::collections::BTreeMap<i64, (f64, f64, usize)> = Default::default();
        for &(m, cd, _) in points.iter().filter(|p| p.2 == on) {
            let e = bins.entry((m / DRAG_BIN).floor() as i64).or_default();
            e.0 += m;
            e.1 += cd;
            e.2 += 1;
        }
        bins.values()
            .map(|&(m, c, n)| (m / n as f64, c / n as f64))
            .collect()
    };
    let (off, on) = (binned(false), binned(true));
    let (off, on) = match (off.is_empty(), on.is_empty()) {
        (true, true) => return None,
        (true, false) => (on.clone(), on),
        (false, true) => (off.clone(), off),
        _ => (off, on),
    };
    let at = |c: &[(f64, f64)], m: f64| -> f64 {
        if m <= c[0].0 {
            return c[0].1;
        }
        for w in c.windows(2) {
            if m <= w[1].0 {
                return w[0].1 + (w[1].1 - w[0].1) * (m - w[0].0) / (w[1].0 - w[0].0);
            }
        }
        c[c.len() - 1].1
    };
    let mut machs: Vec<f64> = off.iter().chain(&on).map(|p| p.0).collect();
    machs.sort_by(f64::total_cmp);
    machs.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let mut csv = String::from("mach,power_off,power_on\n");
    for m in machs {
        let _ = writeln!(csv, "{m},{},{}", at(&off, m), at(&on, m));
    }
    Some(csv)
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn solid_cone_mass_and_cg_are_closed_form() {
        // a filled cone: m = rho pi R^2 L / 3, CG 3L/4 from the tip, I_axial = 3/10 m R^2
        let (rho, r, l) = (1000.0, 0.05, 0.3);
        let m = shell(rho, |x| profile("conical", x, r, l, 0.0), l, None, 0.1);
        assert!(rel(m.mass, rho * PI * r * r * l / 3.0) < 1e-12, "{m:?}");
        assert!(rel(m.cg, 0.1 + 0.75 * l) < 1e-12);
        assert!(rel(m.axial, 0.3 * m.mass * r * r) < 1e-3, "{m:?}");
    }

    #[test]
    fn thin_conical_shell_is_its_surface_times_thickness() {
        // a wall t << R: V = pi R s t (s the slant), CG 2L/3 from the tip
        let (rho, r, l, t) = (1.0, 0.05, 0.3, 1e-5);
        let m = shell(rho, |x| profile("conical", x, r, l, 0.0), l, Some(t), 0.0);
        let s = r.hypot(l);
        assert!(rel(m.mass, PI * r * s * t) < 2e-3, "{m:?}");
        assert!(rel(m.cg, 2.0 * l / 3.0) < 2e-3, "{m:?}");
    }

    #[test]
    fn nose_profiles_reach_the_base_radius() {
        for (shape, k) in [
            ("conical", 0.0),
            ("ogive", 1.0),
            ("ogive", 0.5),
            ("ellipsoid", 0.0),
            ("power", 0.5),
            ("parabolic", 0.75),
            ("haack", 0.0),
            ("haack", 1.0 / 3.0),
        ] {
            let r = profile(shape, 0.4, 0.05, 0.4, k);
            assert!(rel(r, 0.05) < 1e-9, "{shape} {k}: {r}");
            assert!(profile(shape, 0.0, 0.05, 0.4, k).abs() < 1e-12, "{shape}");
        }
        // the tangent ogive: r = sqrt(rho^2 - (L - x)^2) + R - rho, rho = (R^2 + L^2) / 2R
        let (r, l, x): (f64, f64, f64) = (0.05, 0.4, 0.1);
        let rc = (r * r + l * l) / (2.0 * r);
        let want = (rc * rc - (l - x) * (l - x)).sqrt() + r - rc;
        assert!(rel(profile("ogive", x, r, l, 1.0), want) < 1e-9);
    }

    #[test]
    fn ring_inertias_are_closed_form() {
        let m = ring(2700.0, 0.05, 0.04, 1.0, 0.5);
        let mass = 2700.0 * PI * (0.05f64.powi(2) - 0.04f64.powi(2)) * 0.5;
        assert!(rel(m.mass, mass) < 1e-12);
        assert!(rel(m.cg, 1.25) < 1e-12);
        assert!(rel(m.axial, mass * (0.0025 + 0.0016) / 2.0) < 1e-12);
        // parallel axes: two halves about the common CG
        let a = ring(2700.0, 0.05, 0.04, 1.0, 0.25).add(ring(2700.0, 0.05, 0.04, 1.25, 0.25));
        assert!(rel(a.transverse, m.transverse) < 1e-12);
    }
}
