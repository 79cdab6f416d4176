//! `gridtrace report`: one self-contained HTML page, checked as text and
//! in a real browser (headless Chromium: it loads with no console message,
//! every image decodes and the plot is there; a screenshot is kept under
//! target/ for a person to look at).

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Debian's `chromium`, or the name other systems give it. The test fails,
/// saying how to install it, where there is none: it is not skipped.
fn chromium() -> PathBuf {
    for name in ["chromium", "chromium-browser", "google-chrome"] {
        if let Ok(o) = Command::new("sh").args(["-c", &format!("command -v {name}")]).output()
            && o.status.success()
        {
            return PathBuf::from(String::from_utf8_lossy(&o.stdout).trim());
        }
    }
    panic!("the report test needs a headless browser: apt-get install chromium (.ci/run does)");
}

fn browse(page: &Path, extra: &[&str]) -> std::process::Output {
    let url = format!("file://{}", page.display());
    Command::new(chromium())
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"])
        .args(["--enable-logging=stderr", "--v=0"])
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs")
}

#[test]
fn report_is_one_self_contained_page_that_a_browser_shows_whole() {
    let dir = scratch_dir("report");
    let scene = scenes_dir().join("assignment6/scene6_05_bunny_mesh_1k.txt");
    let o = gridtrace(
        &[
            "report",
            "-input",
            scene.to_str().unwrap(),
            "-size",
            "120",
            "90",
            "-grid",
            "6",
            "6",
            "6",
            "-output",
            "report.html",
            "--sweep-from",
            "2",
            "--sweep-to",
            "12",
            "--brute-limit",
            "600",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = dir.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();

    // Self-contained: every image inline, nothing fetched.
    for outside in ["src=\"http", "href=\"http", "<link", "url(", "src=\"file", "@import"] {
        assert!(!html.contains(outside), "the page reaches outside itself: {outside}");
    }
    let images = html.matches("<img ").count();
    assert_eq!(images, html.matches("src=\"data:image/png;base64,").count());
    // The picture, then a cost image for brute force and each of the five.
    assert_eq!(images, 7, "{images} images");
    for row in [
        "brute force",
        "grid 6x6x6 (course size)",
        "(auto)",
        "nested grid",
        "octree",
        "BVH",
    ] {
        let found = html.lines().any(|l| l.starts_with("<tr><td>") && l.contains(row));
        assert!(found, "no table row for {row}");
    }
    assert_eq!(
        html.matches("<td>yes</td>").count(),
        5,
        "every structure gives brute force's picture"
    );
    assert!(html.contains("Fastest grid size:"), "the sweep's finding");
    assert!(html.contains("<svg"), "the sweep plot inline");

    // In the browser: no console message, every image decoded, the plot.
    let dom = browse(&page, &["--dump-dom"]);
    let log = String::from_utf8_lossy(&dom.stderr);
    let console: Vec<&str> = log.lines().filter(|l| l.contains(":CONSOLE")).collect();
    assert!(console.is_empty(), "console messages: {console:?}");
    let body = String::from_utf8_lossy(&dom.stdout);
    assert!(
        body.contains("data-images=\"7/7\""),
        "images decoded: {:?}",
        body.find("data-images").map(|i| &body[i..i + 20])
    );
    assert!(body.contains("data-plots=\"1\""), "the plot is not in the page");

    let shot = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-screenshot.png");
    let _ = std::fs::remove_file(&shot);
    let o = browse(
        &page,
        &["--window-size=1200,2400", &format!("--screenshot={}", shot.display())],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, h, _) = gridtrace::image::read_rgb8(&shot).unwrap_or_else(|e| panic!("{}: {e}", shot.display()));
    assert_eq!((w, h), (1200, 2400));
    eprintln!("report screenshot: {}", shot.display());
}
