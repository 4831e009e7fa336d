//! [`Figure`]: a chart as data (series of points, lines, shaded bands and
//! labelled horizontal zones), and [`Figure::to_svg`], which draws it as one
//! self-contained SVG element with no script and no external resource.
//!
//! Stages that want a plot (diagnose's residuals, the survey's a_wz vs speed)
//! build a `Figure`; the report decides where it goes. Keeping the chart as
//! data lets the JSON carry it and the tests check it without a browser.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Style {
    /// A polyline through the points in order.
    Line,
    /// A dot per point.
    Points,
    /// A shaded band between `y_lo` and `y` (both given per x).
    Band,
}

/// One series.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// How it is drawn.
    pub style: Style,
    /// x values.
    pub x: Vec<f64>,
    /// y values (the band's upper edge for [`Style::Band`]).
    pub y: Vec<f64>,
    /// The band's lower edge ([`Style::Band`] only; empty otherwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub y_lo: Vec<f64>,
    /// CSS colour, e.g. `#1f77b4`.
    pub color: String,
}

/// A horizontal zone behind the data (e.g. a comfort class between two a_wz).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Zone {
    /// Label written at the zone's right edge.
    pub label: String,
    /// Lower y.
    pub y_lo: f64,
    /// Upper y.
    pub y_hi: f64,
    /// CSS colour (drawn translucent).
    pub color: String,
}

/// A chart as data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// A stable identifier (used as the SVG element's id).
    pub id: String,
    /// Title above the plot.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The data.
    pub series: Vec<Series>,
    /// Zones behind the data.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub zones: Vec<Zone>,
}

impl Series {
    /// A series of `style` from paired values.
    pub fn new(label: &str, style: Style, x: Vec<f64>, y: Vec<f64>, color: &str) -> Series {
        Series {
            label: label.into(),
            style,
            x,
            y,
            y_lo: Vec::new(),
            color: color.into(),
        }
    }
}

/// Escape text for XML.
pub fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// A "nice" tick step (1, 2 or 5 × 10^n) giving about `target` ticks.
fn tick_step(span: f64, target: f64) -> f64 {
    let raw = span / target;
    let mag = 10f64.powf(raw.log10().floor());
    let r = raw / mag;
    let m = if r < 1.5 {
        1.0
    } else if r < 3.5 {
        2.0
    } else if r < 7.5 {
        5.0
    } else {
        10.0
    };
    m * mag
}

fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        let pad = 0.04 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    }
}

