//! `report.html`: one self-contained page (inline CSS, inline SVG, one small
//! inline script; no network, no external font or script).
//!
//! [`render`] writes, in order: the status (complete or partial, with what
//! is missing), the captures and passes (each damaged capture with its
//! ledger: totals and entries), the summary table of crossings,
//! the map of the crossings coloured by severity ([`map_svg`], a local
//! equirectangular projection of the catalogue's coordinates), the
//! maintenance ranking, per crossing the a_wz vs speed chart with the ISO
//! 2631-1 comfort classes as zones (like the paper's Figures 12 and 13;
//! [`crossing_figure`]), the calibration (bump a_wz measured vs predicted,
//! seat traces measured vs simulated), the diagnosis with its evidence and
//! figures, and the rules used.
//!
//! The script records whether every chart rendered (each `svg.chart` gets
//! `data-rendered="1"` when its bounding box is not empty) and any script
//! error (`window.onerror`), into the attributes of `#render-status`
//! (`data-expected`, `data-charts`, `data-rendered`, `data-errors`,
//! `data-ok`), so a headless browser's DOM dump shows the result.

use crate::comfort::classes::label_of;
use crate::figure::{xml_escape, Figure, Series, Style, Zone};
use crate::survey::{BumpTrace, CrossingReport, Survey, MODEL_SPEEDS_KMH};
use std::fmt::Write as _;

/// The comfort zones of the charts: the paper's crisp ISO 2631-1 classes.
pub const COMFORT_ZONES: [(f64, f64, &str, &str); 6] = [
    (0.0, 0.315, "not unc.", "#2ca02c"),
    (0.315, 0.565, "a little unc.", "#8cc63f"),
    (0.565, 0.9, "fairly unc.", "#e6b800"),
    (0.9, 1.425, "uncomfortable", "#ff7f0e"),
    (1.425, 2.25, "very unc.", "#d62728"),
    (2.25, 1e6, "extremely unc.", "#7b1fa2"),
];

/// Colour of a severity on the map and in the tables.
pub fn severity_color(s: Option<&str>) -> &'static str {
    match s {
        Some("L") => "#2ca02c",
        Some("M") => "#ff7f0e",
        Some("H") => "#d62728",
        _ => "#888888",
    }
}

fn comfort_color(class: &str) -> &'static str {
    match class {
        "not uncomfortable" => "#2ca02c",
        "a little uncomfortable" => "#8cc63f",
        "fairly uncomfortable" => "#e6b800",
        "uncomfortable" => "#ff7f0e",
        "very uncomfortable" => "#d62728",
        "extremely uncomfortable" => "#7b1fa2",
        _ => "#cccccc",
    }
}

fn zones() -> Vec<Zone> {
    COMFORT_ZONES
        .iter()
        .map(|(lo, hi, label, color)| Zone {
            label: (*label).into(),
            y_lo: *lo,
            y_hi: *hi,
            color: (*color).into(),
        })
        .collect()
}

/// The a_wz vs speed chart of a crossing: comfort classes as zones, the
/// model as a band (mean ± SD) with its mean line and the mean at the ends
/// of k's interval, the measured passes as points.
pub fn crossing_figure(c: &CrossingReport) -> Figure {
    let xs: Vec<f64> = c.model.iter().map(|m| m.speed_kmh).collect();
    let mut series = Vec::new();
    if !c.model.is_empty() {
        let mut band = Series::new(
            "model mean ± SD",
            Style::Band,
            xs.clone(),
            c.model
                .iter()
                .map(|m| m.awz_mean_mps2 + m.awz_sd_mps2)
                .collect(),
            "#1f77b4",
        );
        band.y_lo = c
            .model
            .iter()
            .map(|m| m.awz_mean_mps2 - m.awz_sd_mps2)
            .collect();
        series.push(band);
        series.push(Series::new(
            &format!("model mean (k {:.2})", c.k_model.unwrap_or(f64::NAN)),
            Style::Line,
            xs.clone(),
            c.model.iter().map(|m| m.awz_mean_mps2).collect(),
            "#1f77b4",
        ));
        if c.model.iter().all(|m| m.awz_mean_k_ci95_mps2.is_some()) {
            for (i, name) in [(0, "mean at k 95 % low"), (1, "mean at k 95 % high")] {
                series.push(Series::new(
                    name,
                    Style::Line,
                    xs.clone(),
                    c.model
                        .iter()
                        .map(|m| m.awz_mean_k_ci95_mps2.map_or(f64::NAN, |v| v[i]))
                        .collect(),
                    "#9ecae1",
                ));
            }
        }
    }
    let (mx, my): (Vec<f64>, Vec<f64>) = c
        .awz_by_speed
        .iter()
        .flat_map(|g| g.speed_kmh.iter().copied().zip(g.awz_mps2.iter().copied()))
        .unzip();
    series.push(Series::new(
        "measured passes",
        Style::Points,
        mx,
        my,
        "#222222",
    ));
    Figure {
        id: format!("survey-awz-{}", c.id),
        title: format!("{}: a_wz vs speed", c.id),
        x_label: "speed, km/h".into(),
        y_label: "seat a_wz, m/s²".into(),
        series,
        zones: zones(),
    }
}

