//! Writers of a [`Scene`]: `animation.html` (one self-contained page: inline SVG and inline
//! JavaScript, no network) and `strobe.svg` (key frames overlaid, later frames darker).
//!
//! # Layout (fixed, so that tests and scripts can find things by pixel)
//! The drawing is an SVG of [`WIDTH`] x [`HEIGHT`] px at the page's top-left corner (the page has
//! no margin); the controls (play/pause, a time slider, the time) are below it. World point
//! `(x, y)` \[m\] is drawn at pixel `(x0 + s x, y0 - s y)`, with `s` the largest scale that fits
//! [`Scene::bounds`] into the drawing less [`MARGIN`] px on every side, centred; the SVG
//! element carries it as `data-world-to-pixel="s x0 y0"`. The ground is a horizontal line
//! across the whole width at the pixel row of `y = Scene::ground`.
//!
//! # Page behaviour
//! It plays the motion in real time, looping. A URL fragment `#t=SECONDS` (or `#frame=K`,
//! the mesh node) shows that time and pauses, so a screenshot is deterministic; the SVG element
//! then carries `data-time` and `data-frame` (nearest node) of what it shows. Between nodes the
//! geometry is interpolated linearly.
//!
//! Colours: segments `#1d4ed8` (6 px), centres of mass `#111827` dots under them, muscles from
//! `#cbd5e1` (activation 0) to `#dc2626` (activation 1), contact spheres `#374151` outlines,
//! ground reaction forces `#16a34a` arrows ([`ARROW_PER_WEIGHT`] metres per body weight), the
//! ground `#6b7280`.

use std::fmt::Write as _;
use std::path::Path;

use crate::animate::Scene;
use crate::error::Result;
use crate::output::write_atomic;

/// Width of the drawing \[px\].
pub const WIDTH: f64 = 960.0;
/// Height of the drawing \[px\].
pub const HEIGHT: f64 = 540.0;
/// Free border around the scene's bounds \[px\].
pub const MARGIN: f64 = 40.0;
/// Length of a ground-reaction-force arrow per body weight of force \[m\].
pub const ARROW_PER_WEIGHT: f64 = 0.4;
/// Number of key frames in the strobe figure (fewer when the solution has fewer nodes).
pub const STROBE_FRAMES: usize = 8;

const SEGMENT: &str = "#1d4ed8";
const COM: &str = "#111827";
const CONTACT: &str = "#374151";
const FORCE: &str = "#16a34a";
const GROUND: &str = "#6b7280";

/// The world-to-pixel map `(s, x0, y0)`: pixel = `(x0 + s x, y0 - s y)`.
pub fn transform(scene: &Scene) -> (f64, f64, f64) {
    let [x_min, y_min, x_max, y_max] = scene.bounds();
    let dx = (x_max - x_min).max(1e-3);
    let dy = (y_max - y_min).max(1e-3);
    let s = ((WIDTH - 2.0 * MARGIN) / dx).min((HEIGHT - 2.0 * MARGIN) / dy);
    let x0 = WIDTH / 2.0 - s * (x_min + x_max) / 2.0;
    let y0 = HEIGHT / 2.0 + s * (y_min + y_max) / 2.0;
    (s, x0, y0)
}

/// Colour of a muscle at activation `a` (clamped to [0, 1]; NaN: grey).
pub fn activation_colour(a: f64) -> String {
    if !a.is_finite() {
        return "#9ca3af".into();
    }
    let a = a.clamp(0.0, 1.0);
    let mix = |lo: f64, hi: f64| (lo + (hi - lo) * a).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(203.0, 220.0),
        mix(213.0, 38.0),
        mix(225.0, 38.0)
    )
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Two decimals, without `-0.00`.
fn px(v: f64) -> String {
    let r = (v * 100.0).round() / 100.0;
    if r == 0.0 { "0".into() } else { format!("{r}") }
}

/// One drawn element whose geometry changes per frame.
enum Kind {
    /// `x1 y1 x2 y2`.
    Line,
    /// `cx cy`.
    Circle,
    /// `n` points.
    Poly(usize),
    /// A force arrow: `x1 y1 x2 y2`, hidden when shorter than 3 px.
    Arrow,
}

