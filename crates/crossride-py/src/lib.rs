//! `crossride._crossride`: the native part of the Python package
//! `crossride` (PyO3, abi3 for CPython ≥ 3.9, built by maturin from
//! `python/`). The public API is the pure-Python layer in
//! `python/crossride/__init__.py`, which turns what this module returns
//! into numpy arrays, pandas DataFrames and dicts.
//!
//! Like the CLI in `src/cli/`, this module computes nothing itself: it
//! validates arguments into the library's configuration types, calls the
//! library, and hands the results over. Large data (samples) crosses as
//! numpy arrays; structured results (the damage ledger, the calibration,
//! the diagnosis, the survey) cross as the JSON the CLI writes, produced by
//! the same serde serialisers, so a dict from Python and a file from the
//! CLI hold the same data.
//!
//! Every call that reads a file or runs an analysis releases the GIL
//! (`Python::detach`) for its whole duration; only the conversion of the
//! results into Python objects holds it.

use crossride::calibrate::calibration::{calibrate as lib_calibrate, CalibrateConfig, CaptureData};
use crossride::calibrate::record::CalibrateOptions;
use crossride::capture::{self, foreign, Capture, ChannelName, ReadOptions};
use crossride::comfort::{self, classes, Method, Weighting};
use crossride::diagnose::DiagnoseConfig;
use crossride::places::{analyze, unreached, CaptureSummary, Catalog, PassRecord, PassReport};
use crossride::survey::{CalibrationSource, ModelConfig, NoProgress, SurveyConfig};
use crossride::vehicle::extended::Extension;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyList;
use std::sync::Arc;

mod errors;

/// A capture read into memory, shared (not copied) with every analysis it
/// is given to. The Python class `crossride.Capture` wraps it.
#[pyclass(frozen, name = "NativeCapture", module = "crossride._crossride")]
struct NativeCapture {
    cap: Arc<Capture>,
}

/// The accelerometer `name` names (`seat` or `floor`); `what` is the
/// argument, for the error.
fn channel_name(name: &str, what: &str) -> PyResult<ChannelName> {
    match name {
        "seat" => Ok(ChannelName::Seat),
        "floor" => Ok(ChannelName::Floor),
        other => Err(errors::input(format!(
            "{what} {other:?}: expected \"seat\" or \"floor\""
        ))),
    }
}

/// The read options of the CLI's `--gps`, `--columns`, `--device-at`,
/// `--imu-topic` and `--fix-topic`, as the CLI builds them.
fn read_options(
    gps: Option<String>,
    columns: Option<String>,
    device_at: &str,
    imu_topic: Option<String>,
    fix_topic: Option<String>,
) -> PyResult<ReadOptions> {
    let location = channel_name(device_at, "device_at")?;
    let columns = match columns {
        Some(m) => Some(
            foreign::columns::parse_column_map(&m)
                .map_err(|e| errors::input(format!("columns: {e}")))?,
        ),
        None => None,
    };
    Ok(ReadOptions {
        columns,
        gps,
        foreign: foreign::files::ForeignOptions {
            topics: foreign::ros2::TopicChoice {
                imu: imu_topic,
                fix: fix_topic,
            },
        },
        mapping: foreign::to_capture::Mapping {
            location,
            rate_hz: None,
        },
    })
}

/// JSON text of a value the library serialises (its own records: failing
/// is a bug, not the input's fault).
fn to_json<T: serde::Serialize>(v: &T) -> PyResult<String> {
    serde_json::to_string(v).map_err(|e| errors::internal(format!("serialising a result: {e}")))
}

