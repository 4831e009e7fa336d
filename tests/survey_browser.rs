//! report.html in a real browser: the survey of the 4-minute fixture (and a
//! partial one, with an unreadable capture) is loaded by headless Debian
//! `chromium`; its DOM dump must show every chart rendered (each `svg.chart`
//! with `data-rendered="1"`, as many as the page was written with) and no
//! script error (`window.onerror` writes into `#render-status`).
//!
//! Without chromium the test brings it through the package manager
//! (`apt-get install chromium`, when it runs as root on a Debian machine, as
//! CI and a fresh machine of this project do), so that `cargo test` alone
//! sets up what it needs; elsewhere it fails with a message saying how to
//! install it, unless `CROSSRIDE_SKIP_BROWSER=1`.
mod common;
use common::crossride;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn chromium() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.is_file())
}

/// Install Debian's chromium when this runs as root with apt-get (a fresh
/// machine of this project, or CI); None where it cannot.
fn install_chromium() -> Option<PathBuf> {
    common::apt_install("chromium").then(chromium).flatten()
}

fn dump_dom(browser: &Path, html: &Path) -> String {
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", html.display()))
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", browser.display()));
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The value of attribute `name` in the tag starting at `tag`.
fn attr(tag: &str, name: &str) -> Option<String> {
    let end = tag.find('>')?;
    let head = &tag[..end];
    let key = format!(" {name}=\"");
    let a = head.find(&key)? + key.len();
    let b = a + head[a..].find('"')?;
    Some(head[a..b].to_string())
}

fn survey(captures: &[&str]) -> PathBuf {
    let out = tempfile::tempdir().unwrap().keep().join("report");
    let cat = root().join("fixtures/fieldday-4min.catalog.geojson");
    let mut args = vec!["survey"];
    args.extend_from_slice(captures);
    let (cat_s, out_s) = (cat.display().to_string(), out.display().to_string());
    args.extend([
        "--catalog",
        &cat_s,
        "--out",
        &out_s,
        "--quiet",
        "--runs",
        "20",
    ]);
    let (code, _, stderr) = crossride(&args);
    assert!(code == 0 || code == 3, "{stderr}");
    out.join("report.html")
}

fn check_page(browser: &Path, html: &Path) {
    let dom = dump_dom(browser, html);
    let st = dom
        .find("<p id=\"render-status\"")
        .map(|i| &dom[i..])
        .unwrap_or_else(|| panic!("no #render-status in the DOM dump of {}", html.display()));
    let expected: usize = attr(st, "data-expected").unwrap().parse().unwrap();
    let text = &st[st.find('>').unwrap() + 1..st.find("</p>").unwrap()];
    assert_eq!(attr(st, "data-errors").as_deref(), Some("0"), "{text}");
    assert_eq!(attr(st, "data-ok").as_deref(), Some("1"), "{text}");
    // Count the charts in the dump ourselves, not only the script's word.
    let charts: Vec<&str> = dom
        .match_indices("<svg")
        .map(|(i, _)| &dom[i..])
        .filter(|t| attr(t, "class").is_some_and(|c| c.split(' ').any(|w| w == "chart")))
        .collect();
    assert!(expected >= 3, "map + crossings + calibration at least");
    assert_eq!(charts.len(), expected);
    for c in &charts {
        assert_eq!(
            attr(c, "data-rendered").as_deref(),
            Some("1"),
            "chart {:?} not rendered",
            attr(c, "id")
        );
    }
}

#[test]
fn every_chart_renders_without_script_errors_in_chromium() {
    if std::env::var("CROSSRIDE_SKIP_BROWSER").as_deref() == Ok("1") {
        eprintln!("CROSSRIDE_SKIP_BROWSER=1: browser test skipped");
        return;
    }
    let browser = chromium().or_else(install_chromium).unwrap_or_else(|| {
        panic!(
            "chromium not found (/usr/bin/chromium) and could not be installed: install it with \
             `apt-get install -y chromium`, or set CROSSRIDE_SKIP_BROWSER=1 to skip this test"
        )
    });
    let stem = root().join("fixtures/fieldday-4min").display().to_string();
    check_page(&browser, &survey(&[&stem]));
    // A partial survey's page (a capture that cannot be read) renders too.
    check_page(&browser, &survey(&["/nonexistent/day.mcap", &stem]));
}
