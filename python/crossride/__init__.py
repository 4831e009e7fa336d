"""crossride: ride comfort at railroad crossings, from Python.

A thin layer over the Rust library (the same code as the ``crossride``
command): it reads captures into numpy arrays, finds passes over a catalogue
of crossings and bumps into a pandas DataFrame, and returns calibrations,
diagnoses and surveys as the dicts the CLI writes as JSON.

Quick start::

    import crossride
    df = crossride.passes("fixtures/fieldday.mcap", "fixtures/fieldday.catalog.geojson")
    df[df.status == "ok"].groupby("place_id").awz_seat.max()

Units are in the names (``_s``, ``_hz``, ``_kmh``, ``_mps2``); the pass
table's columns are those of ``crossride passes --csv`` (``awz_seat`` and
``aw_floor`` in m/s², ``vdv_seat`` in m/s^1.75), at full precision.

Every long call (reading, passes, calibrate, diagnose, survey, weighting)
releases the GIL, so threads can run several at once. Errors are the
exceptions of :mod:`crossride.errors`, each with ``message``, ``path`` and
``position``. See ``docs/python.md``.
"""

import json
import os
import tempfile
import warnings
from functools import cached_property
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import pandas as pd

from . import _crossride
from .errors import (
    CaptureError,
    CatalogError,
    CrossrideError,
    CrossrideWarning,
    InputError,
)

__version__: str = _crossride.__version__

__all__ = [
    "Capture",
    "read_capture",
    "passes",
    "passes_report",
    "calibrate",
    "diagnose",
    "survey",
    "extract",
    "survey_from_extracts",
    "evaluate",
    "awz",
    "vdv",
    "mtvv",
    "crest_factor",
    "weigh",
    "comfort_class",
    "iso_reactions",
    "PASS_COLUMNS",
    "CrossrideError",
    "CaptureError",
    "CatalogError",
    "InputError",
    "CrossrideWarning",
]

PathLike = Union[str, "os.PathLike[str]"]
Captures = Union[PathLike, "Capture", Sequence[Union[PathLike, "Capture"]]]

#: The pass table's columns, in order: ``crossride passes --csv``'s header.
PASS_COLUMNS: List[str] = list(_crossride.PASS_COLUMNS)



