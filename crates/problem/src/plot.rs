//! A small SVG line-plot writer: figures of one or more panels, each with axes, ticks, labels,
//! a legend and any number of line series. No fonts are measured (text widths are estimated at
//! 6.6 px per character of 12 px text), so it needs nothing beyond std. Reused by every command
//! that writes plots.
//!
//! Readability rules:
//! * Legends never cover data: [`Legend::Outside`] (the default) puts the legend in a column
//!   right of the plot area (each grid column grows by the widest outside legend in that column,
//!   so every plot area keeps its size); a corner position is used only when no line segment of the panel
//!   passes through the legend box, else the legend moves outside.
//! * Autoscaled y ranges leave a margin of [`Y_MARGIN`] of the data range above and below
//!   (x ranges are the data's: time axes start and end with the motion).
//! * More than [`MAX_CURVES`] curves in one panel are split by [`split_panel`]: by side
//!   (labels ending in `_r` / `_l`, the rest), then into equal parts of at most
//!   [`MAX_CURVES`]. Parameter sweeps drawn with [`shade`] (one quantity, ordered colours) are
//!   left whole: their order is the message.
//! * References (tracked data) are drawn dashed in the colour of the curve they belong to, with
//!   "reference" in their legend label.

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

/// Largest number of curves in one panel before [`split_panel`] splits it.
pub const MAX_CURVES: usize = 6;

/// Margin above and below an autoscaled y range, as a fraction of the data range.
pub const Y_MARGIN: f64 = 0.05;

/// Where the legend box sits. Inside positions are used only when the box covers no data
/// (else the legend goes [`Legend::Outside`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Legend {
    /// In a column right of the plot area (default).
    #[default]
    Outside,
    /// Top left corner.
    TopLeft,
    /// Top right corner.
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
        let (pw0, ph) = self.panel_size;
        let rows = self.panels.len().div_ceil(self.columns).max(1);
        let cols = self.columns.min(self.panels.len()).max(1);
        // every grid column gets room for its widest legend that has to go outside
        // Each panel laid out once: its frame at the origin and its legend's placement.
        let laid: Vec<(Frame, Placement)> = self
            .panels
            .iter()
            .map(|p| {
                let f = Frame::new(p, 0.0, 0.0, pw0, ph);
                let at = placement(p, &f);
                (f, at)
            })
            .collect();
        let mut legend_w = vec![0.0f64; cols];
        for (k, (_, at)) in laid.iter().enumerate() {
            if let Placement::Outside(w) = *at {
                let c = k % self.columns;
                legend_w[c] = legend_w[c].max(w + LEGEND_GAP);
            }
        }
        let mut col_x = vec![0.0f64; cols + 1];
        for c in 0..cols {
            col_x[c + 1] = col_x[c] + pw0 + legend_w[c];
        }
        let top = if self.title.is_some() { 30.0 } else { 0.0 };
        let (w, h) = (col_x[cols], ph * rows as f64 + top);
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
        for (k, (p, (f, at))) in self.panels.iter().zip(&laid).enumerate() {
            let (r, c) = (k / self.columns, k % self.columns);
            render_panel(&mut s, p, f.shifted(col_x[c], top + r as f64 * ph), *at);
        }
        s.push_str("</svg>\n");
        s
    }
}

const MARGIN: (f64, f64, f64, f64) = (68.0, 18.0, 30.0, 48.0); // left, right, top, bottom

/// Space between the plot area and an outside legend [px].
const LEGEND_GAP: f64 = 10.0;

/// Axis ranges, ticks and the data-to-pixel map of one panel's plot area.
struct Frame {
    ax: f64,
    ay: f64,
    aw: f64,
    ah: f64,
    x: (f64, f64, Vec<f64>),
    y: (f64, f64, Vec<f64>),
}

