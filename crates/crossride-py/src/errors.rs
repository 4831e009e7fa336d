//! The library's errors as the Python exceptions of `crossride.errors`,
//! each with the message, the file (`path`) and the place in it
//! (`position`: `line 12`, `byte 4096`, `feature 3 (id C4), property tracks`)
//! where the library's error has them.
//!
//! The classes are defined in Python (`python/crossride/errors.py`): with
//! the abi3 stable API of CPython 3.9 a Rust class cannot subclass
//! `Exception` and carry attributes, and a Python class gives them a real
//! constructor, pickling and docstrings. `import_exception!` creates them
//! lazily, so an error can be made while the GIL is released.
use crossride::calibrate::calibration::CalibrateError;
use crossride::capture::CaptureError as LibCaptureError;
use crossride::places::CatalogError as LibCatalogError;
use pyo3::PyErr;

pyo3::import_exception!(crossride.errors, CrossrideError);
pyo3::import_exception!(crossride.errors, CaptureError);
pyo3::import_exception!(crossride.errors, CatalogError);
pyo3::import_exception!(crossride.errors, InputError);

/// An unusable argument or input the library refused (the CLI's exit 2
/// when it is not a capture or a catalogue).
pub fn input(message: impl Into<String>) -> PyErr {
    InputError::new_err((message.into(), None::<String>, None::<String>))
}

/// [`input`] naming a file and, where known, the place in it.
pub fn input_at(message: impl Into<String>, path: &str, position: Option<String>) -> PyErr {
    InputError::new_err((message.into(), Some(path.to_string()), position))
}

/// A failure that is not the input's (the CLI's exit 1): the fitted
/// vehicle cannot be simulated, a result cannot be serialised.
pub fn internal(message: impl Into<String>) -> PyErr {
    CrossrideError::new_err((message.into(), None::<String>, None::<String>))
}

/// A capture that cannot be read, with its file and the place in it.
pub fn capture(e: &LibCaptureError) -> PyErr {
    let (path, position): (&str, Option<String>) = match e {
        LibCaptureError::Io { file, .. } => (file, None),
        LibCaptureError::NotFound(p)
        | LibCaptureError::NoSuchFile(p)
        | LibCaptureError::NotACaptureFile(p) => (p, None),
        LibCaptureError::Malformed { file, line, .. } => (file, Some(format!("line {line}"))),
        LibCaptureError::TimeBackwards { file, position, .. } => (file, Some(position.clone())),
        LibCaptureError::Metadata { file, .. } => (file, Some("metadata".into())),
        LibCaptureError::NotACapture { file, .. } => (file, None),
        LibCaptureError::BadMcap { file, offset, .. } => (file, Some(format!("byte {offset}"))),
        LibCaptureError::Unwritable { file, .. } => (file, None),
    };
    CaptureError::new_err((e.to_string(), Some(path.to_string()), position))
}

/// A catalogue that cannot be used, with its file and the feature or the
/// line at fault.
pub fn catalog(e: &LibCatalogError) -> PyErr {
    let (path, position) = match e {
        LibCatalogError::Json {
            file, line, column, ..
        } => (file, Some(format!("line {line}, column {column}"))),
        LibCatalogError::NotCollection { file, .. } => (file, None),
        LibCatalogError::Feature {
            file,
            index,
            id,
            property,
            ..
        } => (
            file,
            Some(format!("feature {index} (id {id}), property {property}")),
        ),
    };
    CatalogError::new_err((e.to_string(), Some(path.clone()), position))
}

/// A calibration that could not be made or read: the input's fault (too
/// few usable passes, a pass the simulation cannot plan, an unreadable
/// calibration file), except a fitted vehicle that cannot be simulated,
/// which is the fit's (as the CLI's exit codes 2 and 1).
pub fn calibration(e: &CalibrateError) -> PyErr {
    use crossride::calibrate::montecarlo::McError;
    match e {
        CalibrateError::Mc(McError::Vehicle(_)) => internal(e.to_string()),
        CalibrateError::File { path, .. } => input_at(e.to_string(), path, None),
        _ => input(e.to_string()),
    }
}

/// A pass extract that cannot be read or was made with another catalogue,
/// as an [`InputError`] naming the extract (a file, or the list index of
/// bytes) and the place in it.
pub fn extract(e: &crossride::survey::extract::ExtractError) -> PyErr {
    use crossride::survey::extract::ExtractError as X;
    match e {
        X::Io { path, .. } | X::Catalog { path, .. } => input_at(e.to_string(), path, None),
        X::Format { path, place, .. } => input_at(e.to_string(), path, Some(place.clone())),
    }
}

/// A survey that could not start, as the exception of its cause.
pub fn survey(e: &crossride::survey::SurveyError) -> PyErr {
    use crossride::survey::SurveyError as S;
    match e {
        S::Catalog(c) => catalog(c),
        S::Calibration(c) => calibration(c),
        S::Extract(x) => extract(x),
    }
}
