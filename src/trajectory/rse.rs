//! RockSim engine files (`.rse`, XML): the first `<engine>` element's attributes (`propWt`
//! propellant mass in g, `dia` diameter in mm, `exitDia` nozzle exit in mm, `code`, `Type`, ...)
//! and its `<eng-data t= f= m= cg=/>` points (s, N, g, mm), read into a [`ThrustCurve`].

use super::vehicle::ThrustCurve;
use crate::error::Error;

/// One XML start tag: its name, attributes and the line it starts on.
struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, &'a str)>,
    line: usize,
}

fn config(path: &str, line: usize, key: &str, message: impl Into<String>) -> Error {
    Error::Config {
        file: path.into(),
        line,
        key: key.into(),
        message: message.into(),
    }
}

/// The start tags of `text` in order (comments, declarations and end tags skipped).
fn tags<'a>(path: &str, text: &'a str) -> Result<Vec<Tag<'a>>, Error> {
    let line_of = |at: usize| text[..at].matches('\n').count() + 1;
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(k) = text[at..].find('<') {
        let start = at + k;
        let rest = &text[start..];
        if rest.starts_with("<!--") {
            let end = rest.find("-->").ok_or_else(|| {
                config(
                    path,
                    line_of(start),
                    "xml",
                    "a comment `<!--` is never closed",
                )
            })?;
            at = start + end + 3;
            continue;
        }
        let end = rest.find('>').ok_or_else(|| {
            config(
                path,
                line_of(start),
                "xml",
                "a tag `<` is never closed by `>`",
            )
        })?;
        let body = &rest[1..end];
        if body.contains('<') {
            return Err(config(
                path,
                line_of(start),
                "xml",
                "a tag `<` is never closed by `>`",
            ));
        }
        at = start + end + 1;
        if body.starts_with('/') || body.starts_with('?') || body.starts_with('!') {
            continue;
        }
        let body = body.trim_end_matches('/').trim();
        let name_end = body.find(|c: char| c.is_whitespace()).unwrap_or(body.len());
        let name = &body[..name_end];
        let mut attrs = Vec::new();
        let mut s = body[name_end..].trim_start();
        while !s.is_empty() {
            let eq = s.find('=').ok_or_else(|| {
                config(
                    path,
                    line_of(start),
                    name,
                    format!(
                        "attribute `{}` has no `=value`",
                        s.split_whitespace().next().unwrap_or(s)
                    ),
                )
            })?;
            let key = s[..eq].trim();
            let v = s[eq + 1..].trim_start();
            let quote = v
                .chars()
                .next()
                .filter(|&c| c == '"' || c == '\'')
                .ok_or_else(|| {
                    config(
                        path,
                        line_of(start),
                        name,
                        format!("attribute `{key}`: value not quoted"),
                    )
                })?;
            let close = v[1..].find(quote).ok_or_else(|| {
                config(
                    path,
                    line_of(start),
                    name,
                    format!("attribute `{key}`: quote never closed"),
                )
            })?;
            attrs.push((key, &v[1..1 + close]));
            s = v[close + 2..].trim_start();
        }
        out.push(Tag {
            name,
            attrs,
            line: line_of(start),
        });
    }
    Ok(out)
}

impl Tag<'_> {
    fn get(&self, key: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map(|(_, v)| *v)
    }
    fn number(&self, path: &str, key: &str) -> Result<Option<f64>, Error> {
        self.get(key)
            .map(|v| {
                v.trim().parse::<f64>().map_err(|_| {
                    config(
                        path,
                        self.line,
                        key,
                        format!("<{} {key}=\"{v}\">: not a number", self.name),
                    )
                })
            })
            .transpose()
    }
}

