//! A small SVG line-plot writer: figures of one or more panels, each with axes, ticks, labels,
//! a legend and any number of line series. No fonts are measured (text is left to the viewer), so
//! it needs nothing beyond std. Reused by every command that writes plots.

use std::fmt::Write as _;

/// Categorical palette (colour-blind friendly "tab10"-like).
pub const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// Colour `i` of `n` on a light-to-dark blue ramp, for series ordered by a parameter
/// ("progressively darker shades are progressively greater values", as in the chapter's figures).
pub fn shade(i: usize, n: usize) -> String {
    let t = if n <= 1 {
        1.0
    } else {
        i as f64 / (n - 1) as f64
    };
    let lerp = |a: f64, b: f64| (a + (b - a) * t).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        lerp(158.0, 8.0),
        lerp(202.0, 48.0),
        lerp(225.0, 107.0)
    )
}

/// Line style of a series.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Dash {
    /// Solid line.
    #[default]
    Solid,
    /// Dashed line.
    Dashed,
    /// Dotted line.
    Dotted,
}

/// One polyline. Non-finite points break the line.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates (same length as `x`).
    pub y: Vec<f64>,
    /// CSS colour; `None` takes the palette colour of the series' index.
    pub color: Option<String>,
    /// Line style.
    pub dash: Dash,
    /// Stroke width [px].
    pub width: f64,
}

impl Series {
    /// A solid series with the default colour.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            color: None,
            dash: Dash::Solid,
            width: 1.8,
        }
    }

    /// Set the colour.
    pub fn color(mut self, c: impl Into<String>) -> Self {
        self.color = Some(c.into());
        self
    }

    /// Set the line style.
    pub fn dash(mut self, d: Dash) -> Self {
        self.dash = d;
        self
    }
}

/// Where the legend box sits inside the plot area.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Legend {
    /// Top left corner.
    TopLeft,
    /// Top right corner.
    #[default]
    TopRight,
    /// Bottom left corner.
    BottomLeft,
    /// Bottom right corner.
    BottomRight,
    /// Top-left corner of the box at these fractions of the plot area's width and height
    /// (0, 0 = top left).
    At(f64, f64),
    /// No legend.
    None,
}

/// One set of axes.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Panel {
    /// Title above the plot area.
    pub title: String,
    /// x-axis label (with units).
    pub x_label: String,
    /// y-axis label (with units).
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Fixed x range; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Legend position.
    pub legend: Legend,
}

impl Panel {
    /// An empty panel with title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Panel::default()
        }
    }

    /// Add a series.
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Fix the y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Fix the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Set the legend position.
    pub fn legend(mut self, l: Legend) -> Self {
        self.legend = l;
        self
    }
}

/// A figure: panels laid out in a grid, row by row.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Optional title across the top.
    pub title: Option<String>,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel [px].
    pub panel_size: (f64, f64),
}

impl Figure {
    /// A one-row figure of these panels.
    pub fn new(panels: Vec<Panel>) -> Self {
        let columns = panels.len().max(1);
        Figure {
            title: None,
            panels,
            columns,
            panel_size: (460.0, 340.0),
        }
    }

    /// Set the title.
    pub fn title(mut self, t: impl Into<String>) -> Self {
        self.title = Some(t.into());
        self
    }

    /// Set the number of panels per row.
    pub fn columns(mut self, c: usize) -> Self {
        self.columns = c.max(1);
        self
    }

    /// Render as an SVG document.
    pub fn to_svg(&self) -> String {
        let (pw, ph) = self.panel_size;
        let rows = self.panels.len().div_ceil(self.columns).max(1);
        let cols = self.columns.min(self.panels.len()).max(1);
        let top = if self.title.is_some() { 30.0 } else { 0.0 };
        let (w, h) = (pw * cols as f64, ph * rows as f64 + top);
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="Helvetica, Arial, sans-serif" font-size="12">"#
        );
        let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        if let Some(t) = &self.title {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="20" text-anchor="middle" font-size="15" font-weight="bold">{}</text>"#,
                w / 2.0,
                esc(t)
            );
        }
        for (k, p) in self.panels.iter().enumerate() {
            let (r, c) = (k / self.columns, k % self.columns);
            render_panel(&mut s, p, c as f64 * pw, top + r as f64 * ph, pw, ph);
        }
        s.push_str("</svg>\n");
        s
    }
}