/// Read a capture (any format the CLI reads), the GIL released.
#[pyfunction]
#[pyo3(signature = (path, *, gps=None, columns=None, device_at="floor", imu_topic=None, fix_topic=None))]
fn read_capture(
    py: Python<'_>,
    path: String,
    gps: Option<String>,
    columns: Option<String>,
    device_at: &str,
    imu_topic: Option<String>,
    fix_topic: Option<String>,
) -> PyResult<NativeCapture> {
    let opts = read_options(gps, columns, device_at, imu_topic, fix_topic)?;
    let cap = py
        .detach(|| capture::read_with(&path, &opts))
        .map_err(|e| errors::capture(&e))?;
    Ok(NativeCapture { cap: Arc::new(cap) })
}

#[pymethods]
impl NativeCapture {
    /// Where it was read from (the path as given).
    #[getter]
    fn source(&self) -> &str {
        &self.cap.source
    }

    /// `mcap` or `csv` (or the foreign source's format).
    #[getter]
    fn format(&self) -> &str {
        &self.cap.format
    }

    /// The sample rate, Hz (the metadata's, or the documented 1000 Hz).
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.cap.rate_hz()
    }

    /// Samples per channel, every block.
    #[getter]
    fn samples(&self) -> usize {
        self.cap.samples()
    }

    /// Whether the file ended early.
    #[getter]
    fn truncated(&self) -> bool {
        self.cap.truncated
    }

    /// Logger time of every sample, s, the blocks joined (a dropout shows
    /// as a step longer than one period).
    fn t_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let cap = Arc::clone(&self.cap);
        py.detach(move || cap.times_s()).into_pyarray(py)
    }

    /// A channel (`seat` or `floor`) in m/s², gravity included, the blocks
    /// joined; `None` when the capture has no such sensor.
    fn channel<'py>(
        &self,
        py: Python<'py>,
        name: &str,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let ch = channel_name(name, "channel")?;
        if self.cap.sensor(ch).is_none() {
            return Ok(None);
        }
        let cap = Arc::clone(&self.cap);
        Ok(Some(
            py.detach(move || cap.channel_mps2(ch)).into_pyarray(py),
        ))
    }

    /// Index of the first sample of each block (continuous run of samples)
    /// in the joined arrays.
    fn block_starts(&self) -> Vec<usize> {
        let mut at = 0;
        self.cap
            .blocks
            .iter()
            .map(|b| {
                let start = at;
                at += b.len();
                start
            })
            .collect()
    }

    /// The capture-wide metadata and the sensors' constants, as JSON.
    fn metadata_json(&self) -> PyResult<String> {
        let m = &self.cap.meta;
        let sensor = |ch: ChannelName| {
            self.cap.sensor(ch).map(|s| {
                serde_json::json!({
                    "sensitivity_mv_per_g": s.sensitivity_mv_per_g,
                    "zero_g_v": s.zero_g_v,
                    "range_g": s.range_g,
                    "axis": s.axis,
                    "location": s.location,
                })
            })
        };
        to_json(&serde_json::json!({
            "logger_start_utc": m.logger_start_utc,
            "sample_rate_hz": m.sample_rate_hz,
            "vehicle": m.vehicle,
            "driver_mass_kg": m.driver_mass_kg,
            "curb_weight_kg": m.curb_weight_kg,
            "extra": m.extra,
            "sensors": {"seat": sensor(ChannelName::Seat), "floor": sensor(ChannelName::Floor)},
        }))
    }

    /// The damage ledger, as JSON (the entries of `crossride info --json`'s
    /// `damage`).
    fn damage_json(&self) -> PyResult<String> {
        to_json(&self.cap.damage)
    }

    /// The `crossride info --json` summary, as JSON.
    fn info_json(&self, py: Python<'_>) -> PyResult<String> {
        let cap = Arc::clone(&self.cap);
        let info = py.detach(move || capture::info(&cap));
        to_json(&info)
    }

    /// The GPS fixes (`crossride gps --json`), as JSON.
    fn fixes_json(&self, py: Python<'_>) -> PyResult<String> {
        let cap = Arc::clone(&self.cap);
        let report = py.detach(move || cap.gps_report());
        to_json(&report.fixes)
    }

    fn __repr__(&self) -> String {
        format!(
            "NativeCapture({:?}, {} samples at {} Hz)",
            self.cap.source,
            self.cap.samples(),
            self.cap.rate_hz()
        )
    }
}

