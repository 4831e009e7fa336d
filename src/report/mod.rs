//! report: what the survey writes (JSON with its schema, CSV, GeoJSON, HTML
//! with SVG charts). [`figure`] holds the chart type every stage draws with.

pub mod figure;