const MARGIN: (f64, f64, f64, f64) = (68.0, 18.0, 30.0, 48.0); // left, right, top, bottom

fn render_panel(s: &mut String, p: &Panel, x0: f64, y0: f64, w: f64, h: f64) {
    let (ml, mr, mt, mb) = MARGIN;
    let (ax, ay, aw, ah) = (x0 + ml, y0 + mt, w - ml - mr, h - mt - mb);
    let finite = |v: &Vec<f64>| {
        v.iter()
            .copied()
            .filter(|x| x.is_finite())
            .collect::<Vec<_>>()
    };
    let xs: Vec<f64> = p.series.iter().flat_map(|s| finite(&s.x)).collect();
    let ys: Vec<f64> = p.series.iter().flat_map(|s| finite(&s.y)).collect();
    let (xlo, xhi, xticks) = axis(p.x_range, &xs, false);
    let (ylo, yhi, yticks) = axis(p.y_range, &ys, true);
    let px = |x: f64| ax + (x - xlo) / (xhi - xlo) * aw;
    let py = |y: f64| ay + ah - (y - ylo) / (yhi - ylo) * ah;

    let _ = writeln!(s, r#"<g>"#);
    // no font metrics: estimate bold 13 px text at 0.62 em per character and shrink long titles
    let title_size = (13.0f64)
        .min((w - 8.0) / (0.62 * p.title.chars().count().max(1) as f64))
        .max(7.0);
    let _ = writeln!(
        s,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="middle" font-size="{title_size:.1}" font-weight="bold">{}</text>"#,
        x0 + w / 2.0,
        y0 + 19.0,
        esc(&p.title)
    );
    // grid and ticks
    for &t in &xticks {
        let x = px(t);
        let _ = writeln!(
            s,
            r##"<line x1="{x:.2}" y1="{ay:.2}" x2="{x:.2}" y2="{:.2}" stroke="#e6e6e6"/>"##,
            ay + ah
        );
        let _ = writeln!(
            s,
            r#"<line x1="{x:.2}" y1="{:.2}" x2="{x:.2}" y2="{:.2}" stroke="black"/>"#,
            ay + ah,
            ay + ah + 5.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{x:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
            ay + ah + 18.0,
            fmt_tick(t, &xticks)
        );
    }
    for &t in &yticks {
        let y = py(t);
        let _ = writeln!(
            s,
            r##"<line x1="{ax:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="#e6e6e6"/>"##,
            ax + aw
        );
        let _ = writeln!(
            s,
            r#"<line x1="{:.2}" y1="{y:.2}" x2="{ax:.2}" y2="{y:.2}" stroke="black"/>"#,
            ax - 5.0
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="end">{}</text>"#,
            ax - 8.0,
            y + 4.0,
            fmt_tick(t, &yticks)
        );
    }
    let _ = writeln!(
        s,
        r#"<rect x="{ax:.2}" y="{ay:.2}" width="{aw:.2}" height="{ah:.2}" fill="none" stroke="black"/>"#
    );
    // axis labels
    let _ = writeln!(
        s,
        r#"<text x="{:.2}" y="{:.2}" text-anchor="middle">{}</text>"#,
        ax + aw / 2.0,
        y0 + h - 10.0,
        esc(&p.x_label)
    );
    let (lx, ly) = (x0 + 16.0, ay + ah / 2.0);
    let _ = writeln!(
        s,
        r#"<text x="{lx:.2}" y="{ly:.2}" text-anchor="middle" transform="rotate(-90 {lx:.2} {ly:.2})">{}</text>"#,
        esc(&p.y_label)
    );
    // series, clipped to the plot area
    let clip = format!("clip{}", (x0 * 7.0 + y0 * 13.0) as i64);
    let _ = writeln!(
        s,
        r#"<clipPath id="{clip}"><rect x="{ax:.2}" y="{ay:.2}" width="{aw:.2}" height="{ah:.2}"/></clipPath>"#
    );
    let _ = writeln!(
        s,
        r#"<g clip-path="url(#{clip})" fill="none" stroke-linejoin="round">"#
    );
    for (i, ser) in p.series.iter().enumerate() {
        let color = ser
            .color
            .clone()
            .unwrap_or_else(|| PALETTE[i % PALETTE.len()].to_string());
        let dash = dash_attr(ser.dash);
        let mut d = String::new();
        let mut pen_down = false;
        for (&x, &y) in ser.x.iter().zip(&ser.y) {
            if x.is_finite() && y.is_finite() {
                let _ = write!(
                    d,
                    "{}{:.2},{:.2} ",
                    if pen_down { "L" } else { "M" },
                    px(x),
                    py(y.clamp(ylo - (yhi - ylo), yhi + (yhi - ylo)))
                );
                pen_down = true;
            } else {
                pen_down = false;
            }
        }
        if !d.is_empty() {
            let _ = writeln!(
                s,
                r#"<path d="{}" stroke="{color}" stroke-width="{}"{dash}/>"#,
                d.trim_end(),
                ser.width
            );
        }
    }
    let _ = writeln!(s, "</g>");
    render_legend(s, p, ax, ay, aw, ah);
    let _ = writeln!(s, "</g>");
}

fn render_legend(s: &mut String, p: &Panel, ax: f64, ay: f64, aw: f64, ah: f64) {
    let items: Vec<(usize, &Series)> = p
        .series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.label.is_empty())
        .collect();
    if items.is_empty() || p.legend == Legend::None {
        return;
    }
    let longest = items
        .iter()
        .map(|(_, s)| s.label.chars().count())
        .max()
        .unwrap_or(0) as f64;
    let (bw, bh) = (34.0 + 6.6 * longest, 8.0 + 16.0 * items.len() as f64);
    let (bx, by) = match p.legend {
        Legend::TopLeft => (ax + 8.0, ay + 8.0),
        Legend::TopRight | Legend::None => (ax + aw - bw - 8.0, ay + 8.0),
        Legend::BottomLeft => (ax + 8.0, ay + ah - bh - 8.0),
        Legend::BottomRight => (ax + aw - bw - 8.0, ay + ah - bh - 8.0),
        Legend::At(fx, fy) => (ax + fx * aw, ay + fy * ah),
    };
    let _ = writeln!(
        s,
        r##"<rect x="{bx:.2}" y="{by:.2}" width="{bw:.2}" height="{bh:.2}" fill="white" fill-opacity="0.85" stroke="#999999"/>"##
    );
    for (k, (i, ser)) in items.iter().enumerate() {
        let y = by + 14.0 + 16.0 * k as f64;
        let color = ser
            .color
            .clone()
            .unwrap_or_else(|| PALETTE[i % PALETTE.len()].to_string());
        let _ = writeln!(
            s,
            r#"<line x1="{:.2}" y1="{:.2}" x2="{:.2}" y2="{:.2}" stroke="{color}" stroke-width="{}"{}/>"#,
            bx + 6.0,
            y - 4.0,
            bx + 28.0,
            y - 4.0,
            ser.width,
            dash_attr(ser.dash)
        );
        let _ = writeln!(
            s,
            r#"<text x="{:.2}" y="{y:.2}">{}</text>"#,
            bx + 32.0,
            esc(&ser.label)
        );
    }
}

fn dash_attr(d: Dash) -> &'static str {
    match d {
        Dash::Solid => "",
        Dash::Dashed => r#" stroke-dasharray="7 4""#,
        Dash::Dotted => r#" stroke-dasharray="2 3""#,
    }
}

