//! `hilltop animate` and `hilltop solve --animate`, checked in a real headless browser (Debian's
//! `chromium`): the page is rendered at chosen times (URL fragment `#t=SECONDS`, which pauses)
//! and the screenshots are decoded and searched for what must be drawn where, by the fixed
//! layout documented in `crates/problem/src/animation.rs` (drawing at the page's top-left,
//! world-to-pixel map in the SVG's `data-world-to-pixel`, read back with `--dump-dom`).
//!
//! Reference values are independent of Hilltop's drawing code: the pendulum's geometry is
//! recomputed here from the model file's numbers (hinge at the origin, centre of mass 0.25 m
//! down the segment, rotated by q) at the q that solution.sto holds.
//!
//! Without chromium the browser tests print `skipped: chromium not installed` and pass, unless
//! `HILLTOP_REQUIRE_CHROMIUM=1` (set by `.ci/run`), which makes them fail.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{hilltop, root};

/// The chromium binary, or `None` (after printing the skip line) when it is missing and not
/// required.
fn chromium() -> Option<PathBuf> {
    let found = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists());
    if found.is_none() {
        assert!(
            std::env::var("HILLTOP_REQUIRE_CHROMIUM").as_deref() != Ok("1"),
            "HILLTOP_REQUIRE_CHROMIUM=1 but chromium is not installed (apt-get install chromium)"
        );
        println!("skipped: chromium not installed");
    }
    found
}

fn chromium_command(bin: &Path, profile: &Path) -> Command {
    let mut c = Command::new(bin);
    c.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
    ])
    .arg(format!("--user-data-dir={}", profile.display()));
    c
}

/// The page's DOM after its scripts ran.
fn dump_dom(bin: &Path, url: &str, tmp: &Path) -> String {
    let profile = tempfile::tempdir_in(tmp).unwrap();
    let out = chromium_command(bin, profile.path())
        .arg("--dump-dom")
        .arg(url)
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium --dump-dom {url} failed");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// An RGB screenshot of `url`: (width, height, pixels row by row).
fn screenshot(bin: &Path, url: &str, size: (u32, u32), tmp: &Path) -> (usize, usize, Vec<[u8; 3]>) {
    let profile = tempfile::tempdir_in(tmp).unwrap();
    let png_path = tmp.join(format!("shot{}.png", next_id()));
    let out = chromium_command(bin, profile.path())
        .arg(format!("--screenshot={}", png_path.display()))
        .arg(format!("--window-size={},{}", size.0, size.1))
        .arg(url)
        .output()
        .unwrap();
    assert!(
        out.status.success() && png_path.exists(),
        "chromium --screenshot {url} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&png_path).unwrap(),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    let pixels = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width as usize, info.height as usize, pixels)
}

/// A number not used before in this process (screenshot file names).
fn next_id() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    N.fetch_add(1, Ordering::Relaxed)
}

/// The value of attribute `name` of the element whose start tag contains `marker`.
fn attribute(dom: &str, marker: &str, name: &str) -> String {
    let start = dom
        .find(marker)
        .unwrap_or_else(|| panic!("no {marker} in the DOM"));
    let tag = &dom[start..start + dom[start..].find('>').unwrap()];
    let key = format!(" {name}=\"");
    let i = tag
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {tag}"))
        + key.len();
    tag[i..i + tag[i..].find('"').unwrap()].to_string()
}

/// Centroid and count of the pixels within `tol` of `colour` (per channel).
fn blob(img: &(usize, usize, Vec<[u8; 3]>), colour: [u8; 3], tol: u8) -> ([f64; 2], usize) {
    let (w, _, px) = img;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for (i, p) in px.iter().enumerate() {
        if p.iter().zip(colour).all(|(&a, b)| a.abs_diff(b) <= tol) {
            sx += (i % w) as f64 + 0.5;
            sy += (i / w) as f64 + 0.5;
            n += 1;
        }
    }
    ([sx / n.max(1) as f64, sy / n.max(1) as f64], n)
}

/// The time column and one column of a solution.sto, parsed here (tab-separated after
/// `endheader` and the labels).
fn sto_column(text: &str, label: &str) -> (Vec<f64>, Vec<f64>) {
    let mut lines = text.lines().skip_while(|l| l.trim() != "endheader").skip(1);
    let labels: Vec<&str> = lines.next().unwrap().split('\t').collect();
    let j = labels.iter().position(|l| *l == label).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('\t').map(|x| x.trim().parse().unwrap()).collect())
        .collect();
    (
        rows.iter().map(|r| r[0]).collect(),
        rows.iter().map(|r| r[j]).collect(),
    )
}

fn url(file: &Path, fragment: &str) -> String {
    format!("file://{}{fragment}", file.display())
}

/// `(s, x0, y0)` of `data-world-to-pixel`.
fn world_to_pixel(dom: &str, marker: &str) -> (f64, f64, f64) {
    let v: Vec<f64> = attribute(dom, marker, "data-world-to-pixel")
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    (v[0], v[1], v[2])
}

const SEGMENT: [u8; 3] = [0x1d, 0x4e, 0xd8];