impl ThrustCurve {
    /// Parse a RockSim `.rse` engine file (its first `<engine>`): thrust points from
    /// `<eng-data t= f=>`, propellant mass from `propWt` (g), nozzle exit from `exitDia` (mm;
    /// 80 % of `dia` when 0 or absent, as for a RASP file). A curve whose first point is
    /// after 0 ramps from (0, 0) as a RASP curve does.
    pub fn from_rse(path: &str, text: &str, exit_position: f64) -> Result<Self, Error> {
        let tags = tags(path, text)?;
        let engines: Vec<usize> = (0..tags.len())
            .filter(|&i| tags[i].name.eq_ignore_ascii_case("engine"))
            .collect();
        let Some(&first) = engines.first() else {
            return Err(config(path, 1, "engine", "no <engine> element"));
        };
        let engine = &tags[first];
        let last = engines.get(1).copied().unwrap_or(tags.len());
        let prop = engine.number(path, "propWt")?.ok_or_else(|| {
            config(
                path,
                engine.line,
                "propWt",
                "<engine> has no propWt (propellant mass, g)",
            )
        })?;
        let dia = engine.number(path, "dia")?.unwrap_or(0.0);
        let exit = engine.number(path, "exitDia")?.unwrap_or(0.0);
        let exit_radius = if exit > 0.0 { 0.5 * exit } else { 0.4 * dia } * 1e-3;
        let (mut t, mut f) = (Vec::new(), Vec::new());
        for tag in &tags[first + 1..last] {
            if !tag.name.eq_ignore_ascii_case("eng-data") {
                continue;
            }
            let need = |key: &str| {
                tag.number(path, key)?.ok_or_else(|| {
                    config(path, tag.line, key, format!("<eng-data> has no `{key}`"))
                })
            };
            let (ti, fi) = (need("t")?, need("f")?);
            if t.last().is_some_and(|&tl| ti <= tl) {
                return Err(config(
                    path,
                    tag.line,
                    "t",
                    format!(
                        "time {ti} s does not follow the previous point's {} s",
                        t[t.len() - 1]
                    ),
                ));
            }
            t.push(ti);
            f.push(fi);
        }
        if t.len() < 2 {
            return Err(config(
                path,
                engine.line,
                "data",
                format!(
                    "<engine> has {} <eng-data> points; a curve needs 2 or more",
                    t.len()
                ),
            ));
        }
        if t.first().is_some_and(|&t0| t0 > 0.0) {
            t.insert(0, 0.0);
            f.insert(0, 0.0);
        }
        Self::new(
            path,
            t,
            f,
            prop * 1e-3,
            std::f64::consts::PI * exit_radius * exit_radius,
            exit_position,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RSE: &str = r#"<engine-database>
 <engine-list>
  <!-- a made-up motor: 2 s, 1000 N s -->
  <engine mfg="Test" code="J500" Type="reloadable" dia="54." len="400." initWt="1500."
          propWt="640." exitDia="0." delays="0" tDiv="10">
   <comments>test</comments>
   <data>
    <eng-data t="0.1" f="500." m="640." cg="200."/>
    <eng-data t="1.9" f="500." m="40." cg="200."/>
    <eng-data t="2.0" f="0." m="0." cg="200."/>
   </data>
  </engine>
 </engine-list>
</engine-database>
"#;

    #[test]
    fn rse_file_gives_its_curve_and_propellant() {
        let m = ThrustCurve::from_rse("j.rse", RSE, 2.0).unwrap();
        assert_eq!(m.thrust.domain(), (0.0, 2.0));
        assert!((m.propellant_mass - 0.64).abs() < 1e-15);
        // the trapezoid (0,0)-(0.1,500)-(1.9,500)-(2,0) with linear pieces: 950 N s
        let lin = m
            .with_interpolation(crate::interp::Interpolation::Linear)
            .unwrap();
        assert!(
            (lin.total_impulse() - 950.0).abs() < 1e-9,
            "{}",
            lin.total_impulse()
        );
        // exit 80 % of the 54 mm diameter
        let r: f64 = (lin.exit_area / std::f64::consts::PI).sqrt();
        assert!((r - 0.0216).abs() < 1e-15);
    }

    #[test]
    fn malformed_rse_files_name_file_and_line() {
        let err = |text: &str| {
            ThrustCurve::from_rse("j.rse", text, 2.0)
                .unwrap_err()
                .to_string()
        };
        let e = err(&RSE.replace("propWt=\"640.\"", "propWt=\"6x0\""));
        assert!(e.contains("j.rse:4") && e.contains("propWt"), "{e}");
        let e = err(&RSE.replace("propWt=\"640.\"", ""));
        assert!(e.contains("propWt"), "{e}");
        let e = err(&RSE.replace("t=\"1.9\"", "t=\"0.05\""));
        assert!(e.contains("j.rse:9"), "{e}");
        let e = err(&RSE.replace("f=\"500.\" m=\"40.\"", "m=\"40.\""));
        assert!(e.contains("j.rse:9") && e.contains("`f`"), "{e}");
        let e = err(&RSE.replace(
            "<eng-data t=\"2.0\" f=\"0.\" m=\"0.\" cg=\"200.\"/>",
            "<eng-data t=\"2.0\"",
        ));
        assert!(e.contains("never closed"), "{e}");
        let e = err("<engine-database></engine-database>");
        assert!(e.contains("no <engine>"), "{e}");
    }
}