class Capture:
    """One capture read into memory (:func:`read_capture`).

    The arrays join the capture's blocks (its continuous runs of samples)
    end to end: a dropout is not filled in, so ``t_s`` steps by more than
    one period there, and :attr:`segments` gives each block's index range.
    Weigh or filter one segment at a time (a filter run across a dropout
    would join samples that are not neighbours).

    Accelerations are in m/s² with gravity included (a sensor at rest reads
    about +9.81), converted from the stored volts with the sensor constants
    of the metadata, exactly as every command does.
    """

    def __init__(self, native: "_crossride.NativeCapture") -> None:
        self._native = native

    @property
    def source(self) -> str:
        """Where it was read from (the path as given)."""
        return self._native.source

    @property
    def format(self) -> str:
        """``mcap``, ``csv``, or the format of a source read by content."""
        return self._native.format

    @property
    def rate_hz(self) -> float:
        """The sample rate, Hz."""
        return self._native.rate_hz

    @property
    def samples(self) -> int:
        """Samples per channel (every block)."""
        return self._native.samples

    @property
    def truncated(self) -> bool:
        """Whether the file ended early (see :attr:`damage`)."""
        return self._native.truncated

    @cached_property
    def t_s(self) -> np.ndarray:
        """Logger time of every sample, s (float64)."""
        return self._native.t_s()

    @cached_property
    def seat(self) -> Optional[np.ndarray]:
        """The seat pad's vertical acceleration, m/s² (float64), or ``None``
        when the capture has no seat sensor."""
        return self._native.channel("seat")

    @cached_property
    def floor(self) -> Optional[np.ndarray]:
        """The floor's vertical acceleration at the seat mounting, m/s²
        (float64), or ``None`` when the capture has no floor sensor."""
        return self._native.channel("floor")

    @cached_property
    def segments(self) -> List[Tuple[int, int]]:
        """``(start, stop)`` index ranges of the continuous blocks, in order."""
        starts = list(self._native.block_starts())
        return list(zip(starts, starts[1:] + [self.samples]))

    @cached_property
    def metadata(self) -> Dict[str, Any]:
        """Capture-wide metadata (``logger_start_utc``, ``sample_rate_hz``,
        ``vehicle``, ``driver_mass_kg``, ``curb_weight_kg``, other keys under ``extra``) and the
        sensor constants under ``sensors``."""
        return json.loads(self._native.metadata_json())

    @cached_property
    def damage(self) -> List[Dict[str, Any]]:
        """The damage ledger: every stretch of the file that did not become
        samples or sentences, as ``crossride info --json`` lists it (``cause``,
        ``file``, ``bytes``, ``lines``, ``t_s``, ``samples_lost``,
        ``samples_suspect``, ``sentences_lost``, ``detail``). Empty for an
        undamaged file."""
        return json.loads(self._native.damage_json())

    @cached_property
    def info(self) -> Dict[str, Any]:
        """The ``crossride info --json`` summary."""
        return json.loads(self._native.info_json())

    @cached_property
    def fixes(self) -> pd.DataFrame:
        """The GPS fixes, one row per receiver epoch, with the columns of
        ``crossride gps --json``: ``utc`` (datetime, UTC), ``t_s`` (logger
        clock, s), ``lat``, ``lon`` (degrees), ``speed_mps``, ``course_deg``,
        ``quality``, ``satellites``, ``hdop``, ``alt_m``, ``valid``."""
        rows = json.loads(self._native.fixes_json())
        cols = ["utc", "t_s", "lat", "lon", "speed_mps", "course_deg",
                "quality", "satellites", "hdop", "alt_m", "valid"]
        df = pd.DataFrame.from_records(rows, columns=cols)
        df["utc"] = _utc(df["utc"])
        for c in ("t_s", "lat", "lon", "speed_mps", "course_deg", "hdop", "alt_m"):
            df[c] = df[c].astype("float64")
        return df

    def __repr__(self) -> str:
        return (
            f"Capture({self.source!r}, {self.samples} samples at {self.rate_hz} Hz, "
            f"{len(self.segments)} block(s), {len(self.damage)} damage entries)"
        )


def _utc(values: "pd.Series") -> "pd.Series":
    # RFC 3339 with and without fractions: pandas 2 infers one format from
    # the first value unless told ISO 8601
    if int(pd.__version__.split(".")[0]) >= 2:
        return pd.to_datetime(values, utc=True, format="ISO8601")
    return pd.to_datetime(values, utc=True)


def _path(p: PathLike, what: str) -> str:
    try:
        return os.fspath(p)
    except TypeError:
        raise InputError(f"{what}: expected a path, got {type(p).__name__}") from None


def read_capture(
    path: PathLike,
    *,
    gps: Optional[PathLike] = None,
    columns: Union[None, str, Dict[str, str]] = None,
    device_at: str = "floor",
    imu_topic: Optional[str] = None,
    fix_topic: Optional[str] = None,
) -> Capture:
    """Read a capture: an ``.mcap`` file, a ``NAME.accel.csv`` path or the
    ``NAME`` stem of a CSV pair, or a source in another format found by its
    content (a ROS 2 bag, a phyphox or Sensor Logger export, ...), as every
    ``crossride`` command reads it. The GIL is released while it reads.

    ``gps``, ``columns``, ``device_at``, ``imu_topic`` and ``fix_topic`` are
    the CLI's ``--gps``, ``--columns`` (a ``"t_s=Time,seat=Z1,unit=g"`` map,
    or a dict of the same keys), ``--device-at`` (``"floor"`` or ``"seat"``),
    ``--imu-topic`` and ``--fix-topic``.

    A damaged but readable file is returned with what could be read; its
    :attr:`Capture.damage` ledger says what was lost.

    Raises:
        CaptureError: the file does not exist or cannot be read as a capture
            (``path`` and, where the reader stopped inside it, ``position``).
        InputError: a bad option.
    """
    if isinstance(columns, dict):
        columns = ",".join(f"{k}={v}" for k, v in columns.items())
    native = _crossride.read_capture(
        _path(path, "path"),
        gps=None if gps is None else _path(gps, "gps"),
        columns=columns,
        device_at=device_at,
        imu_topic=imu_topic,
        fix_topic=fix_topic,
    )
    return Capture(native)