impl Frame {
    fn new(p: &Panel, x0: f64, y0: f64, w: f64, h: f64) -> Frame {
        let (ml, mr, mt, mb) = MARGIN;
        let finite = |v: &Vec<f64>| {
            v.iter()
                .copied()
                .filter(|x| x.is_finite())
                .collect::<Vec<_>>()
        };
        let xs: Vec<f64> = p.series.iter().flat_map(|s| finite(&s.x)).collect();
        // y autoscaling looks at the points inside a fixed x range only
        let ys: Vec<f64> = p
            .series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(&s.y)
                    .filter(|(x, y)| {
                        x.is_finite()
                            && y.is_finite()
                            && p.x_range.is_none_or(|(a, b)| **x >= a && **x <= b)
                    })
                    .map(|(_, y)| *y)
                    .collect::<Vec<_>>()
            })
            .collect();
        Frame {
            ax: x0 + ml,
            ay: y0 + mt,
            aw: w - ml - mr,
            ah: h - mt - mb,
            x: axis(p.x_range, &xs, false),
            y: axis(p.y_range, &ys, true),
        }
    }
    /// The same frame for a panel whose corner is at `(x0, y0)`.
    fn shifted(&self, x0: f64, y0: f64) -> Frame {
        Frame {
            ax: self.ax + x0,
            ay: self.ay + y0,
            x: self.x.clone(),
            y: self.y.clone(),
            ..*self
        }
    }
    fn px(&self, x: f64) -> f64 {
        self.ax + (x - self.x.0) / (self.x.1 - self.x.0) * self.aw
    }
    fn py(&self, y: f64) -> f64 {
        self.ay + self.ah - (y - self.y.0) / (self.y.1 - self.y.0) * self.ah
    }
    /// The polylines in pixels (clamped like the drawing), one per unbroken piece.
    fn pieces(&self, ser: &Series) -> Vec<Vec<(f64, f64)>> {
        let (ylo, yhi) = (self.y.0, self.y.1);
        let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
        let mut cur = Vec::new();
        for (&x, &y) in ser.x.iter().zip(&ser.y) {
            if x.is_finite() && y.is_finite() {
                cur.push((
                    self.px(x),
                    self.py(y.clamp(ylo - (yhi - ylo), yhi + (yhi - ylo))),
                ));
            } else if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
        }
        if !cur.is_empty() {
            out.push(cur);
        }
        out
    }
}

/// Where a panel's legend goes: `(x, y)` inside, outside with the box width, or nowhere.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Placement {
    None,
    Inside(f64, f64),
    Outside(f64),
}

fn legend_items(p: &Panel) -> Vec<(usize, &Series)> {
    p.series
        .iter()
        .enumerate()
        .filter(|(_, s)| !s.label.is_empty())
        .collect()
}

fn legend_size(p: &Panel) -> (f64, f64) {
    let items = legend_items(p);
    let longest = items
        .iter()
        .map(|(_, s)| s.label.chars().count())
        .max()
        .unwrap_or(0) as f64;
    (34.0 + 6.6 * longest, 8.0 + 16.0 * items.len() as f64)
}

/// The legend's placement in a panel laid out as `f` at the origin (the origin is irrelevant:
/// it shifts data and box alike).
fn placement(p: &Panel, f: &Frame) -> Placement {
    if legend_items(p).is_empty() || p.legend == Legend::None {
        return Placement::None;
    }
    let (bw, bh) = legend_size(p);
    let (ax, ay, aw, ah) = (f.ax, f.ay, f.aw, f.ah);
    let at = match p.legend {
        Legend::TopLeft => (ax + 8.0, ay + 8.0),
        Legend::TopRight => (ax + aw - bw - 8.0, ay + 8.0),
        Legend::BottomLeft => (ax + 8.0, ay + ah - bh - 8.0),
        Legend::BottomRight => (ax + aw - bw - 8.0, ay + ah - bh - 8.0),
        Legend::At(fx, fy) => (ax + fx * aw, ay + fy * ah),
        Legend::Outside | Legend::None => return Placement::Outside(bw),
    };
    let inside_area = at.0 >= ax && at.1 >= ay && at.0 + bw <= ax + aw && at.1 + bh <= ay + ah;
    let covers = p.series.iter().any(|ser| {
        f.pieces(ser)
            .iter()
            .any(|piece| polyline_hits_box(piece, (at.0, at.1, bw, bh)))
    });
    if inside_area && !covers {
        Placement::Inside(at.0, at.1)
    } else {
        Placement::Outside(bw)
    }
}

