//! The main job as one library call: [`run`] reads a field day's captures,
//! finds every pass, calibrates (or refits a given calibration's k), models
//! every crossing, diagnoses the model, and decides whether the survey is
//! complete. Every front end (the CLI, and in time a live recorder and the
//! Python package) calls it and only writes or shows what it returns
//! ([`crate::report`] turns a [`Survey`] into files).
//!
//! | item | what |
//! | --- | --- |
//! | [`record`] | [`Survey`], what `report.json` holds, and its parts |
//! | [`crossings`] | per crossing: measured a_wz by speed, the model curve, the advisory, the ranking |
//! | [`traces`] | bump passes measured against simulated |
//! | [`completeness`] | rejected passes, places never driven, what is [`Missing`] |
//! | [`extract`] | the map step: a capture's passes and the stretches of record they need, as a file |
//!
//! [`run`] is the map step over every capture and the reduce step in one
//! process; [`run_from_extracts`] is the reduce step alone, over extracts
//! the map step wrote anywhere. The two give the same survey.

pub mod completeness;
pub mod crossings;
pub mod extract;
pub mod record;
pub mod traces;

pub use crossings::{ModelConfig, MODEL_SPEEDS_KMH};
pub use record::{
    BumpTrace, CalibrationEntry, CalibrationOrigin, CaptureEntry, CrossingReport, DiagnosisEntry,
    KSource, Missing, MissingKind, Survey, FORMAT,
};

use crate::calibrate::calibration::{calibrate, CalibrateConfig, Calibration, CaptureData};
use crate::calibrate::roughness_stage::{refit_roughness, RefitConfig};
use crate::calibrate::CalibrateError;
use crate::capture::Capture;
use crate::diagnose::{diagnose, DiagnoseConfig};
use crate::places::{
    unreached, CaptureSummary, Catalog, CatalogError, PassConfig, PassRecord, PlaceType,
};
use crate::vehicle::extended::Extension;
use std::collections::BTreeMap;
use std::time::Instant;

/// Where the vehicle and the roughness come from.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationSource {
    /// Fitted to the day's passes with [`SurveyConfig::calibrate`].
    Fit,
    /// A `calibration.json` from an earlier day: its vehicle is kept and its
    /// k refitted to the day's crossing passes.
    File {
        /// The file.
        path: String,
        /// A model extension replacing the file's.
        model: Option<Extension>,
    },
}

/// What to survey and how.
#[derive(Clone, Debug, PartialEq)]
pub struct SurveyConfig {
    /// Captures: `.mcap` files, `NAME.accel.csv` paths or `NAME` stems.
    pub captures: Vec<String>,
    /// The GeoJSON catalogue of crossings and bumps.
    pub catalog: String,
    /// Where the calibration comes from.
    pub calibration: CalibrationSource,
    /// The crossings' model curves.
    pub model: ModelConfig,
    /// The calibration (when fitted; its runs and seed also refit a file's k).
    pub calibrate: CalibrateConfig,
    /// The diagnosis.
    pub diagnose: DiagnoseConfig,
    /// How captures in other formats are read (a GPS source to pair, a
    /// bag's topics, where a phone sat).
    pub read: crate::capture::ReadOptions,
}

/// The stages of a survey, in the order they run; each is timed in
/// [`Survey::timings_s`] under [`Stage::as_str`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stage {
    /// Reading every capture and finding its passes (the map step); for
    /// the reduce alone, reading the extracts.
    ReadAndPasses,
    /// Fitting the calibration, or refitting a given one's k.
    Calibration,
    /// The model curve of every crossing.
    CrossingModels,
    /// Bump passes re-simulated for the report.
    BumpTraces,
    /// The diagnosis.
    Diagnosis,
    /// Putting the survey together and judging its completeness.
    Assembly,
}

impl Stage {
    /// The stage's key in `timings_s`.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::ReadAndPasses => "read_and_passes",
            Stage::Calibration => "calibration",
            Stage::CrossingModels => "crossing_models",
            Stage::BumpTraces => "bump_traces",
            Stage::Diagnosis => "diagnosis",
            Stage::Assembly => "assembly",
        }
    }
}