/// Per frame, the flat pixel coordinates of every element, in element order; and the elements.
fn frame_coordinates(scene: &Scene) -> (Vec<Kind>, Vec<Vec<f64>>) {
    let (s, x0, y0) = transform(scene);
    let p = |q: [f64; 2]| [x0 + s * q[0], y0 - s * q[1]];
    let mut kinds = Vec::new();
    let mut all = Vec::new();
    for (k, f) in scene.frames.iter().enumerate() {
        let mut v = Vec::new();
        let mut push = |kind: Kind, xs: &[f64]| {
            v.extend_from_slice(xs);
            if k == 0 {
                kinds.push(kind);
            }
        };
        for (pts, _) in &f.muscles {
            let xs: Vec<f64> = pts.iter().flat_map(|&q| p(q)).collect();
            push(Kind::Poly(pts.len()), &xs);
        }
        for &c in &f.coms {
            push(Kind::Circle, &p(c));
        }
        for l in f.segments.iter().flatten() {
            let (a, b) = (p(l[0]), p(l[1]));
            push(Kind::Line, &[a[0], a[1], b[0], b[1]]);
        }
        for c in &f.contacts {
            push(Kind::Circle, &p(c.centre));
        }
        for c in &f.contacts {
            let tip = [
                c.point[0] + c.force[0] / scene.weight * ARROW_PER_WEIGHT,
                c.point[1] + c.force[1] / scene.weight * ARROW_PER_WEIGHT,
            ];
            let (a, b) = (p(c.point), p(tip));
            push(Kind::Arrow, &[a[0], a[1], b[0], b[1]]);
        }
        all.push(v);
    }
    (kinds, all)
}

/// The static SVG elements at frame 0 (ids `e0`, `e1`, ... in element order).
fn elements(scene: &Scene, kinds: &[Kind], first: &[f64]) -> String {
    let (s, _, _) = transform(scene);
    let mut out = String::new();
    let mut off = 0;
    let nb = scene.bodies.len();
    let mut circles = 0usize;
    for (i, kind) in kinds.iter().enumerate() {
        let c = &first[off..];
        match kind {
            Kind::Poly(n) => {
                let pts: Vec<String> = (0..*n)
                    .map(|j| format!("{},{}", px(c[2 * j]), px(c[2 * j + 1])))
                    .collect();
                let a = scene.frames[0].muscles[i].1;
                let _ = writeln!(
                    out,
                    r#"<polyline id="e{i}" class="muscle" points="{}" fill="none" stroke="{}" stroke-width="3" stroke-linecap="round" stroke-linejoin="round"><title>{}</title></polyline>"#,
                    pts.join(" "),
                    activation_colour(a),
                    esc(&scene.muscles[i])
                );
                off += 2 * n;
            }
            Kind::Circle => {
                // Centres of mass first (one per body), then the contact spheres.
                if circles < nb {
                    let _ = writeln!(
                        out,
                        r#"<circle id="e{i}" class="com" cx="{}" cy="{}" r="5" fill="{COM}"><title>{} centre of mass</title></circle>"#,
                        px(c[0]),
                        px(c[1]),
                        esc(&scene.bodies[circles])
                    );
                } else {
                    let (name, r) = &scene.contacts[circles - nb];
                    let _ = writeln!(
                        out,
                        r#"<circle id="e{i}" class="contact" cx="{}" cy="{}" r="{}" fill="none" stroke="{CONTACT}" stroke-width="1.5"><title>{}</title></circle>"#,
                        px(c[0]),
                        px(c[1]),
                        px((s * r).max(1.0)),
                        esc(name)
                    );
                }
                circles += 1;
                off += 2;
            }
            Kind::Line => {
                let _ = writeln!(
                    out,
                    r#"<line id="e{i}" class="segment" x1="{}" y1="{}" x2="{}" y2="{}" stroke="{SEGMENT}" stroke-width="6" stroke-linecap="round"/>"#,
                    px(c[0]),
                    px(c[1]),
                    px(c[2]),
                    px(c[3])
                );
                off += 4;
            }
            Kind::Arrow => {
                let len = (c[2] - c[0]).hypot(c[3] - c[1]);
                let _ = writeln!(
                    out,
                    r#"<line id="e{i}" class="grf" x1="{}" y1="{}" x2="{}" y2="{}" stroke="{FORCE}" stroke-width="3" marker-end="url(#head)" visibility="{}"/>"#,
                    px(c[0]),
                    px(c[1]),
                    px(c[2]),
                    px(c[3]),
                    if len < 3.0 { "hidden" } else { "visible" }
                );
                off += 4;
            }
        }
    }
    out
}