/// Whether a polyline (pixels) has a point in, or a segment crossing, the box `(x, y, w, h)`.
pub fn polyline_hits_box(points: &[(f64, f64)], b: (f64, f64, f64, f64)) -> bool {
    let (bx, by, bw, bh) = b;
    let inside = |(x, y): (f64, f64)| x >= bx && x <= bx + bw && y >= by && y <= by + bh;
    if points.iter().any(|&q| inside(q)) {
        return true;
    }
    // Liang-Barsky clipping of each segment against the box
    points.windows(2).any(|w| {
        let (x0, y0) = w[0];
        let (dx, dy) = (w[1].0 - x0, w[1].1 - y0);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (pk, qk) in [
            (-dx, x0 - bx),
            (dx, bx + bw - x0),
            (-dy, y0 - by),
            (dy, by + bh - y0),
        ] {
            if pk == 0.0 {
                if qk < 0.0 {
                    return false;
                }
            } else {
                let r = qk / pk;
                if pk < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        t0 <= t1
    })
}

/// Splits a crowded panel (more than `max` curves): by side first (labels ending in `_r`, `_l`,
/// then the others; titles get "right" / "left"), then each part with more than `max` curves
/// into the fewest nearly equal consecutive parts of at most `max` ("1/2", "2/2"). A panel with
/// at most `max` curves comes back unchanged.
pub fn split_panel(p: Panel, max: usize) -> Vec<Panel> {
    let max = max.max(1);
    if p.series.len() <= max {
        return vec![p];
    }
    let side = |l: &str| {
        if l.ends_with("_r") {
            0
        } else if l.ends_with("_l") {
            1
        } else {
            2
        }
    };
    let mut groups: Vec<(&str, Vec<Series>)> =
        vec![("right", vec![]), ("left", vec![]), ("", vec![])];
    for ser in p.series.iter().cloned() {
        groups[side(&ser.label)].1.push(ser);
    }
    let sided = groups[0].1.len() + groups[1].1.len() > 0;
    let mut out = Vec::new();
    for (name, series) in groups {
        if series.is_empty() {
            continue;
        }
        let parts = series.len().div_ceil(max);
        let per = series.len().div_ceil(parts);
        for (k, chunk) in series.chunks(per).enumerate() {
            let mut title = p.title.clone();
            let mut tags = Vec::new();
            if sided {
                tags.push(if name.is_empty() { "other" } else { name }.to_string());
            }
            if parts > 1 {
                tags.push(format!("{}/{parts}", k + 1));
            }
            if !tags.is_empty() {
                title = format!("{title} ({})", tags.join(", "));
            }
            out.push(Panel {
                title,
                series: chunk.to_vec(),
                ..p.clone()
            });
        }
    }
    out
}

/// Draws panel `p` in frame `f` (placed: the panel is `f`'s plot area plus the margins), with
/// its legend at `at` (relative to the panel's corner).
fn render_panel(s: &mut String, p: &Panel, f: Frame, at: Placement) {
    let (ax, ay, aw, ah) = (f.ax, f.ay, f.aw, f.ah);
    let (ml, mr, mt, mb) = MARGIN;
    let (x0, y0, w, h) = (ax - ml, ay - mt, aw + ml + mr, ah + mt + mb);
    let xticks = f.x.2.clone();
    let yticks = f.y.2.clone();
    let px = |x: f64| f.px(x);
    let py = |y: f64| f.py(y);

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
        for piece in f.pieces(ser) {
            for (k, (x, y)) in piece.iter().enumerate() {
                let _ = write!(d, "{}{x:.2},{y:.2} ", if k == 0 { "M" } else { "L" });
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
    let (bx, by) = match at {
        Placement::None => {
            let _ = writeln!(s, "</g>");
            return;
        }
        Placement::Inside(bx, by) => (bx + x0, by + y0),
        Placement::Outside(_) => (ax + aw + MARGIN.1 + LEGEND_GAP, ay),
    };
    render_legend(s, p, bx, by);
    let _ = writeln!(s, "</g>");
}

fn render_legend(s: &mut String, p: &Panel, bx: f64, by: f64) {
    let items = legend_items(p);
    let (bw, bh) = legend_size(p);
    let _ = writeln!(
        s,
        r##"<rect class="legend" x="{bx:.2}" y="{by:.2}" width="{bw:.2}" height="{bh:.2}" fill="white" fill-opacity="0.85" stroke="#999999"/>"##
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

/// Axis range and ticks: the fixed range if given (ticks inside it), else the data range with a
/// margin of [`Y_MARGIN`] on both sides (y) or kept tight (x).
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
    if fixed.is_none() && pad_to_ticks {
        let m = Y_MARGIN * (hi - lo);
        lo -= m;
        hi += m;
    }
    let step = nice_step(hi - lo, 6.0);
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
        // data range 0.94, margin 5 % of it on both sides
        let (lo, hi, t) = axis(None, &[0.03, 0.97], true);
        assert!((lo - (0.03 - 0.047)).abs() < 1e-12 && (hi - (0.97 + 0.047)).abs() < 1e-12);
        assert_eq!(t, [0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]);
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

    /// Numbers of attribute `name` in an SVG element's text.
    fn attr(el: &str, name: &str) -> f64 {
        let key = format!(" {name}=\"");
        let i = el.find(&key).unwrap() + key.len();
        el[i..].split('"').next().unwrap().parse().unwrap()
    }

    /// `(x, y, w, h)` of every `<rect>` whose text contains `marker`.
    fn rects(svg: &str, marker: &str) -> Vec<(f64, f64, f64, f64)> {
        svg.lines()
            .filter(|l| l.starts_with("<rect ") && l.contains(marker))
            .map(|l| {
                (
                    attr(l, "x"),
                    attr(l, "y"),
                    attr(l, "width"),
                    attr(l, "height"),
                )
            })
            .collect()
    }

    /// The vertices of every drawn polyline (`<path d="M x,y L x,y ...">`).
    fn paths(svg: &str) -> Vec<Vec<(f64, f64)>> {
        svg.lines()
            .filter(|l| l.starts_with("<path d=\""))
            .map(|l| {
                let d = l[9..].split('"').next().unwrap();
                d.split_whitespace()
                    .map(|tok| {
                        let (x, y) = tok[1..].split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect()
            })
            .collect()
    }

    /// Points every 0.25 px along a polyline (an independent check of the box test).
    fn dense(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
        let mut out = points.to_vec();
        for w in points.windows(2) {
            let len = ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt();
            let n = (len / 0.25).ceil() as usize;
            for k in 1..n {
                let t = k as f64 / n as f64;
                out.push((
                    w[0].0 + t * (w[1].0 - w[0].0),
                    w[0].1 + t * (w[1].1 - w[0].1),
                ));
            }
        }
        out
    }

    fn inside(p: (f64, f64), b: (f64, f64, f64, f64)) -> bool {
        p.0 >= b.0 && p.0 <= b.0 + b.2 && p.1 >= b.1 && p.1 <= b.1 + b.3
    }

    fn wave(label: &str, k: usize) -> Series {
        let x: Vec<f64> = (0..=50).map(|i| i as f64 / 50.0).collect();
        let y = x.iter().map(|t| (6.0 * t + k as f64).sin()).collect();
        Series::new(label, x, y)
    }

    /// 12 curves (6 right, 6 left) become 2 panels, one per side; 14 unsided curves 3 panels of
    /// 5, 5, 4; 6 curves stay one panel. The SVG has one plot frame per panel.
    #[test]
    fn crowded_panels_split_by_side_then_into_parts() {
        let mut p = Panel::new("forces", "t [s]", "F [N]");
        for k in 0..6 {
            p = p
                .with(wave(&format!("m{k}_r"), k))
                .with(wave(&format!("m{k}_l"), k));
        }
        let parts = split_panel(p, MAX_CURVES);
        assert_eq!(parts.len(), 2);
        assert_eq!(parts[0].title, "forces (right)");
        assert!(parts[0].series.iter().all(|s| s.label.ends_with("_r")));
        assert!(parts[1].series.iter().all(|s| s.label.ends_with("_l")));
        let svg = Figure::new(parts).columns(2).to_svg();
        assert_eq!(rects(&svg, r#"fill="none" stroke="black""#).len(), 2);
        assert_eq!(paths(&svg).len(), 12);

        let mut p = Panel::new("forces", "t [s]", "F [N]");
        for k in 0..14 {
            p = p.with(wave(&format!("m{k}"), k));
        }
        let sizes: Vec<usize> = split_panel(p.clone(), MAX_CURVES)
            .iter()
            .map(|q| q.series.len())
            .collect();
        assert_eq!(sizes, [5, 5, 4]);
        p.series.truncate(6);
        assert_eq!(split_panel(p, MAX_CURVES).len(), 1);
    }

    /// Legends cover no data: with the default the legend box lies right of the plot frame;
    /// a requested corner is kept when the data stay clear of it and given up (legend
    /// outside) when a curve runs through it. Checked on points every 0.25 px of every drawn
    /// polyline.
    #[test]
    fn legends_never_cover_data() {
        let crowded = Panel::new("waves", "t [s]", "y [-]")
            .with(wave("one", 0))
            .with(wave("two", 1))
            .with(wave("three", 2));
        let low = Panel::new("low", "t [s]", "y [-]")
            .with(Series::new("flat", vec![0.0, 1.0], vec![0.0, 0.1]))
            .with(Series::new(
                "peak",
                vec![0.0, 0.5, 1.0],
                vec![0.0, 0.2, 1.0],
            ))
            .legend(Legend::TopLeft);
        // an X through the whole frame crosses every corner
        let cross = Panel::new("cross", "t [s]", "y [-]")
            .with(Series::new("up", vec![0.0, 1.0], vec![0.0, 1.0]))
            .with(Series::new("down", vec![0.0, 1.0], vec![1.0, 0.0]))
            .legend(Legend::TopLeft);
        for (panel, expect_outside) in [
            (crowded.clone(), Some(true)),
            (crowded.clone().legend(Legend::TopRight), None),
            (crowded.legend(Legend::BottomLeft), None),
            (cross.clone(), Some(true)),
            (cross.legend(Legend::BottomRight), Some(true)),
            (low, Some(false)),
        ] {
            let svg = Figure::new(vec![panel.clone()]).to_svg();
            let frame = rects(&svg, r#"fill="none" stroke="black""#)[0];
            let legend = rects(&svg, r#"class="legend""#);
            assert_eq!(legend.len(), 1, "{}", panel.title);
            let b = legend[0];
            let outside = b.0 >= frame.0 + frame.2;
            if let Some(e) = expect_outside {
                assert_eq!(outside, e, "{}: {b:?} vs frame {frame:?}", panel.title);
            }
            for path in paths(&svg) {
                for q in dense(&path) {
                    assert!(
                        !inside(q, b),
                        "{}: data point {q:?} in legend {b:?}",
                        panel.title
                    );
                }
            }
        }
    }

    /// Autoscaling leaves 5 % of the data range above and below: data on [0, 1] maps to pixels
    /// 0.05 / 1.1 of the frame height inside its top and bottom edges.
    #[test]
    fn autoscaled_y_range_has_a_margin() {
        let p = Panel::new("m", "t [s]", "y [-]")
            .with(Series::new("", vec![0.0, 0.5, 1.0], vec![0.0, 1.0, 0.3]))
            .legend(Legend::None);
        let svg = Figure::new(vec![p]).to_svg();
        let (_, fy, _, fh) = rects(&svg, r#"fill="none" stroke="black""#)[0];
        let ys: Vec<f64> = paths(&svg)[0].iter().map(|q| q.1).collect();
        let top = ys.iter().copied().fold(f64::INFINITY, f64::min);
        let bottom = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let m = fh * 0.05 / 1.1;
        assert!((top - fy - m).abs() < 0.02, "top gap {} vs {m}", top - fy);
        assert!(
            (fy + fh - bottom - m).abs() < 0.02,
            "bottom gap {}",
            fy + fh - bottom
        );
    }

    #[test]
    fn shades_go_light_to_dark() {
        assert_eq!(shade(0, 5), "#9ecae1");
        assert_eq!(shade(4, 5), "#08306b");
    }
}