/// The shared captures of a list of `NativeCapture`s (taken while holding
/// the GIL, used without it).
fn shared(captures: &[Py<NativeCapture>]) -> Vec<Arc<Capture>> {
    captures.iter().map(|c| Arc::clone(&c.get().cap)).collect()
}

fn read_catalog(path: &str) -> PyResult<Catalog> {
    Catalog::read(path).map_err(|e| errors::catalog(&e))
}

/// The pass table's columns by name, in order.
type Columns = Vec<(String, Cells)>;

/// One column of the pass table, its cells computed (the table's getters
/// are not `Send`, so the cells are taken while the GIL is released and
/// turned into Python objects after).
enum Cells {
    Text(Vec<String>),
    Category(Vec<&'static str>, Vec<Option<&'static str>>),
    Float(Vec<f64>),
    Int(Vec<i64>),
    TimestampMs(Vec<Option<i64>>),
}

/// The pass table as the library defines it for the CSV and the Parquet
/// file (`crossride::places::table::passes_table`), column by column: the
/// CSV's columns at full precision, and `t_start_utc`.
fn pass_columns(passes: &[PassRecord], summaries: &[CaptureSummary]) -> Vec<(String, Cells)> {
    use crossride::columns::Get;
    let starts = crossride::places::table::logger_starts(summaries);
    let table = crossride::places::table::passes_table(move |c| starts.get(c).copied());
    table
        .columns
        .iter()
        .map(|c| {
            let cells = match &c.get {
                Get::Text(g) => Cells::Text(passes.iter().map(g).collect()),
                Get::Category { names, get } => {
                    Cells::Category(names.clone(), passes.iter().map(get).collect())
                }
                // NaN where the CSV's cell is empty, as pandas reads it
                Get::Float { get, .. } => {
                    Cells::Float(passes.iter().map(|p| get(p).unwrap_or(f64::NAN)).collect())
                }
                Get::Int(g) => Cells::Int(passes.iter().map(g).collect()),
                Get::TimestampMs(g) => Cells::TimestampMs(passes.iter().map(g).collect()),
            };
            (c.name.clone(), cells)
        })
        .collect()
}

/// The columns as `(name, kind, values, categories)` tuples for the Python
/// layer: kind `text`, `category` (with every name of its set), `float`,
/// `int` or `timestamp_ms`.
fn columns_to_py<'py>(py: Python<'py>, cols: Vec<(String, Cells)>) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for (name, cells) in cols {
        let none: Option<Vec<&str>> = None;
        match cells {
            Cells::Text(v) => out.append((name, "text", PyList::new(py, v)?, none))?,
            Cells::Category(names, v) => {
                out.append((name, "category", PyList::new(py, v)?, Some(names)))?
            }
            Cells::Float(v) => out.append((name, "float", v.into_pyarray(py), none))?,
            Cells::Int(v) => out.append((name, "int", v.into_pyarray(py), none))?,
            Cells::TimestampMs(v) => {
                out.append((name, "timestamp_ms", PyList::new(py, v)?, none))?
            }
        }
    }
    Ok(out)
}