impl Figure {
    /// The data's x and y ranges (zones count for y only where data exist).
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let xs = self.series.iter().flat_map(|s| s.x.iter().copied());
        let ys = self
            .series
            .iter()
            .flat_map(|s| s.y.iter().chain(&s.y_lo).copied());
        let x = finite_range(xs).unwrap_or((0.0, 1.0));
        let y = finite_range(ys).unwrap_or((0.0, 1.0));
        (padded(x.0, x.1), padded(y.0, y.1))
    }

    /// Draw as an SVG element `width_px` × `height_px`.
    pub fn to_svg(&self, width_px: f64, height_px: f64) -> String {
        let ((x0, x1), (y0, y1)) = self.ranges();
        let (ml, mr, mt, mb) = (62.0, 110.0, 28.0, 44.0);
        let (pw, ph) = (width_px - ml - mr, height_px - mt - mb);
        let sx = |x: f64| ml + (x - x0) / (x1 - x0) * pw;
        let sy = |y: f64| mt + (1.0 - (y - y0) / (y1 - y0)) * ph;
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" id="{}" class="chart" width="{width_px}" height="{height_px}" viewBox="0 0 {width_px} {height_px}" font-family="sans-serif" font-size="11">"#,
            xml_escape(&self.id)
        );
        let _ = write!(
            s,
            r#"<text x="{}" y="16" font-size="13" font-weight="bold">{}</text>"#,
            ml,
            xml_escape(&self.title)
        );
        let _ = write!(
            s,
            r#"<defs><clipPath id="{}-clip"><rect x="{ml}" y="{mt}" width="{pw}" height="{ph}"/></clipPath></defs>"#,
            xml_escape(&self.id)
        );
        for z in &self.zones {
            let (a, b) = (z.y_lo.max(y0), z.y_hi.min(y1));
            if b <= a {
                continue;
            }
            let _ = write!(
                s,
                r#"<rect class="zone" x="{ml:.1}" y="{:.1}" width="{pw:.1}" height="{:.1}" fill="{}" fill-opacity="0.18"/><text x="{:.1}" y="{:.1}" fill="{}">{}</text>"#,
                sy(b),
                sy(a) - sy(b),
                xml_escape(&z.color),
                ml + pw + 4.0,
                0.5 * (sy(a) + sy(b)) + 4.0,
                xml_escape(&z.color),
                xml_escape(&z.label)
            );
        }
        self.axes(&mut s, (x0, x1, y0, y1), (ml, mt, pw, ph));
        let _ = write!(s, r#"<g clip-path="url(#{}-clip)">"#, xml_escape(&self.id));
        for ser in &self.series {
            draw_series(&mut s, ser, &sx, &sy);
        }
        s.push_str("</g>");
        for (i, ser) in self.series.iter().enumerate() {
            let y = mt + 14.0 * i as f64 + 8.0;
            let _ = write!(
                s,
                r#"<rect x="{:.1}" y="{:.1}" width="10" height="10" fill="{}"/><text x="{:.1}" y="{:.1}">{}</text>"#,
                ml + 8.0,
                y,
                xml_escape(&ser.color),
                ml + 22.0,
                y + 9.0,
                xml_escape(&ser.label)
            );
        }
        s.push_str("</svg>");
        s
    }

    fn axes(
        &self,
        s: &mut String,
        (x0, x1, y0, y1): (f64, f64, f64, f64),
        frame: (f64, f64, f64, f64),
    ) {
        let (ml, mt, pw, ph) = frame;
        let sx = |x: f64| ml + (x - x0) / (x1 - x0) * pw;
        let sy = |y: f64| mt + (1.0 - (y - y0) / (y1 - y0)) * ph;
        let _ = write!(
            s,
            r##"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>"##
        );
        let step = tick_step(x1 - x0, 6.0);
        let mut t = (x0 / step).ceil() * step;
        while t <= x1 {
            let _ = write!(
                s,
                r##"<line x1="{0:.1}" x2="{0:.1}" y1="{1:.1}" y2="{2:.1}" stroke="#444"/><text x="{0:.1}" y="{3:.1}" text-anchor="middle">{4}</text>"##,
                sx(t),
                mt + ph,
                mt + ph + 4.0,
                mt + ph + 16.0,
                tick_label(t, step)
            );
            t += step;
        }
        let step = tick_step(y1 - y0, 5.0);
        let mut t = (y0 / step).ceil() * step;
        while t <= y1 {
            let _ = write!(
                s,
                r##"<line x1="{0:.1}" x2="{1:.1}" y1="{2:.1}" y2="{2:.1}" stroke="#444"/><text x="{3:.1}" y="{4:.1}" text-anchor="end">{5}</text>"##,
                ml - 4.0,
                ml,
                sy(t),
                ml - 6.0,
                sy(t) + 4.0,
                tick_label(t, step)
            );
            t += step;
        }
        let _ = write!(
            s,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            ml + pw / 2.0,
            mt + ph + 34.0,
            xml_escape(&self.x_label)
        );
        let _ = write!(
            s,
            r#"<text transform="translate(14 {:.1}) rotate(-90)" text-anchor="middle">{}</text>"#,
            mt + ph / 2.0,
            xml_escape(&self.y_label)
        );
    }
}

fn tick_label(t: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let t = if t.abs() < step * 1e-9 { 0.0 } else { t };
    format!("{t:.decimals$}")
}

