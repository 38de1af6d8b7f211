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
    blob_near(img, colour, tol, [0.0, 0.0], f64::INFINITY)
}

/// [`blob`] restricted to the square of half-width `half` around `centre`.
fn blob_near(
    img: &(usize, usize, Vec<[u8; 3]>),
    colour: [u8; 3],
    tol: u8,
    centre: [f64; 2],
    half: f64,
) -> ([f64; 2], usize) {
    let (w, _, px) = img;
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
    for (i, p) in px.iter().enumerate() {
        let (x, y) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
        if (x - centre[0]).abs() > half || (y - centre[1]).abs() > half {
            continue;
        }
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

/// A probe model written here: a 2 kg rod on a hinge, one via-point muscle from a ground point to
/// the rod, a contact sphere at the rod's tip; the ground is 1 cm above the sphere's bottom at
/// q = 0 (pressed, at rest) and below it at q = 0.5.
const PROBE: &str = r#"
name = "probe"
gravity = [0.0, -9.81]
[[body]]
name = "rod"
mass = 2.0
com = [0.0, -0.25]
inertia = 0.01
[[joint]]
name = "hinge"
type = "revolute"
parent = "ground"
child = "rod"
location = [0.0, 0.0]
[[joint.coordinate]]
name = "q"
default = 0.0
range = [-1.0, 1.0]
[[muscle]]
name = "flexor"
f_max = 500.0
l_opt = 0.1
l_slack = 0.2
pennation_opt = 0.0
[muscle.path]
type = "via_points"
points = [{ body = "ground", location = [0.15, 0.0] }, { body = "rod", location = [0.03, -0.3] }]
[[contact]]
name = "tip"
body = "rod"
location = [0.0, -0.5]
radius = 0.02
[contact.law]
stiffness = 20000.0
ground_height = -0.51
"#;

/// Muscle colour, contact sphere and ground-reaction arrow in the browser, on the probe model:
/// at frame 0 (q = 0, activation 0) the muscle's midpoint has the activation-0 colour, the
/// sphere outline is centred on the rod's tip and the green arrow stands vertically on the
/// sphere's lowest point with length k delta^1.5 / (m g) * 0.4 m (the law at rest, delta = 1 cm,
/// softplus and damping factors within 1e-5 of 1); at frame 1 (q = 0.5, activation 1) the
/// muscle is red and there is no arrow (no contact).
#[test]
fn muscles_contacts_and_forces_in_headless_chromium() {
    let model = hilltop_body::Model::from_toml_str(PROBE).unwrap();
    let tr = hilltop_collocation::Trajectory {
        phase: String::new(),
        duration: 1.0,
        time: vec![0.0, 1.0],
        state_names: ["q", "q_dot", "flexor_a"].map(String::from).to_vec(),
        states: vec![vec![0.0, 0.0, 0.0], vec![0.5, 0.0, 1.0]],
        point_time: vec![1.0],
        control_names: vec![],
        controls: vec![vec![]],
        state_derivatives: vec![],
        parameters: vec![],
    };
    let scene = hilltop_problem::animate::Scene::new("probe", &model, &tr).unwrap();
    assert_eq!(scene.muscles, ["flexor"]);
    let tmp = tempfile::tempdir().unwrap();
    let files = hilltop_problem::animation::write(&scene, tmp.path()).unwrap();
    assert_eq!(files, ["animation.html", "strobe.svg"]);
    let Some(bin) = chromium() else { return };
    let page = tmp.path().join("animation.html");
    let weight = 2.0 * 9.81;
    for (k, q, rgb) in [
        (0, 0.0f64, [0xcb, 0xd5, 0xe1]),
        (1, 0.5, [0xdc, 0x26, 0x26]),
    ] {
        let fragment = format!("#frame={k}");
        let dom = dump_dom(&bin, &url(&page, &fragment), tmp.path());
        let (s, x0, y0) = world_to_pixel(&dom, "<svg id=\"scene\"");
        let to_px = |x: f64, y: f64| [x0 + s * x, y0 - s * y];
        let img = screenshot(&bin, &url(&page, &fragment), (960, 700), tmp.path());
        let at = |p: [f64; 2]| img.2[p[1] as usize * img.0 + p[0] as usize];
        // Muscle: ground point (0.15, 0) to the rod point (0.03, -0.3) turned by q.
        let (c, s_) = (q.cos(), q.sin());
        let ins = [0.03 * c + 0.3 * s_, 0.03 * s_ - 0.3 * c];
        let mid = to_px((0.15 + ins[0]) / 2.0, ins[1] / 2.0);
        let p = at(mid);
        assert!(
            p.iter().zip(rgb).all(|(&a, b)| a.abs_diff(b) <= 3),
            "frame {k}: muscle pixel {p:?} at {mid:?}, expected {rgb:?}"
        );
        // Contact sphere outline centred on the tip (0.5 sin q, -0.5 cos q), searched within
        // twice its radius.
        let tip = to_px(0.5 * s_, -0.5 * c);
        let (centre, n) = blob_near(&img, [0x37, 0x41, 0x51], 12, tip, 2.0 * 0.02 * s);
        assert!(n > 20, "frame {k}: sphere outline has {n} pixels");
        assert!(
            (centre[0] - tip[0]).abs() < 1.5 && (centre[1] - tip[1]).abs() < 1.5,
            "frame {k}: sphere centroid {centre:?}, expected {tip:?}"
        );
        // Force arrow.
        let (arrow, n) = blob(&img, [0x16, 0xa3, 0x4a], 10);
        if k == 0 {
            let force = 20000.0 * 0.01f64.powf(1.5);
            let base = to_px(0.0, -0.52);
            let head = to_px(0.0, -0.52 + force / weight * 0.4);
            assert!(n > 50, "frame 0: arrow has {n} pixels");
            assert!(
                (arrow[0] - base[0]).abs() < 1.0,
                "arrow not vertical: {arrow:?}"
            );
            let (_, h, px) = &img;
            let rows: Vec<usize> = (0..*h)
                .filter(|&r| {
                    let p = px[r * img.0 + base[0] as usize];
                    p.iter()
                        .zip([0x16, 0xa3, 0x4a])
                        .all(|(&a, b)| a.abs_diff(b) <= 10)
                })
                .collect();
            let (top, bottom) = (rows[0] as f64, *rows.last().unwrap() as f64 + 1.0);
            assert!(
                (top - head[1]).abs() < 2.5 && (bottom - base[1]).abs() < 2.5,
                "arrow spans rows {top}..{bottom}, expected {}..{}",
                head[1],
                base[1]
            );
        } else {
            assert_eq!(n, 0, "frame 1: no contact, but {n} arrow pixels");
        }
    }
}

/// Bad output directories: exit code 3 and a message naming the file, the field where there is
/// one, and what was expected. A problem file changed since the solve is a warning.
#[test]
fn animate_bad_directories_exit_3_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let o = d.join("out");
    let (code, out, err) = hilltop(
        &[
            "solve",
            "problems/pendulum.toml",
            "-o",
            o.to_str().unwrap(),
            "-q",
        ],
        &root(),
    );
    assert_eq!(code, 0, "{out}{err}");
    let summary = std::fs::read_to_string(o.join("summary.json")).unwrap();
    let sto = std::fs::read_to_string(o.join("solution.sto")).unwrap();
    let case = |name: &str, summary: Option<&str>, sto: Option<&str>| {
        let dir = d.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        if let Some(s) = summary {
            std::fs::write(dir.join("summary.json"), s).unwrap();
        }
        if let Some(s) = sto {
            std::fs::write(dir.join("solution.sto"), s).unwrap();
        }
        dir
    };
    let hash = summary
        .lines()
        .find(|l| l.contains("\"problem_hash\""))
        .unwrap()
        .to_string();
    let cases: Vec<(PathBuf, Vec<&str>, i32, String)> =
        vec![
        (
            case("empty", None, None),
            vec![],
            3,
            "error: {D}/summary.json: cannot read the solve summary: no such file; expected a \
             `hilltop solve` output directory\n"
                .into(),
        ),
        (
            case("not_json", Some("{oops"), None),
            vec![],
            3,
            "error: {D}/summary.json:1:2: not JSON (key must be a string at line 1 column 2); \
             expected the summary.json written by `hilltop solve`\n"
                .into(),
        ),
        (
            case("no_problem", Some("{}"), None),
            vec![],
            3,
            "error: {D}/summary.json: `problem_file`: missing; expected the problem file's path \
             (or give --problem FILE)\n"
                .into(),
        ),
        (
            case("moved", Some(r#"{"problem_file": "problems/gone.toml"}"#), None),
            vec![],
            3,
            "error: {D}/summary.json: `problem_file`: `problems/gone.toml` does not exist (the \
             path is as given to `hilltop solve`, relative to the directory it ran in); run from \
             there or give --problem FILE\n"
                .into(),
        ),
        (
            case("no_solution", Some(&summary), None),
            vec![],
            3,
            "error: {D}/solution.sto: cannot read the solution: no such file\n".into(),
        ),
        (
            case(
                "foreign_solution",
                Some(&summary),
                Some("x\nversion=1\nendheader\ntime\tq\n0\t0\n0.1\t0.2\n"),
            ),
            vec![],
            3,
            "error: {D}/solution.sto: not a complete Hilltop solution of problem `pendulum`; \
             expected the hilltop_scheme/hilltop_intervals/hilltop_duration header keys and the \
             columns /jointset/hinge/q/value, /jointset/hinge/q/speed, \
             /forceset/muscle1/activation, /forceset/muscle2/activation, \
             /forceset/muscle1/normalized_fiber_length, /forceset/muscle2/normalized_fiber_length, \
             /forceset/muscle1, /forceset/muscle2\n"
                .into(),
        ),
        (
            case("other_problem", Some(&summary), Some(&sto)),
            vec!["--problem", "problems/hanging_mass.toml"],
            3,
            "error: {D}/solution.sto: not a complete Hilltop solution of problem `hanging_mass`; \
             expected the hilltop_scheme/hilltop_intervals/hilltop_duration header keys and the \
             columns /jointset/slider/y/value, /jointset/slider/y/speed, \
             /forceset/muscle/activation, /forceset/muscle/normalized_fiber_length, \
             /forceset/muscle\n"
                .into(),
        ),
        (
            case(
                "changed",
                Some(&summary.replace(&hash, "  \"problem_hash\": \"0000000000000000\",")),
                Some(&sto),
            ),
            vec![],
            0,
            format!(
                "warning: problems/pendulum.toml (hash {}) differs from the solved problem (hash \
                 0000000000000000 in {{D}}/summary.json); drawing its model at the solution's \
                 coordinates\n",
                hash.split('"').nth(3).unwrap()
            ),
        ),
    ];
    for (dir, extra, code_expected, stderr) in cases {
        let ds = dir.to_str().unwrap();
        let mut args = vec!["animate", ds];
        args.extend(extra);
        let (code, out, err) = hilltop(&args, &root());
        assert_eq!(code, code_expected, "{ds}: {out}{err}");
        assert_eq!(err, stderr.replace("{D}", ds), "{ds}");
        assert_eq!(dir.join("animation.html").exists(), code == 0, "{ds}");
    }
}
