//! SVG line plots (plotters, SVG backend: no system libraries needed).

use crate::error::Error;
use plotters::prelude::*;
use std::path::Path;

/// One named series of (x, y) points.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Draw markers instead of a line (measured data).
    pub markers: bool,
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// Write an SVG line plot of `series` to `path` (written atomically).
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<(), Error> {
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    // no finite point (an empty front): unit axes, not an infinite range, on which the
    // axis key points of plotters never terminate
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if !(x0 < x1) {
        x1 = x0 + 1.0;
    }
    if !(y0 < y1) {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area();
        let err = |e: &dyn std::fmt::Display| Error::invalid("plot", title, e.to_string());
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()
            .map_err(|e| err(&e))?;
        for (i, s) in series.iter().enumerate() {
            let c = COLOURS[i % COLOURS.len()];
            let data = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite());
            if s.markers {
                chart
                    .draw_series(data.map(|p| Circle::new(p, 2, c.filled())))
                    .map_err(|e| err(&e))?
                    .label(s.label)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.filled()));
            } else {
                chart
                    .draw_series(LineSeries::new(data, c.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(s.label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                    });
            }
        }
        if series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    super::write_atomic(path, svg.as_bytes())
}

/// How a [`Curve`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// Filled dots.
    Dots,
    /// A line through filled dots.
    LineDots,
    /// Hollow rings (e.g. points without a certificate).
    Rings,
    /// Hollow triangles (reference designs).
    Triangles,
    /// Crosses.
    Crosses,
}

/// One named curve of a [`Panel`].
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Points (non-finite ones are skipped).
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub mark: Mark,
}

impl Curve {
    /// A curve.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>, mark: Mark) -> Self {
        Curve {
            label: label.into(),
            points,
            mark,
        }
    }
}

/// One set of axes: curves and horizontal limit lines (a bound, drawn dashed in black across
/// the panel, with its label in the legend).
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// x axis label with unit, e.g. `time [s]`.
    pub x_label: String,
    /// y axis label with unit.
    pub y_label: String,
    /// Curves.
    pub curves: Vec<Curve>,
    /// Horizontal limit lines: label and value.
    pub limits: Vec<(String, f64)>,
    /// x range (`None`: the curves' range, padded), e.g. one time axis for several panels.
    pub x_range: Option<(f64, f64)>,
}

/// A figure of panels stacked vertically, each with its legend to the right of its axes (a
/// legend outside the axes hides no point).
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title.
    pub title: String,
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

/// Figure width and the width of the legend column, px.
const FIG_WIDTH: u32 = 960;
const LEGEND_WIDTH: u32 = 270;
/// Characters of a legend line (longer labels wrap at a space).
const LEGEND_CHARS: usize = 28;
/// Height of one panel, px.
const PANEL_HEIGHT: u32 = 340;
/// Caption height, px.
const CAPTION: u32 = 40;

/// Finite range of `values` padded by 5 % (a unit range around a single value; 0..1 when
/// none is finite).
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if !(lo < hi) {
        // a constant: from 0 when it is 0 (a count that stayed 0), else +-10 %
        if lo == 0.0 {
            return (0.0, 1.0);
        }
        let w = 0.1 * lo.abs();
        return (lo - w, hi + w);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// `text` in lines of at most `width` characters, broken at spaces (a longer word stays whole).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    for word in text.split(' ') {
        match lines.last_mut() {
            Some(l) if l.chars().count() + 1 + word.chars().count() <= width => {
                l.push(' ');
                l.push_str(word);
            }
            _ => lines.push(word.to_string()),
        }
    }
    lines
}

fn draw_mark<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    mark: Mark,
    c: RGBColor,
    (x, y): (i32, i32),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match mark {
        Mark::Line => area.draw(&PathElement::new(
            vec![(x - 12, y), (x + 12, y)],
            c.stroke_width(2),
        )),
        Mark::Dashed => {
            area.draw(&PathElement::new(
                vec![(x - 12, y), (x - 3, y)],
                c.stroke_width(2),
            ))?;
            area.draw(&PathElement::new(
                vec![(x + 3, y), (x + 12, y)],
                c.stroke_width(2),
            ))
        }
        Mark::Dots => area.draw(&Circle::new((x, y), 4, c.filled())),
        Mark::LineDots => {
            area.draw(&PathElement::new(
                vec![(x - 12, y), (x + 12, y)],
                c.stroke_width(2),
            ))?;
            area.draw(&Circle::new((x, y), 4, c.filled()))
        }
        Mark::Rings => area.draw(&Circle::new((x, y), 5, c.stroke_width(2))),
        Mark::Triangles => area.draw(&TriangleMarker::new((x, y), 7, c.stroke_width(2))),
        Mark::Crosses => area.draw(&Cross::new((x, y), 5, c.stroke_width(2))),
    }
}

impl Figure {
    /// A figure with one panel.
    pub fn single(title: impl Into<String>, panel: Panel) -> Self {
        Figure {
            title: title.into(),
            panels: vec![panel],
        }
    }

