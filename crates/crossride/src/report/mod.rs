//! report: a [`crate::survey::Survey`] turned into files: [`files`] writes
//! `report.json` (with its schema), the CSVs and the GeoJSON; [`html`] the
//! self-contained `report.html` with its SVG charts. It computes nothing:
//! every figure it shows is in the survey.
pub mod files;
pub mod html;