/// Axis range and ticks: the fixed range if given (ticks inside it), else the data range extended
/// to whole tick steps (y) or kept tight (x).
fn axis(fixed: Option<(f64, f64)>, data: &[f64], pad_to_ticks: bool) -> (f64, f64, Vec<f64>) {
    let (mut lo, mut hi) = match fixed {
        Some(r) => r,
        None if data.is_empty() => (0.0, 1.0),
        None => data
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            }),
    };
    if hi - lo <= 1e-12 * (1.0 + lo.abs().max(hi.abs())) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        lo -= d;
        hi += d;
    }
    let step = nice_step(hi - lo, 6.0);
    if fixed.is_none() && pad_to_ticks {
        lo = (lo / step).floor() * step;
        hi = (hi / step).ceil() * step;
    }
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let ticks = (first..=last)
        .map(|k| k as f64 * step)
        .map(|t| if t.abs() < 1e-12 * step { 0.0 } else { t })
        .collect();
    (lo, hi, ticks)
}

/// A 1-2-5 step giving about `target` intervals over `range`.
pub fn nice_step(range: f64, target: f64) -> f64 {
    let raw = range / target;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 1.5 {
        1.0
    } else if norm < 3.0 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

fn fmt_tick(t: f64, ticks: &[f64]) -> String {
    let step = if ticks.len() > 1 {
        (ticks[1] - ticks[0]).abs()
    } else {
        t.abs().max(1.0)
    };
    let mut decimals = 0;
    while decimals < 6 {
        let scaled = step * 10f64.powi(decimals);
        if (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0) {
            break;
        }
        decimals += 1;
    }
    format!("{:.*}", decimals as usize, t)
}

fn esc(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_1_2_5() {
        assert_eq!(nice_step(1.0, 5.0), 0.2);
        assert_eq!(nice_step(10.0, 4.0), 2.0);
        assert_eq!(nice_step(0.06, 6.0), 0.01);
        assert_eq!(nice_step(700.0, 6.0), 100.0);
    }

    #[test]
    fn ticks_cover_the_padded_range() {
        let (lo, hi, t) = axis(None, &[0.03, 0.97], true);
        assert_eq!((lo, hi), (0.0, 1.0));
        assert_eq!(t.len(), 6);
        assert_eq!(fmt_tick(t[1], &t), "0.2");
        let (lo, hi, t) = axis(Some((-12.0, 6.0)), &[], false);
        assert_eq!((lo, hi), (-12.0, 6.0));
        assert!(t.contains(&0.0) && t.iter().all(|&x| (-12.0..=6.0).contains(&x)));
    }

    #[test]
    fn svg_has_panels_series_legend_and_escaped_text() {
        let p = Panel::new("a <b>", "x [s]", "y [-]")
            .with(Series::new(
                "one & two",
                vec![0.0, 1.0, f64::NAN, 2.0, 3.0],
                vec![0.0, 1.0, 5.0, 2.0, 1.0],
            ))
            .with(Series::new("", vec![0.0, 1.0], vec![1.0, 0.0]).dash(Dash::Dashed));
        let svg = Figure::new(vec![p.clone(), p]).title("T").to_svg();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches("<path").count(), 4);
        // NaN breaks the first line into two sub-paths
        assert_eq!(svg.matches(r#"d="M"#).count(), 4);
        assert_eq!(svg.matches(" M").count(), 2);
        assert!(
            svg.contains("one &amp; two") && svg.contains("a &lt;b&gt;") && svg.contains("x [s]")
        );
        assert!(svg.contains("stroke-dasharray"));
    }

    #[test]
    fn shades_go_light_to_dark() {
        assert_eq!(shade(0, 5), "#9ecae1");
        assert_eq!(shade(4, 5), "#08306b");
    }
}