/// Bump passes' a_wz, measured (x) vs predicted (y), with the 1:1 line.
pub fn bump_scatter(r: &Survey) -> Option<Figure> {
    let cal = r.calibration.result.as_ref()?;
    let b = &cal.fit.bump_passes;
    if b.is_empty() {
        return None;
    }
    let pick = |held: bool| -> (Vec<f64>, Vec<f64>) {
        b.iter()
            .filter(|p| p.heldout == held)
            .map(|p| (p.awz_measured_mps2, p.awz_predicted_mps2))
            .unzip()
    };
    let (fx, fy) = pick(false);
    let (hx, hy) = pick(true);
    let all = b
        .iter()
        .flat_map(|p| [p.awz_measured_mps2, p.awz_predicted_mps2]);
    let (lo, hi) = all.fold((f64::INFINITY, 0.0f64), |(a, z), v| (a.min(v), z.max(v)));
    Some(Figure {
        id: "survey-bump-awz".into(),
        title: "bump passes: a_wz predicted vs measured".into(),
        x_label: "measured a_wz, m/s²".into(),
        y_label: "predicted a_wz, m/s²".into(),
        series: vec![
            Series::new("1:1", Style::Line, vec![lo, hi], vec![lo, hi], "#888888"),
            Series::new("fitted passes", Style::Points, fx, fy, "#1f77b4"),
            Series::new("held-out passes", Style::Points, hx, hy, "#d62728"),
        ],
        zones: Vec::new(),
    })
}

/// A bump pass's seat acceleration, measured vs simulated.
pub fn trace_figure(i: usize, t: &BumpTrace) -> Figure {
    let tag = if t.heldout { "held out" } else { "fitted" };
    Figure {
        id: format!("survey-bump-trace-{i}"),
        title: format!(
            "{} at {:.1} km/h ({tag}): seat acceleration",
            t.label, t.speed_kmh
        ),
        x_label: "time from window start, s".into(),
        y_label: "seat acceleration, m/s²".into(),
        series: vec![
            Series::new(
                "measured",
                Style::Line,
                t.t_s.clone(),
                t.measured_mps2.clone(),
                "#222222",
            ),
            Series::new(
                "simulated (calibrated)",
                Style::Line,
                t.t_s.clone(),
                t.simulated_mps2.clone(),
                "#d62728",
            ),
        ],
        zones: Vec::new(),
    }
}