def _natives(captures: Captures) -> List["_crossride.NativeCapture"]:
    """Each capture as read: a :class:`Capture` as it is, a path read now."""
    if isinstance(captures, (str, os.PathLike, Capture)):
        captures = [captures]
    out = []
    for c in captures:
        out.append(c._native if isinstance(c, Capture) else read_capture(c)._native)
    if not out:
        raise InputError("captures: at least one capture")
    return out


def _warn(messages: Sequence[str]) -> None:
    for m in messages:
        warnings.warn(m, CrossrideWarning, stacklevel=3)


def _pass_run(captures: Captures, catalog: PathLike, max_hdop: float) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    cols, text, msgs = _crossride.passes(_natives(captures), _path(catalog, "catalog"), max_hdop=max_hdop)
    report = json.loads(text)
    _warn(msgs)
    return cols, report


def passes(captures: Captures, catalog: PathLike, *, max_hdop: float = 5.0) -> pd.DataFrame:
    """Every pass of the captures over the catalogue's crossings and bumps,
    as ``crossride passes --csv`` lists them, one row per pass.

    ``captures`` is a path, a :class:`Capture`, or a list of them (paths are
    read with the default options; read other formats with
    :func:`read_capture` first). The columns are :data:`PASS_COLUMNS`: the
    CSV's, at full precision, then ``t_start_utc`` (the window's start in
    UTC on the logger's clock, as in ``passes.parquet``; NaT when unknown),
    all from the library's one table definition: floats (NaN where the
    CSV's field is empty), the closed sets (``kind``, ``direction``,
    ``speed_source``, ``comfort``, ``status``, ``reason``) as pandas
    categoricals with every name of their set, ``flags`` as the CSV's
    ``;``-separated names. ``df.attrs["captures"]`` holds each capture's
    summary (GPS latency, damage ledger) and ``df.attrs["unreached"]`` the
    places no pass reached, as in ``crossride passes --json``.

    Raises:
        CaptureError: a path that cannot be read.
        CatalogError: the catalogue cannot be read or breaks a rule.
        InputError: ``max_hdop`` not positive, no captures.

    Warns:
        CrossrideWarning: a capture whose passes could not be searched, or
            whose input was damaged (the CLI's exit code 3).
    """
    cols, report = _pass_run(captures, catalog, max_hdop)
    data = {}
    for name, kind, values, categories in cols:
        if kind == "category":
            values = pd.Categorical(values, categories=categories)
        elif kind == "timestamp_ms":
            values = pd.to_datetime(pd.array(values, dtype="Int64"), unit="ms", utc=True)
        data[name] = values
    df = pd.DataFrame(data, columns=PASS_COLUMNS)
    df.attrs["captures"] = report["captures"]
    df.attrs["unreached"] = report["unreached"]
    return df


def passes_report(captures: Captures, catalog: PathLike, *, max_hdop: float = 5.0) -> Dict[str, Any]:
    """The whole ``crossride passes --json`` report as a dict: ``passes``
    (every field of every pass), ``captures`` (per capture: GPS latency,
    fixes, damage ledger) and ``unreached``. Same arguments, exceptions and
    warnings as :func:`passes`."""
    return _pass_run(captures, catalog, max_hdop)[1]


def _model(model: Optional[Dict[str, Any]]) -> Optional[str]:
    if model is None:
        return None
    if not isinstance(model, dict):
        raise InputError("model: expected a dict such as {'extension': 'wheelbase', ...}")
    return json.dumps(model)