/// Every pass of `captures` over `catalog`, as `crossride passes` finds
/// them: the table's columns (a dict of name to numpy array or list) and
/// the whole `passes --json` report as JSON.
#[pyfunction]
#[pyo3(signature = (captures, catalog, *, max_hdop=5.0))]
fn passes<'py>(
    py: Python<'py>,
    captures: Vec<Py<NativeCapture>>,
    catalog: String,
    max_hdop: f64,
) -> PyResult<(Bound<'py, PyList>, String, Vec<String>)> {
    if max_hdop.is_nan() || max_hdop <= 0.0 {
        return Err(errors::input(format!("max_hdop {max_hdop} must be > 0")));
    }
    let caps = shared(&captures);
    let (cols, json, warnings) =
        py.detach(move || -> PyResult<(Columns, String, Vec<String>)> {
            let catalog = read_catalog(&catalog)?;
            let mut cfg = crossride::survey::pass_config();
            cfg.gate.max_hdop = max_hdop;
            let mut rep = PassReport::default();
            for cap in &caps {
                let (p, summary) = analyze(cap, &catalog, &cfg);
                rep.passes.extend(p);
                rep.captures.push(summary);
            }
            rep.unreached = unreached(&catalog, &rep.passes, &rep.captures);
            let cols = pass_columns(&rep.passes, &rep.captures);
            Ok((cols, to_json(&rep)?, partial(&rep)))
        })?;
    Ok((columns_to_py(py, cols)?, json, warnings))
}

/// What makes the CLI's `passes` a partial result (exit 3), in its words.
fn partial(rep: &PassReport) -> Vec<String> {
    let (unsearched, damaged) = rep.problems();
    unsearched.into_iter().chain(damaged).collect()
}

/// Each capture's passes and summary (the CLI's `read_with_passes`), and
/// the reason for any capture whose passes could not be searched at all.
type Analysed = (Vec<(Vec<PassRecord>, CaptureSummary)>, Vec<String>);

fn analysed(caps: &[Arc<Capture>], catalog: &Catalog) -> Analysed {
    let mut out = Vec::new();
    let mut warnings = Vec::new();
    for cap in caps {
        let (p, summary) = analyze(cap, catalog, &crossride::survey::pass_config());
        if let Some(e) = &summary.error {
            warnings.push(format!("{}: {e}", cap.source));
        }
        out.push((p, summary));
    }
    (out, warnings)
}

/// What `calibrate` and `diagnose` take: each capture beside its passes
/// and latency model (as `CaptureData::analysed` pairs them), borrowed,
/// so that a capture shared with Python is not copied.
fn capture_data<'a>(
    caps: &'a [Arc<Capture>],
    found: &'a [(Vec<PassRecord>, CaptureSummary)],
) -> Vec<CaptureData<'a>> {
    caps.iter()
        .zip(found)
        .map(|(c, (p, s))| CaptureData {
            capture: c,
            passes: p,
            latency: s.latency_fit.as_ref(),
        })
        .collect()
}

/// A model extension from its JSON (`{"extension": "wheelbase", ...}`,
/// the `model` of a calibration or a diagnosis).
fn extension(model: Option<String>) -> PyResult<Extension> {
    match model {
        None => Ok(Extension::None),
        Some(text) => serde_json::from_str(&text)
            .map_err(|e| errors::input(format!("model: not a model extension: {e}"))),
    }
}

/// The calibration `crossride calibrate --out` writes, as JSON, and the
/// warnings for captures whose passes could not be searched.
#[pyfunction]
#[pyo3(signature = (captures, catalog, *, free="Kse,cse,K1,c1,K2,M2", quarter_body_kg=None, curb_weight_kg=None, runs=40, bootstrap=200, seed=2021, model=None))]
#[allow(clippy::too_many_arguments)]
fn calibrate(
    py: Python<'_>,
    captures: Vec<Py<NativeCapture>>,
    catalog: String,
    free: &str,
    quarter_body_kg: Option<f64>,
    curb_weight_kg: Option<f64>,
    runs: usize,
    bootstrap: usize,
    seed: u64,
    model: Option<String>,
) -> PyResult<(String, Vec<String>)> {
    // the CLI's checks, in the library
    let mut cfg = CalibrateOptions {
        free: free.to_string(),
        quarter_body_kg,
        curb_weight_kg,
        runs,
        bootstrap,
        seed,
    }
    .config(str::to_string)
    .map_err(errors::input)?;
    cfg.model = extension(model)?;
    let caps = shared(&captures);
    py.detach(move || {
        let catalog = read_catalog(&catalog)?;
        let (found, warnings) = analysed(&caps, &catalog);
        let data = capture_data(&caps, &found);
        let c = lib_calibrate(&data, &catalog, &cfg).map_err(|e| errors::calibration(&e))?;
        Ok((to_json(&c)?, warnings))
    })
}