/// Pendulum (problems/pendulum.toml, swung from q = 0 to 1 rad): the segment's pixels sit on
/// the line from the hinge to the centre of mass at each frame's q and move between frames; the
/// ground line (y = 0) is at the pixel row the page's transform gives for y = 0; the strobe
/// figure has the first key frame light and the last dark, each at its pose. `hilltop animate
/// DIR` writes the same files as `solve --animate`.
#[test]
fn pendulum_animation_moves_in_headless_chromium() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    let (code, stdout, stderr) = hilltop(
        &[
            "solve",
            "problems/pendulum.toml",
            "-o",
            o,
            "-q",
            "--animate",
        ],
        &root(),
    );
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert!(stdout.contains("animation.html, strobe.svg"), "{stdout}");
    let again = tmp.path().join("again");
    let (code, stdout, stderr) = hilltop(&["animate", o, "-o", again.to_str().unwrap()], &root());
    assert_eq!(code, 0, "{stdout}{stderr}");
    assert_eq!(
        stdout,
        format!(
            "hilltop animate pendulum: 51 frames, t = 0 .. 0.6 s; wrote animation.html, \
             strobe.svg to {}\n  not drawn (no path geometry): muscle1, muscle2\n",
            again.display()
        )
    );
    for f in ["animation.html", "strobe.svg"] {
        let a = std::fs::read(out.join(f)).unwrap();
        assert_eq!(a, std::fs::read(again.join(f)).unwrap(), "{f} differs");
    }
    let html = std::fs::read_to_string(out.join("animation.html")).unwrap();
    assert!(
        !html.contains("<script src") && !html.contains("<link"),
        "self-contained"
    );

    let Some(bin) = chromium() else { return };
    let (times, q) = sto_column(
        &std::fs::read_to_string(out.join("solution.sto")).unwrap(),
        "/jointset/hinge/q/value",
    );
    let page = out.join("animation.html");
    let mut centroids = Vec::new();
    for k in [0, 25, times.len() - 1] {
        let fragment = format!("#t={}", times[k]);
        let dom = dump_dom(&bin, &url(&page, &fragment), tmp.path());
        assert_eq!(
            attribute(&dom, "<svg id=\"scene\"", "data-frame"),
            k.to_string()
        );
        let (s, x0, y0) = world_to_pixel(&dom, "<svg id=\"scene\"");
        let to_px = |x: f64, y: f64| [x0 + s * x, y0 - s * y];
        let img = screenshot(&bin, &url(&page, &fragment), (960, 700), tmp.path());
        // The segment runs from the hinge (0, 0) to the centre of mass 0.25 m along the body's
        // -y axis turned by q: its pixels' centroid is the mapped midpoint.
        let mid = to_px(0.125 * q[k].sin(), -0.125 * q[k].cos());
        let (c, n) = blob(&img, SEGMENT, 10);
        assert!(n > 500, "frame {k}: only {n} segment pixels");
        assert!(
            (c[0] - mid[0]).abs() < 2.0 && (c[1] - mid[1]).abs() < 2.0,
            "frame {k} (q = {}): segment centroid {c:?}, expected {mid:?}",
            q[k]
        );
        centroids.push(c);
        // Ground line: y = 0 maps to row y0; the darkest row of the left border (nothing else
        // is drawn there) is that row.
        let ground_row: f64 = attribute(&dom, "<svg id=\"scene\"", "data-ground-row")
            .parse()
            .unwrap();
        assert!((ground_row - y0).abs() < 0.01, "{ground_row} vs {y0}");
        let (w, _, px) = &img;
        let darkest = (0..540)
            .min_by_key(|&r| {
                (0..10)
                    .map(|x| px[r * w + x].iter().map(|&v| v as u32).sum::<u32>())
                    .sum::<u32>()
            })
            .unwrap();
        assert!(
            (darkest as f64 + 0.5 - y0).abs() <= 1.0,
            "ground drawn at row {darkest}, y = 0 maps to {y0}"
        );
    }
    let moved = (centroids[2][0] - centroids[0][0]).hypot(centroids[2][1] - centroids[0][1]);
    assert!(moved > 100.0, "the segment moved only {moved} px");

    // Strobe: each key frame's centre-of-mass dot at its pose, in its documented grey
    // (#d1d5db first to #111827 last, linear), so later frames are darker.
    let strobe = out.join("strobe.svg");
    let svg = std::fs::read_to_string(&strobe).unwrap();
    let (s, x0, y0) = world_to_pixel(&svg, "<svg");
    let keys: Vec<usize> = svg
        .match_indices("<g class=\"key\"")
        .map(|(i, _)| attribute(&svg[i..], "<g", "data-frame").parse().unwrap())
        .collect();
    assert_eq!(keys, [0, 7, 14, 21, 29, 36, 43, 50]);
    let img = screenshot(&bin, &url(&strobe, ""), (960, 540), tmp.path());
    let mut brightness = Vec::new();
    for (i, &k) in keys.iter().enumerate() {
        let com = [x0 + s * 0.25 * q[k].sin(), y0 + s * 0.25 * q[k].cos()];
        let p = img.2[com[1] as usize * img.0 + com[0] as usize];
        let w = i as f64 / 7.0;
        let expected = [
            209.0 + (17.0 - 209.0) * w,
            213.0 + (24.0 - 213.0) * w,
            219.0 + (39.0 - 219.0) * w,
        ];
        for c in 0..3 {
            assert!(
                (p[c] as f64 - expected[c]).abs() <= 3.0,
                "strobe key frame {i} (node {k}): pixel {p:?} at {com:?}, expected {expected:?}"
            );
        }
        brightness.push(p.iter().map(|&v| v as u32).sum::<u32>());
    }
    assert!(brightness.windows(2).all(|b| b[1] < b[0]), "{brightness:?}");
}