/// What a front end shows while a survey runs. Every method has an empty
/// default, so a front end implements only what it draws.
pub trait Progress {
    /// `stage` begins: `items` it will count through ([`Progress::item`]),
    /// or `None` for one step; `what` says what it does.
    fn begin(&mut self, _stage: Stage, _items: Option<usize>, _what: &str) {}
    /// The current stage is at `what`; `done` says whether that item is
    /// finished (a counted stage advances) or just started.
    fn item(&mut self, _what: &str, _done: bool) {}
    /// `stage` ended after `elapsed_s` seconds of wall clock.
    fn end(&mut self, _stage: Stage, _elapsed_s: f64) {}
}

/// Shows nothing.
pub struct NoProgress;

impl Progress for NoProgress {}

/// A survey that could not start.
#[derive(Debug, thiserror::Error)]
pub enum SurveyError {
    /// The catalogue could not be read.
    #[error(transparent)]
    Catalog(#[from] CatalogError),
    /// The calibration file could not be read.
    #[error(transparent)]
    Calibration(#[from] CalibrateError),
    /// A pass extract could not be read, or was made with another catalogue.
    #[error(transparent)]
    Extract(#[from] extract::ExtractError),
}

/// Times the stages and tells the front end.
struct Stages<'a> {
    progress: &'a mut dyn Progress,
    current: Option<(Stage, Instant)>,
    timings_s: BTreeMap<String, f64>,
}

impl Stages<'_> {
    fn begin(&mut self, stage: Stage, items: Option<usize>, what: &str) {
        self.end();
        self.progress.begin(stage, items, what);
        self.current = Some((stage, Instant::now()));
    }

    fn end(&mut self) {
        if let Some((stage, t0)) = self.current.take() {
            let s = t0.elapsed().as_secs_f64();
            self.timings_s.insert(stage.as_str().into(), s);
            self.progress.end(stage, s);
        }
    }
}

/// The pass analysis every front end runs: the defaults, and the paper's
/// seat (Table 2) for the seat figures of a floor-only capture (before any
/// calibration: the bump fit needs the passes first).
pub fn pass_config() -> PassConfig {
    PassConfig {
        seat_model: Some(crate::vehicle::QuarterCarParams::default().seat_model()),
        ..PassConfig::default()
    }
}

fn duration_s(c: &Capture) -> Option<f64> {
    (c.meta.sample_rate_hz > 0.0).then(|| c.samples() as f64 / c.meta.sample_rate_hz)
}

/// A capture read, with its passes and summary.
type Analysed = (Capture, Vec<PassRecord>, CaptureSummary);

/// The map step over every capture, in order (an unreadable one is an
/// extract with its error).
fn map_all(
    paths: &[String],
    cfg_read: &crate::capture::ReadOptions,
    catalog: &Catalog,
    catalog_crc32: u32,
    stages: &mut Stages,
) -> Vec<extract::PassExtract> {
    paths
        .iter()
        .map(|path| {
            stages.progress.item(&format!("reading {path}"), false);
            let x = extract::map(path, cfg_read, catalog, catalog_crc32);
            stages.progress.item(path, true);
            x
        })
        .collect()
}

/// The extracts as the reduce uses them: the readable captures' records
/// with their passes and summaries, and every capture's entry.
fn unpack(extracts: Vec<extract::PassExtract>) -> (Vec<Analysed>, Vec<CaptureEntry>) {
    let mut caps = Vec::new();
    let mut entries = Vec::new();
    for x in extracts {
        if let (Some(record), Some(summary)) = (x.record, x.entry.summary.clone()) {
            let summary = CaptureSummary {
                closest_m: x.closest_m,
                ..summary
            };
            caps.push((record, x.passes, summary));
        }
        entries.push(x.entry);
    }
    (caps, entries)
}

fn calibration_entry(
    cfg: &SurveyConfig,
    given: Option<Calibration>,
    data: &[CaptureData],
    catalog: &Catalog,
) -> CalibrationEntry {
    if let (Some(mut c), CalibrationSource::File { path, model }) = (given, &cfg.calibration) {
        if let Some(m) = model {
            c.model = Some(m.clone());
        }
        let r = refit_roughness(data, catalog, &c, &RefitConfig::from(&cfg.calibrate));
        let error = r
            .as_ref()
            .err()
            .map(|e| format!("k not refitted to the surveyed passes: {e}"));
        return CalibrationEntry {
            source: CalibrationOrigin::File,
            file: Some(path.clone()),
            error,
            result: Some(r.unwrap_or(c)),
        };
    }
    match calibrate(data, catalog, &cfg.calibrate) {
        Ok(c) => CalibrationEntry {
            source: CalibrationOrigin::Fitted,
            file: None,
            error: None,
            result: Some(c),
        },
        Err(e) => CalibrationEntry {
            source: CalibrationOrigin::None,
            file: None,
            error: Some(e.to_string()),
            result: None,
        },
    }
}

fn diagnosis_entry(
    data: &[CaptureData],
    catalog: &Catalog,
    cal: Option<&Calibration>,
    cfg: &DiagnoseConfig,
) -> DiagnosisEntry {
    match diagnose(data, catalog, cal, cfg) {
        Ok(d) => DiagnosisEntry {
            available: true,
            reason: None,
            failure: false,
            result: Some(d),
        },
        Err(e) => DiagnosisEntry {
            available: false,
            reason: Some(format!("diagnosis not available: {e}")),
            failure: true,
            result: None,
        },
    }
}

/// Run the whole survey: everything [`Survey`] holds, its completeness
/// decided ([`Survey::complete`], [`Survey::missing`]). An unreadable or
/// damaged capture, a place never driven, a calibration or diagnosis that
/// failed make the survey partial; they are not errors.
///
/// # Errors
/// [`SurveyError`] when the catalogue or the calibration file cannot be
/// read: nothing could be surveyed.
pub fn run(cfg: &SurveyConfig, progress: &mut dyn Progress) -> Result<Survey, SurveyError> {
    let n = cfg.captures.len();
    on_extracts(cfg, progress, (n, "captures"), |stages, catalog, crc| {
        let xs = map_all(&cfg.captures, &cfg.read, catalog, crc, stages);
        Ok(xs.into_iter().map(|x| (x.entry.path.clone(), x)).collect())
    })
}

/// The reduce step alone: the survey of the captures whose extracts
/// (`crossride extract`, [`extract::map`]) are `paths`, in that order;
/// `cfg.captures` and `cfg.read` are not used. The same survey as [`run`]
/// over the captures in the same order.
///
/// # Errors
/// [`SurveyError`] when the catalogue or the calibration file cannot be
/// read, or an extract cannot be read or was made with another catalogue.
pub fn run_from_extracts(
    cfg: &SurveyConfig,
    paths: &[std::path::PathBuf],
    progress: &mut dyn Progress,
) -> Result<Survey, SurveyError> {
    on_extracts(cfg, progress, (paths.len(), "extracts"), |stages, _, _| {
        let mut extracts = Vec::with_capacity(paths.len());
        for p in paths {
            stages
                .progress
                .item(&format!("reading {}", p.display()), false);
            extracts.push((p.display().to_string(), extract::read(p)?));
            stages.progress.item(&p.display().to_string(), true);
        }
        Ok(extracts)
    })
}

/// [`run_from_extracts`] of extracts already decoded (each with the name
/// its errors give it: a file, a task): what a cluster's reduce calls on
/// the extracts its map tasks returned.
///
/// # Errors
/// [`SurveyError`] when the catalogue or the calibration file cannot be
/// read, or an extract was made with another catalogue.
pub fn run_on_extracts(
    cfg: &SurveyConfig,
    extracts: Vec<(String, extract::PassExtract)>,
    progress: &mut dyn Progress,
) -> Result<Survey, SurveyError> {
    on_extracts(cfg, progress, (extracts.len(), "extracts"), |_, _, _| {
        Ok(extracts)
    })
}

/// The survey of the extracts `load` gives (`items` of them, `what` they
/// are, for the progress): the map step over the captures ([`run`]) or
/// reading extracts, timed as the survey's first stage and given the
/// catalogue and the CRC-32 of its file; each extract is checked to be of
/// that catalogue.
fn on_extracts(
    cfg: &SurveyConfig,
    progress: &mut dyn Progress,
    (items, what): (usize, &str),
    load: impl FnOnce(
        &mut Stages,
        &Catalog,
        u32,
    ) -> Result<Vec<(String, extract::PassExtract)>, SurveyError>,
) -> Result<Survey, SurveyError> {
    let (catalog, crc) = extract::read_catalog(&cfg.catalog)?;
    let given = given_calibration(cfg)?;
    let mut stages = Stages {
        progress,
        current: None,
        timings_s: BTreeMap::new(),
    };
    stages.begin(Stage::ReadAndPasses, Some(items), what);
    let extracts = load(&mut stages, &catalog, crc)?;
    if let Some((name, x)) = extracts.iter().find(|(_, x)| x.catalog_crc32 != crc) {
        return Err(extract::ExtractError::Catalog {
            path: name.clone(),
            found: x.catalog_crc32,
            wanted: crc,
        }
        .into());
    }
    let extracts = extracts.into_iter().map(|(_, x)| x).collect();
    Ok(reduce(cfg, &catalog, given, extracts, stages))
}

fn given_calibration(cfg: &SurveyConfig) -> Result<Option<Calibration>, SurveyError> {
    Ok(match &cfg.calibration {
        CalibrationSource::File { path, .. } => Some(Calibration::load(path)?),
        CalibrationSource::Fit => None,
    })
}

/// Everything after the map step: calibration, crossing models, bump
/// traces, diagnosis, completeness.
fn reduce(
    cfg: &SurveyConfig,
    catalog: &Catalog,
    given: Option<Calibration>,
    extracts: Vec<extract::PassExtract>,
    mut stages: Stages,
) -> Survey {
    let (caps, captures) = unpack(extracts);
    let data = CaptureData::analysed(&caps);
    let passes: Vec<PassRecord> = caps
        .iter()
        .flat_map(|(_, p, _)| p.iter().cloned())
        .collect();
    let what = match given {
        Some(_) => "k per crossing with the given vehicle",
        None => "vehicle fit on the bump passes, k per crossing",
    };
    stages.begin(Stage::Calibration, None, what);
    let calibration = calibration_entry(cfg, given, &data, catalog);
    let cal = calibration.result.as_ref();
    let n = catalog
        .places
        .iter()
        .filter(|p| p.place_type() == PlaceType::Crossing)
        .count();
    stages.begin(Stage::CrossingModels, Some(n), "crossings");
    let mut crossings = {
        let progress = &mut *stages.progress;
        crossings::crossing_reports(catalog, &passes, cal, &cfg.model, &mut |id| {
            progress.item(&format!("model of {id}"), true);
        })
    };
    let priority = crossings::rank(&mut crossings);
    stages.begin(Stage::BumpTraces, None, "bump passes re-simulated");
    let traces = cal.map_or(Vec::new(), |c| traces::bump_traces(&data, catalog, c, 4, 4));
    stages.begin(Stage::Diagnosis, None, "what the model gets wrong");
    let diagnosis = diagnosis_entry(&data, catalog, cal, &cfg.diagnose);
    stages.begin(Stage::Assembly, None, "completeness");
    let (rejected, rejected_by_reason) = completeness::rejected(&passes);
    let summaries: Vec<CaptureSummary> =
        captures.iter().filter_map(|c| c.summary.clone()).collect();
    let unreached = unreached(catalog, &passes, &summaries);
    let mut survey = Survey {
        format: FORMAT.into(),
        catalog: cfg.catalog.clone(),
        complete: false,
        captures,
        never_driven: completeness::never_driven(catalog, &passes),
        unreached,
        passes,
        rejected,
        rejected_by_reason,
        calibration,
        crossings,
        priority,
        bump_traces: traces,
        diagnosis,
        missing: Vec::new(),
        rules: record::Rules::default(),
        timings_s: BTreeMap::new(),
    };
    survey.missing = completeness::missing(&survey);
    survey.complete = survey.missing.is_empty();
    stages.end();
    survey.timings_s = stages.timings_s;
    survey
}