/// The diagnosis `crossride diagnose --json` prints, as JSON, and the
/// warnings for captures whose passes could not be searched.
#[pyfunction]
#[pyo3(signature = (captures, catalog, *, calibration=None, seed=2021))]
fn diagnose(
    py: Python<'_>,
    captures: Vec<Py<NativeCapture>>,
    catalog: String,
    calibration: Option<String>,
    seed: u64,
) -> PyResult<(String, Vec<String>)> {
    let caps = shared(&captures);
    py.detach(move || {
        let catalog = read_catalog(&catalog)?;
        let cal = match &calibration {
            Some(f) => Some(
                crossride::calibrate::calibration::Calibration::load(f)
                    .map_err(|e| errors::calibration(&e))?,
            ),
            None => None,
        };
        let (found, warnings) = analysed(&caps, &catalog);
        let data = capture_data(&caps, &found);
        let cfg = DiagnoseConfig {
            seed,
            ..DiagnoseConfig::default()
        };
        let sources: Vec<&str> = caps.iter().map(|c| c.source.as_str()).collect();
        let d = crossride::diagnose::diagnose(&data, &catalog, cal.as_ref(), &cfg)
            .map_err(|e| errors::input(format!("{}: {e}", sources.join(", "))))?;
        Ok((to_json(&d)?, warnings))
    })
}

/// The survey's configuration as the CLI builds it (src/cli/survey.rs).
#[allow(clippy::too_many_arguments)]
fn survey_config(
    captures: Vec<String>,
    catalog: String,
    calibration: Option<String>,
    runs: usize,
    seed: u64,
    model: Option<String>,
    read: ReadOptions,
) -> PyResult<SurveyConfig> {
    if runs < 4 {
        return Err(errors::input(format!("runs {runs} must be at least 4")));
    }
    let ext = model.map(|m| extension(Some(m))).transpose()?;
    let mut calibrate = CalibrateConfig {
        seed,
        ..CalibrateConfig::default()
    };
    if let Some(e) = &ext {
        calibrate.model = e.clone();
    }
    let calibration = match calibration {
        Some(path) => CalibrationSource::File { path, model: ext },
        None => CalibrationSource::Fit,
    };
    Ok(SurveyConfig {
        captures,
        catalog,
        calibration,
        model: ModelConfig { runs, seed },
        calibrate,
        diagnose: DiagnoseConfig {
            seed,
            ..DiagnoseConfig::default()
        },
        read,
    })
}

/// The whole survey (`crossride::survey::run`): `report.json`'s text.
#[pyfunction]
#[pyo3(signature = (captures, catalog, *, calibration=None, runs=200, seed=2021, model=None, gps=None, columns=None, device_at="floor", imu_topic=None, fix_topic=None))]
#[allow(clippy::too_many_arguments)]
fn survey(
    py: Python<'_>,
    captures: Vec<String>,
    catalog: String,
    calibration: Option<String>,
    runs: usize,
    seed: u64,
    model: Option<String>,
    gps: Option<String>,
    columns: Option<String>,
    device_at: &str,
    imu_topic: Option<String>,
    fix_topic: Option<String>,
) -> PyResult<String> {
    if captures.is_empty() {
        return Err(errors::input("captures: at least one"));
    }
    let read = read_options(gps, columns, device_at, imu_topic, fix_topic)?;
    let cfg = survey_config(captures, catalog, calibration, runs, seed, model, read)?;
    py.detach(move || {
        let r = crossride::survey::run(&cfg, &mut NoProgress).map_err(|e| errors::survey(&e))?;
        Ok(crossride::report::files::report_json(&r))
    })
}