fn draw_series(s: &mut String, ser: &Series, sx: &dyn Fn(f64) -> f64, sy: &dyn Fn(f64) -> f64) {
    let pts: Vec<(f64, f64)> = ser
        .x
        .iter()
        .zip(&ser.y)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(&x, &y)| (sx(x), sy(y)))
        .collect();
    let color = xml_escape(&ser.color);
    let class = format!("series series-{}", style_name(ser.style));
    match ser.style {
        Style::Line => {
            let d: Vec<String> = pts.iter().map(|(x, y)| format!("{x:.1},{y:.1}")).collect();
            let _ = write!(
                s,
                r#"<polyline class="{class}" points="{}" fill="none" stroke="{color}" stroke-width="1.5"/>"#,
                d.join(" ")
            );
        }
        Style::Points => {
            let _ = write!(s, r#"<g class="{class}" fill="{color}">"#);
            for (x, y) in &pts {
                let _ = write!(s, r#"<circle cx="{x:.1}" cy="{y:.1}" r="3"/>"#);
            }
            s.push_str("</g>");
        }
        Style::Band => {
            let lo: Vec<(f64, f64)> = ser
                .x
                .iter()
                .zip(&ser.y_lo)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| (sx(x), sy(y)))
                .collect();
            let d: Vec<String> = pts
                .iter()
                .chain(lo.iter().rev())
                .map(|(x, y)| format!("{x:.1},{y:.1}"))
                .collect();
            let _ = write!(
                s,
                r#"<polygon class="{class}" points="{}" fill="{color}" fill-opacity="0.3" stroke="none"/>"#,
                d.join(" ")
            );
        }
    }
}

fn style_name(s: Style) -> &'static str {
    match s {
        Style::Line => "line",
        Style::Points => "points",
        Style::Band => "band",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig() -> Figure {
        Figure {
            id: "f<1>".into(),
            title: "a & b".into(),
            x_label: "speed, km/h".into(),
            y_label: "a_wz, m/s²".into(),
            series: vec![
                Series::new(
                    "points",
                    Style::Points,
                    vec![10.0, 20.0, 30.0],
                    vec![0.5, 1.0, f64::NAN],
                    "#123456",
                ),
                Series::new(
                    "line",
                    Style::Line,
                    vec![10.0, 50.0],
                    vec![0.4, 2.0],
                    "#654321",
                ),
            ],
            zones: vec![Zone {
                label: "not uncomfortable".into(),
                y_lo: 0.0,
                y_hi: 0.315,
                color: "#2ca02c".into(),
            }],
        }
    }

    #[test]
    fn draws_every_finite_point_and_escapes_text() {
        let svg = fig().to_svg(600.0, 300.0);
        assert_eq!(
            svg.matches("<circle").count(),
            2,
            "the NaN point is left out"
        );
        assert_eq!(svg.matches("<polyline").count(), 1);
        assert!(svg.contains("a &amp; b") && svg.contains("f&lt;1&gt;"));
        assert!(!svg.contains("NaN"));
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>"));
    }

    #[test]
    fn points_land_inside_the_plot_frame() {
        let svg = fig().to_svg(600.0, 300.0);
        for c in svg.split("<circle").skip(1) {
            let num = |key: &str| -> f64 {
                let a = c.find(key).unwrap() + key.len();
                let b = a + c[a..].find('"').unwrap();
                c[a..b].parse().unwrap()
            };
            let (x, y) = (num("cx=\""), num("cy=\""));
            assert!((62.0..=490.0).contains(&x), "x {x}");
            assert!((28.0..=256.0).contains(&y), "y {y}");
        }
    }

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(tick_step(47.0, 6.0), 10.0);
        assert_eq!(tick_step(0.9, 5.0), 0.2);
        assert_eq!(tick_label(0.30000000000000004, 0.1), "0.3");
    }
}