def calibrate(
    captures: Captures,
    catalog: PathLike,
    *,
    free: Union[str, Sequence[str]] = "Kse,cse,K1,c1,K2,M2",
    quarter_body_kg: Optional[float] = None,
    curb_weight_kg: Optional[float] = None,
    runs: int = 40,
    bootstrap: int = 200,
    seed: int = 2021,
    model: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """Fit the vehicle to the bump passes and the roughness k to the
    crossing passes: the dict ``crossride calibrate --out`` writes as
    ``calibration.json`` (same options: ``free``, ``quarter_body_kg``,
    ``curb_weight_kg``, ``runs``, ``bootstrap``, ``seed``; ``model`` a model extension as a dict,
    e.g. a diagnosis's ``model``). The GIL is released while it fits.

    Raises:
        CaptureError, CatalogError: unreadable input.
        InputError: a bad option, or passes that cannot carry a calibration
            (too few usable bump passes, ...).
        CrossrideError: the fitted vehicle cannot be simulated.
    """
    if not isinstance(free, str):
        free = ",".join(free)
    text, msgs = _crossride.calibrate(
        _natives(captures), _path(catalog, "catalog"), free=free,
        quarter_body_kg=quarter_body_kg, curb_weight_kg=curb_weight_kg, runs=runs, bootstrap=bootstrap,
        seed=seed, model=_model(model),
    )
    _warn(msgs)
    return json.loads(text)


class _CalibrationFile:
    """A calibration given as a path, or as a dict written to a temporary
    file for the library to load (as the CLI loads ``calibration.json``)."""

    def __init__(self, calibration: Union[None, PathLike, Dict[str, Any]]) -> None:
        self.given = calibration
        self.tmp: Optional[str] = None

    def __enter__(self) -> Optional[str]:
        c = self.given
        if c is None:
            return None
        if isinstance(c, dict):
            fd, self.tmp = tempfile.mkstemp(suffix=".calibration.json")
            with os.fdopen(fd, "w") as f:
                json.dump(c, f)
            return self.tmp
        return _path(c, "calibration")

    def __exit__(self, *exc: object) -> None:
        if self.tmp is not None:
            os.unlink(self.tmp)


def diagnose(
    captures: Captures,
    catalog: PathLike,
    *,
    calibration: Union[None, PathLike, Dict[str, Any]] = None,
    seed: int = 2021,
) -> Dict[str, Any]:
    """What the calibrated simulation gets wrong and why: the dict
    ``crossride diagnose --json`` prints. ``calibration`` is a
    ``calibration.json`` path or a dict from :func:`calibrate` (default:
    calibrate on the same captures). The GIL is released while it runs.

    Raises:
        CaptureError, CatalogError: unreadable input.
        InputError: an unreadable calibration, too few usable passes.
    """
    natives = _natives(captures)
    with _CalibrationFile(calibration) as cal:
        text, msgs = _crossride.diagnose(natives, _path(catalog, "catalog"), calibration=cal, seed=seed)
    _warn(msgs)
    return json.loads(text)


def survey(
    captures: Union[PathLike, Sequence[PathLike]],
    catalog: PathLike,
    *,
    calibration: Union[None, PathLike, Dict[str, Any]] = None,
    runs: int = 200,
    seed: int = 2021,
    model: Optional[Dict[str, Any]] = None,
    gps: Optional[PathLike] = None,
    columns: Union[None, str, Dict[str, str]] = None,
    device_at: str = "floor",
    imu_topic: Optional[str] = None,
    fix_topic: Optional[str] = None,
) -> Dict[str, Any]:
    """The whole survey, as ``crossride survey`` runs it: the dict its
    ``report.json`` holds (schema ``schemas/report.schema.json``). The report
    files themselves are the CLI's job. ``captures`` are paths (the survey
    reads them, with the read options of :func:`read_capture`); an
    unreadable or damaged capture makes the survey partial, not an error:
    ``complete`` is then false and ``missing`` says what and why.

    Raises:
        CatalogError: the catalogue cannot be read.
        InputError: ``runs`` below 4, an unreadable calibration file.

    Warns:
        CrossrideWarning: the survey is not complete (the CLI's exit code 3).
    """
    if isinstance(captures, (str, os.PathLike)):
        captures = [captures]
    paths = [_path(c, "captures") for c in captures]
    if isinstance(columns, dict):
        columns = ",".join(f"{k}={v}" for k, v in columns.items())
    with _CalibrationFile(calibration) as cal:
        text = _crossride.survey(
            paths, _path(catalog, "catalog"), calibration=cal, runs=runs, seed=seed,
            model=_model(model), gps=None if gps is None else _path(gps, "gps"),
            columns=columns, device_at=device_at, imu_topic=imu_topic, fix_topic=fix_topic,
        )
    report = json.loads(text)
    if not report.get("complete", True):
        what = ", ".join(f"{m['what']} {m['which']}" for m in report.get("missing", []))
        _warn([f"partial survey: missing {what}"])
    return report


def extract(
    capture: PathLike,
    catalog: PathLike,
    *,
    out: Optional[PathLike] = None,
    gps: Optional[PathLike] = None,
    columns: Union[None, str, Dict[str, str]] = None,
    device_at: str = "floor",
    imu_topic: Optional[str] = None,
    fix_topic: Optional[str] = None,
) -> Union[bytes, str]:
    """The survey's map step on one capture, as ``crossride extract`` runs
    it: the capture read, its passes found, and the stretches of record the
    calibration and the diagnosis read kept, as a pass extract (the
    ``crossride.extract/1`` MCAP file, docs/survey.md). Returns its bytes,
    or with ``out`` writes them there (atomically, never over an existing
    file) and returns the path. Captures are independent until the
    calibration pools their passes, so this runs anywhere (a Dask task);
    :func:`survey_from_extracts` is the reduce.

    An unreadable capture still gives an extract (the reduce reports it as
    the survey would) and a :class:`CrossrideWarning`.

    Raises:
        CatalogError: the catalogue cannot be read.
        InputError: bad read options, ``out`` exists.
    """
    if isinstance(columns, dict):
        columns = ",".join(f"{k}={v}" for k, v in columns.items())
    if out is not None and os.path.lexists(out):
        raise InputError(f"{os.fspath(out)}: exists: refusing to replace it", os.fspath(out))
    data, error = _crossride.extract(
        _path(capture, "capture"), _path(catalog, "catalog"),
        gps=None if gps is None else _path(gps, "gps"), columns=columns,
        device_at=device_at, imu_topic=imu_topic, fix_topic=fix_topic,
    )
    if error is not None:
        _warn([f"{os.fspath(capture)}: {error}"])
    if out is None:
        return data
    out = os.fspath(out)
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(out)), prefix=".extract-")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        # link, not rename: an extract that appeared meanwhile is not replaced
        os.link(tmp, out)
    finally:
        os.unlink(tmp)
    return out