/// The survey's map step on one capture (`crossride extract`): the pass
/// extract's bytes (the `crossride.extract/1` MCAP file), and the
/// capture's error when it could not be read or searched (its extract
/// still carries it to the reduce, as the survey would report it).
#[pyfunction]
#[pyo3(signature = (capture, catalog, *, gps=None, columns=None, device_at="floor", imu_topic=None, fix_topic=None))]
#[allow(clippy::too_many_arguments)]
fn extract<'py>(
    py: Python<'py>,
    capture: String,
    catalog: String,
    gps: Option<String>,
    columns: Option<String>,
    device_at: &str,
    imu_topic: Option<String>,
    fix_topic: Option<String>,
) -> PyResult<(Bound<'py, pyo3::types::PyBytes>, Option<String>)> {
    use crossride::survey::extract as x;
    let read = read_options(gps, columns, device_at, imu_topic, fix_topic)?;
    let (bytes, error) = py.detach(move || {
        let (cat, crc) = x::read_catalog(&catalog).map_err(|e| errors::catalog(&e))?;
        let e = x::map(&capture, &read, &cat, crc);
        let bytes = x::to_mcap_bytes(&e).map_err(|e| errors::internal(e.to_string()))?;
        Ok::<_, PyErr>((bytes, e.entry.error))
    })?;
    Ok((pyo3::types::PyBytes::new(py, &bytes), error))
}

/// The reduce step (`survey --from-extracts`): `report.json`'s text for
/// the extracts in order, each a file path or the bytes [`extract`] gave.
#[pyfunction]
#[pyo3(signature = (extracts, catalog, *, calibration=None, runs=200, seed=2021, model=None))]
fn survey_from_extracts(
    py: Python<'_>,
    extracts: Vec<Bound<'_, PyAny>>,
    catalog: String,
    calibration: Option<String>,
    runs: usize,
    seed: u64,
    model: Option<String>,
) -> PyResult<String> {
    use crossride::survey::extract as x;
    if extracts.is_empty() {
        return Err(errors::input("extracts: at least one"));
    }
    enum Src {
        File(String),
        Bytes(String, Vec<u8>),
    }
    let mut srcs = Vec::with_capacity(extracts.len());
    for (i, e) in extracts.iter().enumerate() {
        if let Ok(b) = e.cast::<pyo3::types::PyBytes>() {
            srcs.push(Src::Bytes(format!("extracts[{i}]"), b.as_bytes().to_vec()));
        } else if let Ok(p) = e.extract::<std::path::PathBuf>() {
            srcs.push(Src::File(p.display().to_string()));
        } else {
            return Err(errors::input(format!(
                "extracts[{i}]: a path or the bytes crossride.extract returned"
            )));
        }
    }
    let cfg = survey_config(
        Vec::new(),
        catalog,
        calibration,
        runs,
        seed,
        model,
        ReadOptions::default(),
    )?;
    py.detach(move || {
        let mut list = Vec::with_capacity(srcs.len());
        for s in srcs {
            let (name, e) = match s {
                Src::File(p) => {
                    let e = x::read(std::path::Path::new(&p));
                    (p, e)
                }
                Src::Bytes(name, b) => {
                    let e = x::from_mcap_bytes(&b, &name);
                    (name, e)
                }
            };
            list.push((name, e.map_err(|e| errors::extract(&e))?));
        }
        let r = crossride::survey::run_on_extracts(&cfg, list, &mut NoProgress)
            .map_err(|e| errors::survey(&e))?;
        Ok(crossride::report::files::report_json(&r))
    })
}

fn weighting(name: &str) -> PyResult<Weighting> {
    Weighting::by_name(name).ok_or_else(|| {
        errors::input(format!(
            "unknown weighting {name:?}: use Wk, Wd, Wf, Wc, We, Wj or Wb"
        ))
    })
}

fn method(name: &str) -> PyResult<Method> {
    Method::by_name(name)
        .ok_or_else(|| errors::input(format!("unknown method {name:?}: use iir, fft or bands")))
}

