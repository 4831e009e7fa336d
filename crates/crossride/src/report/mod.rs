//! report: what the survey writes (JSON with its schema, CSV, GeoJSON, HTML
//! with SVG charts). [`figure`] holds the chart type every stage draws with;
//! [`survey`] the report as data ([`survey::SurveyReport`]) and the
//! per-crossing computations; [`files`] writes `report.json`, the CSVs and
//! the GeoJSON; [`html`] the self-contained `report.html`.
pub mod figure;
pub mod files;
pub mod html;
pub mod survey;