def survey_from_extracts(
    extracts: Sequence[Union[PathLike, bytes]],
    catalog: PathLike,
    *,
    calibration: Union[None, PathLike, Dict[str, Any]] = None,
    runs: int = 200,
    seed: int = 2021,
    model: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """The survey's reduce step, as ``crossride survey --from-extracts``
    runs it: the dict ``report.json`` holds, for the extracts in the order
    given (paths, or the bytes :func:`extract` returned). The same survey as
    :func:`survey` over the captures in the same order.

    Raises:
        InputError: an extract cannot be read (its path or list index and
            the place in it), or was made with another catalogue.
        CatalogError: the catalogue cannot be read.

    Warns:
        CrossrideWarning: the survey is not complete.
    """
    items = [x if isinstance(x, bytes) else _path(x, "extracts") for x in extracts]
    with _CalibrationFile(calibration) as cal:
        text = _crossride.survey_from_extracts(
            items, _path(catalog, "catalog"), calibration=cal, runs=runs, seed=seed,
            model=_model(model),
        )
    report = json.loads(text)
    if not report.get("complete", True):
        what = ", ".join(f"{m['what']} {m['which']}" for m in report.get("missing", []))
        _warn([f"partial survey: missing {what}"])
    return report


def _signal(signal: Any) -> np.ndarray:
    x = np.ascontiguousarray(signal, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"signal: expected a 1-D array, got shape {x.shape}")
    return x


def evaluate(
    signal: Any,
    rate_hz: float,
    *,
    weighting: str = "Wk",
    method: str = "iir",
    from_s: Optional[float] = None,
    to_s: Optional[float] = None,
) -> Dict[str, Any]:
    """Every ISO 2631-1 figure of a signal (m/s², sampled at ``rate_hz``),
    as ``crossride awz --signal FILE --json`` computes it: ``a_w``, ``vdv``,
    ``mtvv``, ``mtvv_exp``, ``peak``, ``crest_factor``, ``comfort``, ...

    The whole record is weighted (``weighting``: Wk, Wd, Wf, Wc, We, Wj, Wb;
    ``method``: ``iir``, ``fft`` or ``bands``), the figures taken over the
    window ``[from_s, to_s)`` (s from the first sample; default the whole
    record). A rate below twice the weighting's band limit is weighted up to
    its Nyquist frequency and flagged (``bandwidth_limited_hz``).

    Raises:
        InputError: an unknown weighting or method, a rate that is not
            positive or too low, a record too short for the weighting's band,
            a NaN or infinite sample, an empty window, a signal not 1-D.
    """
    return json.loads(
        _crossride.evaluate(_signal(signal), float(rate_hz), weighting=weighting,
                            method=method, from_s=from_s, to_s=to_s)
    )


def awz(signal: Any, rate_hz: float, *, weighting: str = "Wk", method: str = "iir",
        from_s: Optional[float] = None, to_s: Optional[float] = None) -> float:
    """The frequency-weighted r.m.s. acceleration a_w (a_wz with Wk), m/s²;
    see :func:`evaluate` for the arguments and errors."""
    return evaluate(signal, rate_hz, weighting=weighting, method=method, from_s=from_s, to_s=to_s)["a_w"]


def vdv(signal: Any, rate_hz: float, *, weighting: str = "Wk", method: str = "iir",
        from_s: Optional[float] = None, to_s: Optional[float] = None) -> float:
    """The vibration dose value of the weighted signal, m/s^1.75; see
    :func:`evaluate`."""
    return evaluate(signal, rate_hz, weighting=weighting, method=method, from_s=from_s, to_s=to_s)["vdv"]


def mtvv(signal: Any, rate_hz: float, *, weighting: str = "Wk", method: str = "iir",
         from_s: Optional[float] = None, to_s: Optional[float] = None) -> float:
    """The maximum transient vibration value (1 s running r.m.s.) of the
    weighted signal, m/s²; see :func:`evaluate`."""
    return evaluate(signal, rate_hz, weighting=weighting, method=method, from_s=from_s, to_s=to_s)["mtvv"]


def crest_factor(signal: Any, rate_hz: float, *, weighting: str = "Wk", method: str = "iir",
                 from_s: Optional[float] = None, to_s: Optional[float] = None) -> float:
    """Peak over r.m.s. of the weighted signal; see :func:`evaluate`."""
    return evaluate(signal, rate_hz, weighting=weighting, method=method,
                    from_s=from_s, to_s=to_s)["crest_factor"]


def weigh(signal: Any, rate_hz: float, *, weighting: str = "Wk", method: str = "iir") -> np.ndarray:
    """The frequency-weighted signal of a whole record, m/s² (``iir``: the
    causal filter from a settled start, as ``scipy.signal.sosfilt`` with the
    steady-state initial conditions; ``fft`` and ``bands``: the exact
    frequency-domain weighting). Raises :class:`InputError` as
    :func:`evaluate`."""
    return _crossride.weigh(_signal(signal), float(rate_hz), weighting=weighting, method=method)


def comfort_class(a_w_mps2: float) -> Optional[str]:
    """The paper's crisp ISO 2631-1 comfort class of an a_w, as the pass
    table's ``comfort`` names it (``"a_little_uncomfortable"``); ``None``
    for NaN."""
    return _crossride.comfort_class(float(a_w_mps2))


def iso_reactions(a_w_mps2: float) -> List[str]:
    """Every ISO 2631-1 (Annex C) reaction range an a_w falls in (the ranges
    overlap: one or two names)."""
    return list(_crossride.iso_reactions(float(a_w_mps2)))