fn check_rate(rate_hz: f64) -> PyResult<()> {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        Ok(())
    } else {
        Err(errors::input(format!(
            "rate_hz {rate_hz} must be a positive number"
        )))
    }
}

/// Every ISO 2631-1 metric of a signal (m/s²) over a window, as
/// `crossride awz --signal --json` computes them (below twice the
/// weighting's band limit, weighted up to the Nyquist frequency and
/// flagged): the Evaluation as JSON.
#[pyfunction]
#[pyo3(signature = (signal, rate_hz, *, weighting="Wk", method="iir", from_s=None, to_s=None))]
fn evaluate(
    py: Python<'_>,
    signal: PyReadonlyArray1<'_, f64>,
    rate_hz: f64,
    weighting: &str,
    method: &str,
    from_s: Option<f64>,
    to_s: Option<f64>,
) -> PyResult<String> {
    let (w, m) = (self::weighting(weighting)?, self::method(method)?);
    check_rate(rate_hz)?;
    // copied once so that the GIL can be released while it is weighted
    let x = signal.as_array().to_vec();
    let duration_s = x.len() as f64 / rate_hz;
    let window = match (from_s, to_s) {
        (None, None) => None,
        (f, t) => Some((f.unwrap_or(0.0), t.unwrap_or(duration_s))),
    };
    let ev = py
        .detach(move || comfort::evaluate_band_limited(&x, rate_hz, &w, m, window))
        .map_err(|e| errors::input(e.to_string()))?;
    to_json(&ev)
}

/// The weighted signal of a whole record (IIR from a settled start, or the
/// FFT weighting for `fft` and `bands`).
#[pyfunction]
#[pyo3(signature = (signal, rate_hz, *, weighting="Wk", method="iir"))]
fn weigh<'py>(
    py: Python<'py>,
    signal: PyReadonlyArray1<'py, f64>,
    rate_hz: f64,
    weighting: &str,
    method: &str,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (w, m) = (self::weighting(weighting)?, self::method(method)?);
    check_rate(rate_hz)?;
    let x = signal.as_array().to_vec();
    let y = py
        .detach(move || comfort::weigh(&x, rate_hz, &w, m))
        .map_err(|e| errors::input(e.to_string()))?;
    Ok(y.into_pyarray(py))
}

/// The paper's crisp comfort class of an a_w (snake_case, as the pass
/// table's `comfort`), `None` for NaN.
#[pyfunction]
fn comfort_class(a_w_mps2: f64) -> Option<&'static str> {
    classes::ComfortClass::of(a_w_mps2).map(|c| c.as_str())
}

/// Every ISO 2631-1 reaction range (Annex C) an a_w falls in.
#[pyfunction]
fn iso_reactions(a_w_mps2: f64) -> Vec<&'static str> {
    classes::iso_reactions(a_w_mps2)
}

/// The library's version (the workspace's).
const VERSION: &str = env!("CARGO_PKG_VERSION");

#[pymodule]
fn _crossride(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeCapture>()?;
    m.add_function(wrap_pyfunction!(read_capture, m)?)?;
    m.add_function(wrap_pyfunction!(passes, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose, m)?)?;
    m.add_function(wrap_pyfunction!(survey, m)?)?;
    m.add_function(wrap_pyfunction!(extract, m)?)?;
    m.add_function(wrap_pyfunction!(survey_from_extracts, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(weigh, m)?)?;
    m.add_function(wrap_pyfunction!(comfort_class, m)?)?;
    m.add_function(wrap_pyfunction!(iso_reactions, m)?)?;
    m.add("__version__", VERSION)?;
    m.add(
        "PASS_COLUMNS",
        crossride::places::table::passes_table(|_| None)
            .columns
            .iter()
            .map(|c| c.name.clone())
            .collect::<Vec<_>>(),
    )?;
    Ok(())
}
