//! One small chart model drawn with plotters' SVG backend: line series (solid or dashed),
//! horizontal and vertical reference lines with labels, linear or log axes, a legend and a
//! title. Every figure of the report is a [`Chart`] (or a row of them).
//!
//! Log axes are drawn by plotting `log10` of the data on a linear axis whose tick labels read
//! `10^k`; non-positive or non-finite samples are dropped, and an axis with no finite data
//! falls back to a unit range, so a figure never has NaN axes.

use plotters::coord::Shift;
use plotters::prelude::*;

/// Colours used for series, in order (the matplotlib "tab10" start, readable on white).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(127, 127, 127),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
];

/// A line series.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Colour.
    pub color: RGBColor,
    /// Dashed instead of solid.
    pub dashed: bool,
}

impl Series {
    /// A solid series.
    pub fn new(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>, color: RGBColor) -> Self {
        Self { name: name.into(), x, y, color, dashed: false }
    }

    /// The same series dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// A labelled reference line.
#[derive(Clone, Debug)]
pub struct RefLine {
    /// Position (in data units, before any log transform).
    pub at: f64,
    /// Legend entry.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
}

/// A chart.
#[derive(Clone, Debug, Default)]
pub struct Chart {
    /// Title (says what to look for).
    pub title: String,
    /// X axis label with unit.
    pub x_label: String,
    /// Y axis label with unit.
    pub y_label: String,
    /// Line series.
    pub series: Vec<Series>,
    /// Horizontal reference lines.
    pub hlines: Vec<RefLine>,
    /// Vertical reference lines.
    pub vlines: Vec<RefLine>,
    /// Log10 x axis.
    pub log_x: bool,
    /// Log10 y axis.
    pub log_y: bool,
    /// Fixed y range (data units).
    pub y_range: Option<(f64, f64)>,
    /// Where the legend goes (default: upper right).
    pub legend: Legend,
}

/// Legend placement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Legend {
    /// Upper right corner.
    #[default]
    UpperRight,
    /// Lower right corner.
    LowerRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower left corner.
    LowerLeft,
}

fn tf(v: f64, log: bool) -> Option<f64> {
    if !v.is_finite() {
        return None;
    }
    if log { (v > 0.0).then(|| v.log10()) } else { Some(v) }
}

fn range(vals: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs()) {
        let d = 0.5 * (1.0 + lo.abs());
        return (lo - d, hi + d);
    }
    let p = pad * (hi - lo);
    (lo - p, hi + p)
}

fn tick_label(v: f64, log: bool) -> String {
    if log {
        let k = v.round();
        if (v - k).abs() < 1e-6 {
            format!("1e{}", k as i64)
        } else {
            let x = 10f64.powf(v);
            let d = (2 - x.log10().floor() as i64).clamp(0, 12) as usize;
            format!("{x:.d$}")
        }
    } else if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-3 {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

impl Chart {
    /// Draws the chart into `area`.
    pub fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        let pts = |s: &Series| -> Vec<(f64, f64)> {
            s.x.iter().zip(&s.y).filter_map(|(&x, &y)| Some((tf(x, self.log_x)?, tf(y, self.log_y)?))).collect()
        };
        let data: Vec<Vec<(f64, f64)>> = self.series.iter().map(pts).collect();
        let xs = data.iter().flatten().map(|p| p.0).chain(self.vlines.iter().filter_map(|l| tf(l.at, self.log_x)));
        let (x0, x1) = range(xs, 0.0);
        let (y0, y1) = match self.y_range {
            Some((a, b)) => (tf(a, self.log_y).unwrap_or(0.0), tf(b, self.log_y).unwrap_or(1.0)),
            None => range(
                data.iter().flatten().map(|p| p.1).chain(self.hlines.iter().filter_map(|l| tf(l.at, self.log_y))),
                0.05,
            ),
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(72)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        let (lx, ly) = (self.log_x, self.log_y);
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|v| tick_label(*v, lx))
            .y_label_formatter(&|v| tick_label(*v, ly))
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.08))
            .draw()
            .map_err(err)?;
        for (s, d) in self.series.iter().zip(&data) {
            let style = ShapeStyle::from(&s.color).stroke_width(2);
            let anno = if s.dashed {
                chart.draw_series(DashedLineSeries::new(d.iter().copied(), 8, 5, style)).map_err(err)?
            } else {
                chart.draw_series(LineSeries::new(d.iter().copied(), style)).map_err(err)?
            };
            let c = s.color;
            anno.label(&s.name).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], ShapeStyle::from(&c).stroke_width(2))
            });
        }
        for l in &self.hlines {
            if let Some(y) = tf(l.at, self.log_y) {
                let c = l.color;
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(x0, y), (x1, y)],
                        4,
                        4,
                        ShapeStyle::from(&c).stroke_width(1),
                    ))
                    .map_err(err)?
                    .label(&l.label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], ShapeStyle::from(&c).stroke_width(1))
                    });
            }
        }
        for l in &self.vlines {
            if let Some(x) = tf(l.at, self.log_x) {
                let c = l.color;
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(x, y0), (x, y1)],
                        4,
                        4,
                        ShapeStyle::from(&c).stroke_width(1),
                    ))
                    .map_err(err)?
                    .label(&l.label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 22, y)], ShapeStyle::from(&c).stroke_width(1))
                    });
            }
        }
        if data.iter().all(Vec::is_empty) {
            chart
                .draw_series(std::iter::once(Text::new(
                    "no data",
                    ((x0 + x1) / 2.0, (y0 + y1) / 2.0),
                    ("sans-serif", 16),
                )))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .position(match self.legend {
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::LowerRight => SeriesLabelPosition::LowerRight,
                Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            })
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

/// Renders charts side by side (one row) into an SVG document.
pub fn svg_row(charts: &[Chart], width: u32, height: u32) -> Result<String, String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let panels = root.split_evenly((1, charts.len().max(1)));
        for (c, p) in charts.iter().zip(&panels) {
            c.draw(p)?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(s)
}

/// Renders one chart into an SVG document.
pub fn svg(chart: &Chart, width: u32, height: u32) -> Result<String, String> {
    svg_row(std::slice::from_ref(chart), width, height)
}