    /// The figure as SVG text (no XML declaration: it can be inlined in XHTML).
    pub fn svg(&self) -> Result<String, Error> {
        let n = self.panels.len().max(1) as u32;
        let height = CAPTION + n * PANEL_HEIGHT;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (FIG_WIDTH, height)).into_drawing_area();
            let title = self.title.as_str();
            let err = |e: &dyn std::fmt::Display| Error::invalid("plot", title, e.to_string());
            root.fill(&WHITE).map_err(|e| err(&e))?;
            let root = root
                .titled(title, ("sans-serif", 24))
                .map_err(|e| err(&e))?;
            let areas = root.split_evenly((n as usize, 1));
            for (panel, area) in self.panels.iter().zip(areas) {
                let (axes, legend) = area.split_horizontally(FIG_WIDTH - LEGEND_WIDTH);
                let (x0, x1) = match panel.x_range {
                    Some((a, b)) if a < b => (a, b),
                    _ => padded_range(
                        panel
                            .curves
                            .iter()
                            .flat_map(|c| c.points.iter().map(|p| p.0)),
                    ),
                };
                let (y0, y1) = padded_range(
                    panel
                        .curves
                        .iter()
                        .flat_map(|c| c.points.iter().map(|p| p.1))
                        .chain(panel.limits.iter().map(|l| l.1)),
                );
                let mut chart = ChartBuilder::on(&axes)
                    .margin(10)
                    .x_label_area_size(50)
                    .y_label_area_size(80)
                    .build_cartesian_2d(x0..x1, y0..y1)
                    .map_err(|e| err(&e))?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .y_desc(panel.y_label.as_str())
                    .label_style(("sans-serif", 15))
                    .axis_desc_style(("sans-serif", 17))
                    .light_line_style(RGBColor(235, 235, 235))
                    .draw()
                    .map_err(|e| err(&e))?;
                let mut entries: Vec<(String, Mark, RGBColor)> = Vec::new();
                for (label, value) in &panel.limits {
                    chart
                        .draw_series(DashedLineSeries::new(
                            [(x0, *value), (x1, *value)],
                            10,
                            6,
                            BLACK.stroke_width(2),
                        ))
                        .map_err(|e| err(&e))?;
                    entries.push((label.clone(), Mark::Dashed, BLACK));
                }
                for (i, curve) in panel.curves.iter().enumerate() {
                    let c = COLOURS[i % COLOURS.len()];
                    let data: Vec<(f64, f64)> = curve
                        .points
                        .iter()
                        .copied()
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .collect();
                    let line = |style: ShapeStyle| LineSeries::new(data.iter().copied(), style);
                    let r = match curve.mark {
                        Mark::Line => chart.draw_series(line(c.stroke_width(2))).map(|_| ()),
                        Mark::Dashed => chart
                            .draw_series(DashedLineSeries::new(
                                data.iter().copied(),
                                8,
                                5,
                                c.stroke_width(2),
                            ))
                            .map(|_| ()),
                        Mark::LineDots => match chart.draw_series(line(c.stroke_width(2))) {
                            Ok(_) => chart
                                .draw_series(data.iter().map(|&p| Circle::new(p, 4, c.filled())))
                                .map(|_| ()),
                            Err(e) => Err(e),
                        },
                        Mark::Dots => chart
                            .draw_series(data.iter().map(|&p| Circle::new(p, 4, c.filled())))
                            .map(|_| ()),
                        Mark::Rings => chart
                            .draw_series(data.iter().map(|&p| Circle::new(p, 5, c.stroke_width(2))))
                            .map(|_| ()),
                        Mark::Triangles => chart
                            .draw_series(
                                data.iter()
                                    .map(|&p| TriangleMarker::new(p, 7, c.stroke_width(2))),
                            )
                            .map(|_| ()),
                        Mark::Crosses => chart
                            .draw_series(data.iter().map(|&p| Cross::new(p, 5, c.stroke_width(2))))
                            .map(|_| ()),
                    };
                    r.map_err(|e| err(&e))?;
                    entries.push((curve.label.clone(), curve.mark, c));
                }
                let mut y = 30;
                for (label, mark, c) in &entries {
                    draw_mark(&legend, *mark, *c, (20, y)).map_err(|e| err(&e))?;
                    for line in wrap(label, LEGEND_CHARS) {
                        legend
                            .draw(&Text::new(
                                line,
                                (40, y - 8),
                                ("sans-serif", 15).into_font().color(&BLACK),
                            ))
                            .map_err(|e| err(&e))?;
                        y += 19;
                    }
                    y += 6;
                }
            }
            root.present().map_err(|e| err(&e))?;
        }
        Ok(svg)
    }

    /// Write the figure to `path` (atomically); returns its SVG text.
    pub fn write(&self, path: &Path) -> Result<String, Error> {
        let svg = self.svg()?;
        super::write_atomic(path, svg.as_bytes())?;
        Ok(svg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degenerate_series_still_give_a_plot() {
        let dir = std::env::temp_dir().join(format!("karman-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let cases: [Vec<(f64, f64)>; 4] = [
            vec![],
            vec![(f64::NAN, 1.0), (2.0, f64::INFINITY)],
            vec![(3.0, 4.0)],
            vec![(1.0, 2.0), (1.0, 2.0)],
        ];
        for (i, points) in cases.into_iter().enumerate() {
            let path = dir.join(format!("{i}.svg"));
            let series = [
                Series {
                    label: "front",
                    points,
                    markers: true,
                },
                Series {
                    label: "refined",
                    points: vec![],
                    markers: false,
                },
            ];
            line_plot(&path, "degenerate", "x", "y", &series).unwrap();
            assert!(std::fs::read_to_string(&path).unwrap().starts_with("<svg"));
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