/// Map of the crossings: local equirectangular projection about their mean
/// position, equal scale on both axes, points coloured by severity
/// (estimated, else rated), with a scale bar and a north arrow.
pub fn map_svg(r: &Survey, width_px: f64, height_px: f64) -> String {
    let pts: Vec<&CrossingReport> = r
        .crossings
        .iter()
        .filter(|c| c.lon_deg.is_finite() && c.lat_deg.is_finite())
        .collect();
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" id="survey-map" class="chart map" width="{width_px}" height="{height_px}" viewBox="0 0 {width_px} {height_px}" font-family="sans-serif" font-size="11">"#
    );
    let _ = write!(
        s,
        r##"<rect x="0" y="0" width="{width_px}" height="{height_px}" fill="#f7f7f2" stroke="#444"/>"##
    );
    if pts.is_empty() {
        s.push_str(r#"<text x="10" y="20">no crossing with coordinates</text></svg>"#);
        return s;
    }
    let n = pts.len() as f64;
    let lat0 = pts.iter().map(|c| c.lat_deg).sum::<f64>() / n;
    let lon0 = pts.iter().map(|c| c.lon_deg).sum::<f64>() / n;
    let r_m = 6_371_008.8;
    let en: Vec<(f64, f64)> = pts
        .iter()
        .map(|c| {
            (
                (c.lon_deg - lon0).to_radians() * lat0.to_radians().cos() * r_m,
                (c.lat_deg - lat0).to_radians() * r_m,
            )
        })
        .collect();
    let (e0, e1) = en.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.0), a.1.max(p.0))
    });
    let (n0, n1) = en.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
        (a.0.min(p.1), a.1.max(p.1))
    });
    let margin = 40.0;
    let span = ((e1 - e0) / (width_px - 2.0 * margin))
        .max((n1 - n0) / (height_px - 2.0 * margin))
        .max(1e-3);
    let (ec, nc) = (0.5 * (e0 + e1), 0.5 * (n0 + n1));
    let px = |e_m: f64| width_px / 2.0 + (e_m - ec) / span;
    let py = |n_m: f64| height_px / 2.0 - (n_m - nc) / span;
    for (c, (e, nn)) in pts.iter().zip(&en) {
        let sev = c
            .estimated_severity
            .map(|s| s.as_str())
            .or(c.rated_severity.map(|s| s.as_str()));
        let _ = write!(
            s,
            r##"<g class="crossing"><circle cx="{:.1}" cy="{:.1}" r="7" fill="{}" stroke="#222"><title>{}: severity {} (rated {}), k {}</title></circle><text x="{:.1}" y="{:.1}">{}</text></g>"##,
            px(*e),
            py(*nn),
            severity_color(sev),
            xml_escape(&c.name),
            sev.unwrap_or("-"),
            c.rated_severity.map(|s| s.as_str()).unwrap_or("unrated"),
            c.k.map_or("-".into(), |k| format!("{k:.2}")),
            px(*e) + 10.0,
            py(*nn) + 4.0,
            xml_escape(&c.id)
        );
    }
    // Scale bar: a round length near a quarter of the width.
    let target = 0.25 * width_px * span;
    let mag = 10f64.powf(target.log10().floor());
    let len = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .rfind(|l| *l <= target)
        .unwrap_or(mag);
    let (x0, y0) = (12.0, height_px - 14.0);
    let _ = write!(
        s,
        r##"<line x1="{x0}" x2="{:.1}" y1="{y0}" y2="{y0}" stroke="#222" stroke-width="3"/><text x="{x0}" y="{:.1}">{} m</text>"##,
        x0 + len / span,
        y0 - 6.0,
        len
    );
    let _ = write!(
        s,
        r##"<path d="M {0} 14 l -6 16 l 6 -4 l 6 4 z" fill="#222"/><text x="{0}" y="44" text-anchor="middle">N</text>"##,
        width_px - 20.0
    );
    for (i, (name, code)) in [
        ("L", Some("L")),
        ("M", Some("M")),
        ("H", Some("H")),
        ("unknown", None),
    ]
    .iter()
    .enumerate()
    {
        let y = 14.0 + 16.0 * i as f64;
        let _ = write!(
            s,
            r##"<circle cx="16" cy="{y}" r="5" fill="{}" stroke="#222"/><text x="26" y="{:.1}">{name}</text>"##,
            severity_color(*code),
            y + 4.0
        );
    }
    s.push_str("</svg>");
    s
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em;max-width:1100px;color:#222}
table{border-collapse:collapse;margin:.6em 0}td,th{border:1px solid #bbb;padding:2px 6px;font-size:13px;text-align:right}
th{background:#eee}td.l,th.l{text-align:left}.sev{color:#fff;font-weight:bold;text-align:center}
.partial{background:#fdecea;border:1px solid #d62728;padding:.5em}.complete{background:#eaf7ea;border:1px solid #2ca02c;padding:.5em}
section.crossing{border-top:1px solid #ccc;margin-top:1em}.charts{display:flex;flex-wrap:wrap;gap:12px;align-items:flex-start}
.note{color:#666;font-size:13px}#render-status{font-size:12px;color:#666}";

const HEAD_SCRIPT: &str = "window.__errors=[];window.onerror=function(m,s,l,c){window.__errors.push(String(m)+' at '+l+':'+c);var st=document.getElementById('render-status');if(st){st.setAttribute('data-errors',String(window.__errors.length));st.setAttribute('data-ok','0');st.appendChild(document.createTextNode(' script error: '+m));}};";

const TAIL_SCRIPT: &str = "(function(){var st=document.getElementById('render-status');var cs=document.querySelectorAll('svg.chart');var n=0;
for(var i=0;i<cs.length;i++){var svg=cs[i];var b=svg.getBBox();var marks=svg.querySelectorAll('circle,polyline,polygon,path').length;
var ok=b.width>0&&b.height>0&&marks>0;svg.setAttribute('data-rendered',ok?'1':'0');if(ok){n++;}}
var exp=Number(st.getAttribute('data-expected'));st.setAttribute('data-charts',String(cs.length));st.setAttribute('data-rendered',String(n));
st.setAttribute('data-errors',String(window.__errors.length));var good=n===cs.length&&cs.length===exp&&window.__errors.length===0;
st.setAttribute('data-ok',good?'1':'0');st.textContent='charts rendered: '+n+' of '+cs.length+(window.__errors.length?'; script errors: '+window.__errors.join('; '):'; no script error');})();";

fn esc(s: &str) -> String {
    xml_escape(s)
}

fn o(x: Option<f64>, d: usize) -> String {
    x.filter(|v| v.is_finite())
        .map_or("–".into(), |v| format!("{v:.d$}"))
}

fn sev_cell(s: Option<&str>) -> String {
    format!(
        r#"<td class="sev" style="background:{}">{}</td>"#,
        severity_color(s),
        s.unwrap_or("–")
    )
}

fn status_html(r: &Survey) -> String {
    let mut s = String::new();
    if r.complete {
        s += r#"<p class="complete"><b>Survey complete.</b> Every capture was read whole, every place driven, every severity class fitted.</p>"#;
    } else {
        s += r#"<div class="partial"><b>Partial survey</b> (exit code 3). Missing:<ul>"#;
        for m in &r.missing {
            let _ = write!(
                s,
                "<li>{} <b>{}</b>: {}</li>",
                esc(m.what.as_str()),
                esc(&m.which),
                esc(&m.why)
            );
        }
        s += "</ul></div>";
    }
    s
}

fn captures_html(r: &Survey) -> String {
    let mut s = String::from("<h2>Captures and passes</h2><table><tr><th class=l>capture</th><th>read</th><th>duration, s</th><th>passes</th><th>GPS latency, s (95 %)</th><th>GPS wander σ, m / τ, s</th><th class=l>error</th></tr>");
    for c in &r.captures {
        let (n, lat, wander) =
            c.summary
                .as_ref()
                .map_or((0, "–".to_string(), "–".to_string()), |m| {
                    let l = match (m.gps_latency_s.value, m.gps_latency_s.ci95) {
                        (Some(v), Some([a, b])) => format!("{v:.3} [{a:.3}, {b:.3}]"),
                        _ => "–".into(),
                    };
                    let w = m
                        .gps_wander
                        .map_or("–".into(), |w| format!("{:.2} / {:.0}", w.sd_m, w.tau_s));
                    (m.passes, l, w)
                });
        let _ = write!(
            s,
            "<tr><td class=l>{}</td><td>{}</td><td>{}</td><td>{n}</td><td>{lat}</td><td>{wander}</td><td class=l>{}</td></tr>",
            esc(&c.path),
            if c.read { "yes" } else { "<b>no</b>" },
            o(c.duration_s, 1),
            esc(c.error.as_deref().unwrap_or(""))
        );
    }
    s += "</table>";
    s += &damage_html(r);
    let ok = r.passes.iter().filter(|p| p.status.is_ok()).count();
    let _ = write!(
        s,
        "<p>{} passes: {ok} accepted, {} rejected",
        r.passes.len(),
        r.rejected.len()
    );
    for (why, n) in &r.rejected_by_reason {
        let _ = write!(s, "; {} {n}", esc(why));
    }
    s += ".";
    if !r.never_driven.is_empty() {
        let _ = write!(
            s,
            " Never driven: <b>{}</b>.",
            esc(&r.never_driven.join(", "))
        );
        let near: Vec<String> = r
            .unreached
            .iter()
            .filter_map(|u| Some(format!("{} {:.0} m", u.place_id, u.closest_m?)))
            .collect();
        if !near.is_empty() {
            let _ = write!(s, " Closest approach: {}.", esc(&near.join(", ")));
        }
    }
    s += "</p>";
    s
}

/// Per damaged capture: one line of totals and the ledger's entries.
fn damage_html(r: &Survey) -> String {
    let mut s = String::new();
    for c in &r.captures {
        let Some(m) = c.summary.as_ref().filter(|m| !m.damage.is_empty()) else {
            continue;
        };
        let _ = write!(
            s,
            "<p class=damage><b>Damaged input</b> {}: {}; {} passes flagged damaged_input.</p><ul class=damage>",
            esc(&c.path),
            esc(&m.damage_phrase()),
            m.passes_damaged_input
        );
        for e in &m.damage {
            let _ = write!(s, "<li>{}</li>", esc(&e.human()));
        }
        s += "</ul>";
    }
    s
}

fn summary_table(r: &Survey) -> String {
    let mut s = String::from("<h2>Crossings</h2><table><tr><th class=l>id</th><th class=l>name</th><th>tracks</th><th>rated</th><th>estimated</th><th>k [95 %]</th><th>panel step, mm: start / end [95 %]</th><th>step's share of a_wz at 30 km/h</th><th>passes used / rejected</th>");
    for v in MODEL_SPEEDS_KMH {
        let _ = write!(s, "<th>a_wz {v:.0} km/h</th>");
    }
    s += "<th>advisory km/h: fairly unc.</th><th>a little unc.</th><th>priority</th></tr>";
    for c in &r.crossings {
        let k = match (c.k, c.k_ci95) {
            (Some(k), Some([a, b])) => format!("{k:.2} [{a:.2}, {b:.2}]"),
            (Some(k), None) => format!("{k:.2}"),
            _ => "–".into(),
        };
        let step = c.panel.as_ref().map_or("–".into(), |p| {
            let mm = |v: f64| format!("{:+.0}", v * 1e3);
            format!(
                "{} [{}, {}] / {} [{}, {}] (edges {:.2} m out)",
                mm(p.start_m),
                mm(p.start_ci95_m[0]),
                mm(p.start_ci95_m[1]),
                mm(p.end_m),
                mm(p.end_ci95_m[0]),
                mm(p.end_ci95_m[1]),
                p.edge_m
            )
        });
        let share = c
            .step_share_30_kmh
            .map_or("–".into(), |v| format!("{:.0} %", v * 100.0));
        let _ = write!(
            s,
            "<tr><td class=l><a href=\"#crossing-{0}\">{0}</a></td><td class=l>{1}</td><td>{2}</td>{3}{4}<td>{k}</td><td>{step}</td><td>{share}</td><td>{5} / {6}</td>",
            esc(&c.id),
            esc(&c.name),
            c.tracks,
            sev_cell(c.rated_severity.map(|s| s.as_str())),
            sev_cell(c.estimated_severity.map(|s| s.as_str())),
            c.passes_used,
            c.passes_rejected
        );
        for v in MODEL_SPEEDS_KMH {
            match c.model.iter().find(|m| m.speed_kmh == v) {
                Some(m) => {
                    let _ = write!(
                        s,
                        r#"<td style="background:{}40" title="{}">{:.2} ± {:.2}</td>"#,
                        comfort_color(label_of(m.comfort_class)),
                        esc(label_of(m.comfort_class)),
                        m.awz_mean_mps2,
                        m.awz_sd_mps2
                    );
                }
                None => s += "<td>–</td>",
            }
        }
        let _ = write!(
            s,
            "<td><b>{}</b></td><td><b>{}</b></td><td>{}</td></tr>",
            o(c.advisory_kmh.fairly_uncomfortable_kmh, 0),
            o(c.advisory_kmh.a_little_uncomfortable_kmh, 0),
            c.priority_rank
        );
    }
    s += "</table><p class=note>a_wz: the calibrated model's mean ± SD (m/s²), cell colour its comfort class. Advisory: the highest speed keeping a pass 'fairly uncomfortable' (a_wz < 0.9) or 'a little uncomfortable' (< 0.565 m/s²) or better, from the calibrated model's mean (k and the panel's steps; the measured passes are shown against it in the charts below); – : not even at 10 km/h; 50: at least 50. Panel step: the panel's level against the road at the edge met first along the road bearing (start) and at the other (end), + raised, − settled, with its 95 % interval and where the panel's edges lie outside the outer rails; share: 1 − a_wz(flush) / a_wz(with the steps) at 30 km/h, the rest is the surface's (rules at the end).</p>";
    s
}

fn priority_html(r: &Survey) -> String {
    let mut s = String::from("<h2>Maintenance priority</h2><ol>");
    for p in &r.priority {
        let _ = write!(
            s,
            "<li><b>{}</b>: advisory {} km/h (fairly unc.), {} km/h (a little unc.); a_wz at 30 km/h {} m/s²</li>",
            esc(&p.id),
            o(p.advisory_fairly_kmh, 0),
            o(p.advisory_a_little_kmh, 0),
            o(p.awz_at_30_kmh_mps2, 3)
        );
    }
    let _ = write!(
        s,
        "</ol><p class=note>Rule: {}.</p>",
        esc(&r.rules.priority)
    );
    s
}

fn crossing_html(c: &CrossingReport) -> String {
    let mut s = format!(
        "<section class=crossing id=\"crossing-{0}\"><h3>{0}: {1}</h3><p>{2} track(s); rated {3}, estimated {4}; k {5} ({6}); ISO 8608 class {7}; {8} passes used, {9} rejected; advisory {10} km/h (fairly unc. or better), {11} km/h (a little unc. or better); panel {13}; priority {12}.</p>",
        esc(&c.id),
        esc(&c.name),
        c.tracks,
        c.rated_severity.map(|s| s.as_str()).unwrap_or("unrated"),
        c.estimated_severity.map(|s| s.as_str()).unwrap_or("–"),
        match (c.k, c.k_ci95) {
            (Some(k), Some([a, b])) => format!("{k:.3} [{a:.3}, {b:.3}]"),
            _ => "–".into(),
        },
        {
            let method = c.k_method.map_or(String::new(), |m| {
                format!(", from its {}", match m {
                    crate::calibrate::surface_k::KMethod::Spectrum => "spectrum",
                    crate::calibrate::surface_k::KMethod::Awz => "a_wz",
                })
            });
            let model = match (c.k_model, c.k) {
                (Some(m), Some(k)) if (m - k).abs() > 5e-4 => {
                    format!("; the model rides it as measured at k {m:.3}")
                }
                _ => String::new(),
            };
            esc(&format!("{}{method}{model}", c.k_source.as_str()))
        },
        c.iso_class.as_deref().unwrap_or("–"),
        c.passes_used,
        c.passes_rejected,
        o(c.advisory_kmh.fairly_uncomfortable_kmh, 1),
        o(c.advisory_kmh.a_little_uncomfortable_kmh, 1),
        c.priority_rank,
        match (&c.panel, c.step_share_30_kmh) {
            (Some(p), share) => format!(
                "{:+.1} mm [{:+.1}, {:+.1}] at the edge met first along the road bearing, {:+.1} mm [{:+.1}, {:+.1}] at the other, edges {:.2} m outside the outer rails; the steps cause {} of the model's a_wz at 30 km/h",
                p.start_m * 1e3,
                p.start_ci95_m[0] * 1e3,
                p.start_ci95_m[1] * 1e3,
                p.end_m * 1e3,
                p.end_ci95_m[0] * 1e3,
                p.end_ci95_m[1] * 1e3,
                p.edge_m,
                share.map_or("–".into(), |v| format!("{:.0} %", v * 100.0))
            ),
            (None, _) => "not fitted".into(),
        },
    );
    for n in &c.notes {
        let _ = write!(s, "<p class=note>{}</p>", esc(n));
    }
    s += "<div class=charts>";
    s += &crossing_figure(c).to_svg(620.0, 330.0);
    s += "<table><tr><th>km/h</th><th>model a_wz</th><th class=l>comfort (model)</th><th>measured mean (n)</th><th class=l>comfort (measured)</th></tr>";
    for v in MODEL_SPEEDS_KMH {
        let m = c.model.iter().find(|m| m.speed_kmh == v);
        let g = c.awz_by_speed.iter().find(|g| g.nominal_kmh == v);
        let _ =
            write!(
            s,
            "<tr><td>{v:.0}</td><td>{}</td><td class=l>{}</td><td>{}</td><td class=l>{}</td></tr>",
            m.map_or("–".into(), |m| format!("{:.3} ± {:.3}", m.awz_mean_mps2, m.awz_sd_mps2)),
            m.map_or("–".into(), |m| esc(label_of(m.comfort_class))),
            g.map_or("–".into(), |g| format!("{:.3} ({})", g.awz_mean_mps2, g.passes)),
            g.map_or("–".into(), |g| esc(label_of(g.comfort_class)))
        );
    }
    s += "</table></div></section>";
    s
}

fn calibration_html(r: &Survey) -> String {
    let mut s = String::from("<h2>Calibration</h2>");
    let Some(cal) = &r.calibration.result else {
        let _ = write!(
            s,
            "<p class=partial>No calibration: {}</p>",
            esc(r.calibration.error.as_deref().unwrap_or("not fitted"))
        );
        return s;
    };
    let _ = write!(
        s,
        "<p>Source: {}. Vehicle fit on {} bump passes, {} held out; R² of a_wz {} (held out {}); seat NRMSE {}.</p>",
        esc(r.calibration.file.as_deref().unwrap_or("fitted to this day's bump passes")),
        cal.fit.passes_fit,
        cal.fit.passes_heldout,
        o(cal.fit.r2_awz, 4),
        o(cal.fit.r2_awz_heldout, 4),
        o(cal.fit.nrmse_seat, 3)
    );
    s += "<table><tr><th class=l>parameter</th><th>value</th><th>95 %</th><th>free</th></tr>";
    for (name, e) in &cal.vehicle {
        let _ = write!(
            s,
            "<tr><td class=l>{}</td><td>{:.1}</td><td>[{:.1}, {:.1}]</td><td>{}</td></tr>",
            esc(name),
            e.value,
            e.ci95[0],
            e.ci95[1],
            if e.free {
                "yes"
            } else if cal.fit.held.contains(name) {
                "held at its start (the passes do not tell it from it)"
            } else {
                "fixed"
            }
        );
    }
    s += "</table><table><tr><th>class</th><th>k</th><th>95 %</th><th>passes</th></tr>";
    for (c, k) in &cal.roughness {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{:.3}</td><td>[{:.3}, {:.3}]</td><td>{}</td></tr>",
            esc(c.as_str()),
            k.k,
            k.ci95[0],
            k.ci95[1],
            k.passes
        );
    }
    s += "</table>";
    for n in &cal.not_fitted {
        let _ = write!(s, "<p class=note>{}</p>", esc(n));
    }
    s += "<div class=charts>";
    if let Some(f) = bump_scatter(r) {
        s += &f.to_svg(460.0, 330.0);
    }
    for (i, t) in r.bump_traces.iter().enumerate() {
        s += &trace_figure(i, t).to_svg(540.0, 300.0);
    }
    s += "</div>";
    s
}

fn diagnosis_html(r: &Survey) -> String {
    let mut s = String::from("<h2>Diagnosis</h2>");
    let Some(d) = &r.diagnosis.result else {
        let _ = write!(
            s,
            "<p class=note>{}</p>",
            esc(r
                .diagnosis
                .reason
                .as_deref()
                .unwrap_or("diagnosis not available"))
        );
        return s;
    };
    let _ = write!(s, "<p>Cause: <b>{}</b>", esc(d.cause_name()));
    if let Some(p) = &d.parameter {
        let _ = write!(
            s,
            "; {} = {:.4} [{:.4}, {:.4}]",
            esc(&p.name),
            p.value,
            p.ci95[0],
            p.ci95[1]
        );
    }
    let _ = write!(s, "; judged on {} held-out passes.</p>", d.heldout_passes);
    if d.causes.len() > 1 || !d.dropped.is_empty() {
        s += "<table><tr><th>step</th><th class=l>cause added</th><th>parameter</th><th>held-out gain against the model before</th><th>p</th></tr>";
        for (n, c) in d.causes.iter().enumerate() {
            let par = c.parameter.as_ref().map_or(String::new(), |p| {
                format!(
                    "{} = {:.4} [{:.4}, {:.4}]",
                    p.name, p.value, p.ci95[0], p.ci95[1]
                )
            });
            let _ = write!(
                s,
                "<tr><td>{}</td><td class=l>{}</td><td>{}</td><td>{:.3}</td><td>{:.2e}</td></tr>",
                n + 1,
                esc(c.cause.as_str()),
                esc(&par),
                c.heldout_gain,
                c.significance
            );
        }
        s += "</table>";
        for c in &d.dropped {
            let _ = write!(
                s,
                "<p class=note>dropped {}: {}</p>",
                esc(c.cause.as_str()),
                esc(&c.reason)
            );
        }
    }
    s += "<ul>";
    for e in &d.evidence {
        let _ = write!(s, "<li>{}</li>", esc(e));
    }
    s += "</ul><table><tr><th class=l>cause</th><th>held-out gain</th><th>p</th><th>selected</th><th class=l>note</th></tr>";
    for c in &d.candidates {
        let _ = write!(
            s,
            "<tr><td class=l>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=l>{}</td></tr>",
            esc(c.cause.as_str()),
            o(c.heldout_gain, 3),
            o(c.significance, 4),
            if c.selected { "yes" } else { "" },
            esc(c.note.as_deref().unwrap_or(""))
        );
    }
    s += "</table>";
    for g in &d.gain {
        let _ = write!(
            s,
            "<p>{}: base {:.4}, extended {:.4} ({:+.1} %)</p>",
            esc(&g.metric),
            g.base,
            g.extended,
            -100.0 * g.relative
        );
    }
    s += "<div class=charts>";
    for f in &d.figures {
        s += &f.to_svg(540.0, 320.0);
    }
    s += "</div>";
    for n in &d.notes {
        let _ = write!(s, "<p class=note>{}</p>", esc(n));
    }
    s
}

/// Number of charts [`render`] draws (each an `svg.chart`).
pub fn chart_count(r: &Survey) -> usize {
    let diag = r.diagnosis.result.as_ref().map_or(0, |d| d.figures.len());
    1 + r.crossings.len() + usize::from(bump_scatter(r).is_some()) + r.bump_traces.len() + diag
}

/// The whole page.
pub fn render(r: &Survey) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>crossride survey: {}</title><style>{STYLE}</style><script>{HEAD_SCRIPT}</script></head><body>",
        esc(&r.catalog)
    );
    let _ = write!(
        s,
        "<h1>crossride survey</h1><p>Catalogue {}; {}.</p>",
        esc(&r.catalog),
        esc(&r.format)
    );
    s += &status_html(r);
    s += &captures_html(r);
    s += &summary_table(r);
    s += "<div class=charts><div style=\"width:430px\"><h2>Map</h2>";
    s += &map_svg(r, 420.0, 330.0);
    s += "<p class=note>Crossings at their catalogue coordinates (local equirectangular projection, north up), coloured by estimated severity (rated where none was estimated).</p></div><div style=\"flex:1;min-width:320px\">";
    s += &priority_html(r);
    s += "</div></div>";
    s += "<h2>a_wz by speed, per crossing</h2><p class=note>Zones: the ISO 2631-1 comfort classes with the paper's crisp bounds (0.315, 0.565, 0.9, 1.425, 2.25 m/s²), as in the paper's Figures 12 and 13. Band: the calibrated model's mean ± SD over random ISO 8608 roads of the crossing's k; light lines: the mean at the ends of k's 95 % interval; dots: the measured passes.</p>";
    for c in &r.crossings {
        s += &crossing_html(c);
    }
    s += &calibration_html(r);
    s += &diagnosis_html(r);
    let _ = write!(
        s,
        "<h2>Rules</h2><ul><li>Speed groups: {}</li><li>Model: {}</li><li>Advisory: {}</li><li>Priority: {}</li></ul>",
        esc(&r.rules.speed_groups),
        esc(&r.rules.model),
        esc(&r.rules.advisory),
        esc(&r.rules.priority)
    );
    let _ = writeln!(
        s,
        "<p id=\"render-status\" data-expected=\"{}\" data-ok=\"0\">charts not checked (no script)</p><script>{TAIL_SCRIPT}</script></body></html>",
        chart_count(r)
    );
    s
}