fn json_array(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|&x| px(x)).collect();
    format!("[{}]", items.join(","))
}

/// `animation.html`: the self-contained animated page (see the module documentation).
pub fn html(scene: &Scene) -> String {
    let (s, x0, y0) = transform(scene);
    let (kinds, coords) = frame_coordinates(scene);
    let ground_y = y0 - s * scene.ground;
    let times: Vec<f64> = scene.frames.iter().map(|f| f.time).collect();
    let acts: Vec<String> = scene
        .frames
        .iter()
        .map(|f| {
            let a: Vec<String> = f
                .muscles
                .iter()
                .map(|(_, a)| {
                    if a.is_finite() {
                        format!("{:.4}", a)
                    } else {
                        "null".into()
                    }
                })
                .collect();
            format!("[{}]", a.join(","))
        })
        .collect();
    let layout: Vec<String> = kinds
        .iter()
        .map(|k| match k {
            Kind::Line => "[\"l\",4]".to_string(),
            Kind::Circle => "[\"c\",2]".to_string(),
            Kind::Poly(n) => format!("[\"p\",{}]", 2 * n),
            Kind::Arrow => "[\"a\",4]".to_string(),
        })
        .collect();
    let frames: Vec<String> = coords.iter().map(|c| json_array(c)).collect();
    let t_end = times.last().copied().unwrap_or(0.0);
    let t_start = times.first().copied().unwrap_or(0.0);
    let undrawn = if scene.undrawn_muscles.is_empty() {
        String::new()
    } else {
        format!(
            "<p class=\"note\">Not drawn (paths without geometry: moment arms, polynomials without display points): {}</p>",
            esc(&scene.undrawn_muscles.join(", "))
        )
    };
    let first = coords.first().map(Vec::as_slice).unwrap_or(&[]);
    let body = elements(scene, &kinds, first);
    let mut out = String::new();
    let _ = write!(
        out,
        r##"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title} - hilltop animate</title>
<style>
html, body {{ margin: 0; padding: 0; background: #ffffff; font: 14px sans-serif; color: #111827; }}
svg {{ display: block; }}
#controls {{ padding: 6px 10px; display: flex; gap: 10px; align-items: center; width: {w_ctl}px; }}
#slider {{ flex: 1; }}
.note {{ margin: 4px 10px; color: #4b5563; font-size: 12px; }}
</style>
</head>
<body>
<svg id="scene" xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" data-world-to-pixel="{s} {x0} {y0}" data-ground-row="{gy}" data-time="{t_start}" data-frame="0">
<defs><marker id="head" viewBox="0 0 10 10" refX="8" refY="5" markerWidth="4" markerHeight="4" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="{FORCE}"/></marker></defs>
<rect x="0" y="0" width="{W}" height="{H}" fill="#ffffff"/>
<line id="ground" x1="0" y1="{gy}" x2="{W}" y2="{gy}" stroke="{GROUND}" stroke-width="2"/>
{body}<text id="clock" x="12" y="22" font-size="16" fill="#111827">{title}: t = {t_start:.3} s</text>
</svg>
<div id="controls">
<button id="play" type="button">pause</button>
<input id="slider" type="range" min="{t_start}" max="{t_end}" step="any" value="{t_start}" aria-label="time">
<span id="readout">{t_start:.3} s</span>
</div>
<p class="note">Muscles coloured by activation (light grey 0, red 1); green arrows: ground reaction force per contact sphere ({apw} m per body weight). Fragment #t=SECONDS or #frame=K shows one time, paused.</p>
{undrawn}<script>
"use strict";
const T = {times};
const F = [{frames}];
const A = [{acts}];
const L = [{layout}];
const NAME = {name_js};
const svg = document.getElementById("scene");
const els = L.map((_, i) => document.getElementById("e" + i));
function colour(a) {{
  if (a === null) return "#9ca3af";
  a = Math.min(1, Math.max(0, a));
  const m = (lo, hi) => Math.round(lo + (hi - lo) * a).toString(16).padStart(2, "0");
  return "#" + m(203, 220) + m(213, 38) + m(225, 38);
}}
function show(t) {{
  const n = T.length;
  t = Math.min(T[n - 1], Math.max(T[0], t));
  let k = 0;
  while (k + 1 < n - 1 && T[k + 1] <= t) k++;
  const k1 = Math.min(k + 1, n - 1);
  const w = k1 > k ? (t - T[k]) / (T[k1] - T[k]) : 0;
  const f0 = F[k], f1 = F[k1];
  const v = (j) => f0[j] + (f1[j] - f0[j]) * w;
  let off = 0, m = 0;
  L.forEach(([kind, len], i) => {{
    const e = els[i];
    if (kind === "l" || kind === "a") {{
      e.setAttribute("x1", v(off)); e.setAttribute("y1", v(off + 1));
      e.setAttribute("x2", v(off + 2)); e.setAttribute("y2", v(off + 3));
      if (kind === "a") {{
        const d = Math.hypot(v(off + 2) - v(off), v(off + 3) - v(off + 1));
        e.setAttribute("visibility", d < 3 ? "hidden" : "visible");
      }}
    }} else if (kind === "c") {{
      e.setAttribute("cx", v(off)); e.setAttribute("cy", v(off + 1));
    }} else {{
      const pts = [];
      for (let j = 0; j < len; j += 2) pts.push(v(off + j) + "," + v(off + j + 1));
      e.setAttribute("points", pts.join(" "));
      const a0 = A[k][m], a1 = A[k1][m];
      e.setAttribute("stroke", colour(a0 === null || a1 === null ? null : a0 + (a1 - a0) * w));
      m++;
    }}
    off += len;
  }});
  const nearest = (t - T[k] <= T[k1] - t) ? k : k1;
  svg.setAttribute("data-time", String(t));
  svg.setAttribute("data-frame", String(nearest));
  document.getElementById("clock").textContent = NAME + ": t = " + t.toFixed(3) + " s";
  document.getElementById("readout").textContent = t.toFixed(3) + " s";
  document.getElementById("slider").value = String(t);
}}
let playing = true, t0 = null, tShown = T[0];
const button = document.getElementById("play");
function setPlaying(p) {{ playing = p; t0 = null; button.textContent = p ? "pause" : "play"; }}
function tick(now) {{
  if (playing) {{
    const span = T[T.length - 1] - T[0];
    if (t0 === null) t0 = now - (tShown - T[0]) * 1000;
    tShown = span > 0 ? T[0] + (((now - t0) / 1000) % span) : T[0];
    show(tShown);
  }}
  requestAnimationFrame(tick);
}}
button.addEventListener("click", () => setPlaying(!playing));
document.getElementById("slider").addEventListener("input", (ev) => {{
  setPlaying(false); tShown = Number(ev.target.value); show(tShown);
}});
function fromFragment() {{
  const h = location.hash.slice(1);
  const mt = /^t=([-+0-9.eE]+)$/.exec(h), mf = /^frame=([0-9]+)$/.exec(h);
  if (mt) {{ setPlaying(false); tShown = Number(mt[1]); show(tShown); return true; }}
  if (mf) {{ setPlaying(false); tShown = T[Math.min(Number(mf[1]), T.length - 1)]; show(tShown); return true; }}
  return false;
}}
window.addEventListener("hashchange", fromFragment);
if (!fromFragment()) show(T[0]);
requestAnimationFrame(tick);
</script>
</body>
</html>
"##,
        title = esc(&scene.name),
        W = WIDTH,
        H = HEIGHT,
        w_ctl = WIDTH - 20.0,
        gy = px(ground_y),
        apw = ARROW_PER_WEIGHT,
        times = json_times(&times),
        frames = frames.join(",\n"),
        acts = acts.join(","),
        layout = layout.join(","),
        name_js = serde_json::to_string(&scene.name).unwrap_or_else(|_| "\"\"".into()),
    );
    out
}

fn json_times(t: &[f64]) -> String {
    let v: Vec<String> = t.iter().map(|x| format!("{x}")).collect();
    format!("[{}]", v.join(","))
}

/// Indices of the strobe figure's key frames: `STROBE_FRAMES` (or all) nodes evenly spread,
/// first and last included.
pub fn strobe_frames(n: usize) -> Vec<usize> {
    if n <= STROBE_FRAMES {
        return (0..n).collect();
    }
    (0..STROBE_FRAMES)
        .map(|i| ((i * (n - 1)) as f64 / (STROBE_FRAMES - 1) as f64).round() as usize)
        .collect()
}

/// Grey of strobe key frame `i` of `n`: `#d1d5db` first, `#111827` last.
pub fn strobe_colour(i: usize, n: usize) -> String {
    let w = if n > 1 {
        i as f64 / (n - 1) as f64
    } else {
        1.0
    };
    let mix = |lo: f64, hi: f64| (lo + (hi - lo) * w).round() as u8;
    format!(
        "#{:02x}{:02x}{:02x}",
        mix(209.0, 17.0),
        mix(213.0, 24.0),
        mix(219.0, 39.0)
    )
}

/// `strobe.svg`: the key frames' segments, centres of mass and contact spheres overlaid on the
/// same world-to-pixel map as the animation, later frames darker and on top; the ground line.
pub fn strobe_svg(scene: &Scene) -> String {
    let (s, x0, y0) = transform(scene);
    let p = |q: [f64; 2]| (px(x0 + s * q[0]), px(y0 - s * q[1]));
    let keys = strobe_frames(scene.frames.len());
    let gy = px(y0 - s * scene.ground);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r##"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" viewBox="0 0 {W} {H}" data-world-to-pixel="{s} {x0} {y0}">
<rect x="0" y="0" width="{W}" height="{H}" fill="#ffffff"/>
<line x1="0" y1="{gy}" x2="{W}" y2="{gy}" stroke="{GROUND}" stroke-width="2"/>"##,
        W = WIDTH,
        H = HEIGHT,
    );
    for (i, &k) in keys.iter().enumerate() {
        let f = &scene.frames[k];
        let c = strobe_colour(i, keys.len());
        let _ = writeln!(
            out,
            r#"<g class="key" data-frame="{k}" data-time="{}" stroke="{c}" fill="{c}">"#,
            f.time
        );
        for l in f.segments.iter().flatten() {
            let (a, b) = (p(l[0]), p(l[1]));
            let _ = writeln!(
                out,
                r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke-width="4" stroke-linecap="round"/>"#,
                a.0, a.1, b.0, b.1
            );
        }
        for &m in &f.coms {
            let (x, y) = p(m);
            let _ = writeln!(out, r#"<circle cx="{x}" cy="{y}" r="4" stroke="none"/>"#);
        }
        for (ct, (_, r)) in f.contacts.iter().zip(&scene.contacts) {
            let (x, y) = p(ct.centre);
            let _ = writeln!(
                out,
                r#"<circle cx="{x}" cy="{y}" r="{}" fill="none" stroke-width="1.5"/>"#,
                px((s * r).max(1.0))
            );
        }
        out.push_str("</g>\n");
    }
    let (t0, t1) = (
        scene.frames.first().map_or(0.0, |f| f.time),
        scene.frames.last().map_or(0.0, |f| f.time),
    );
    let _ = writeln!(
        out,
        r##"<text x="12" y="22" font-family="sans-serif" font-size="16" fill="#111827">{}: {} key frames, t = {t0:.3} .. {t1:.3} s (later frames darker)</text>
</svg>"##,
        esc(&scene.name),
        keys.len()
    );
    out
}

/// Writes `animation.html` and `strobe.svg` into `dir` (created if missing), each atomically.
/// Returns the file names.
pub fn write(scene: &Scene, dir: &Path) -> Result<Vec<String>> {
    use crate::error::Context as _;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    write_atomic(&dir.join("animation.html"), html(scene).as_bytes())?;
    write_atomic(&dir.join("strobe.svg"), strobe_svg(scene).as_bytes())?;
    Ok(vec!["animation.html".into(), "strobe.svg".into()])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_colours_and_key_frames() {
        assert_eq!(activation_colour(0.0), "#cbd5e1");
        assert_eq!(activation_colour(1.0), "#dc2626");
        assert_eq!(activation_colour(2.0), "#dc2626");
        assert_eq!(activation_colour(f64::NAN), "#9ca3af");
        assert_eq!(strobe_colour(0, 8), "#d1d5db");
        assert_eq!(strobe_colour(7, 8), "#111827");
        assert_eq!(strobe_frames(51), [0, 7, 14, 21, 29, 36, 43, 50]);
        assert_eq!(strobe_frames(3), [0, 1, 2]);
    }
}
