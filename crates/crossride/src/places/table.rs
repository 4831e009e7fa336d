//! The pass table: one row per pass, the columns of `crossride passes
//! --csv` / `--parquet` and the survey's `passes.csv` / `passes.parquet`,
//! defined once ([`passes_table`]) for both files.
use crate::columns::Table;
use crate::places::{CaptureSummary, Direction, PassRecord, RejectReason};
use std::collections::HashMap;

pub use crate::columns::{csv_field, fixed_or_empty};

fn names<T: Copy>(all: &[T], name: fn(T) -> &'static str) -> Vec<&'static str> {
    all.iter().map(|&v| name(v)).collect()
}

/// The pass table's columns: the CSV's, then `t_start_utc` (Parquet only):
/// the window's start as UTC on the logger's clock, the capture's
/// `logger_start_utc` plus `t_start_s`, null when either is unknown.
/// `logger_start_ms` gives a capture's start (ms since the Unix epoch) by
/// its source, as [`logger_starts`] collects them.
pub fn passes_table<'a>(
    logger_start_ms: impl Fn(&str) -> Option<i64> + 'a,
) -> Table<'a, PassRecord> {
    use crate::comfort::classes::ComfortClass;
    use crate::places::{PassStatus, PlaceType, SpeedSource};
    let dir = |d: Direction| match d {
        Direction::Forward => "forward",
        Direction::Backward => "backward",
    };
    Table::new()
        .text("capture", |p: &PassRecord| p.capture.clone())
        .text("place_id", |p: &PassRecord| p.place_id.clone())
        .category(
            "kind",
            names(PlaceType::ALL, PlaceType::as_str),
            |p: &PassRecord| Some(p.kind.as_str()),
        )
        .category(
            "direction",
            vec!["forward", "backward"],
            move |p: &PassRecord| Some(dir(p.direction)),
        )
        .float("t_start_s", Some(4), |p: &PassRecord| p.t_start_s)
        .float("t_end_s", Some(4), |p: &PassRecord| p.t_end_s)
        .float("speed_kmh", Some(2), |p: &PassRecord| p.speed_kmh)
        .category(
            "speed_source",
            names(SpeedSource::ALL, SpeedSource::as_str),
            |p: &PassRecord| Some(p.speed_source.as_str()),
        )
        .float("speed_gps_kmh", Some(2), |p: &PassRecord| p.speed_gps_kmh)
        .float("awz_seat", Some(4), |p: &PassRecord| p.awz_seat_mps2)
        .float("aw_floor", Some(4), |p: &PassRecord| p.aw_floor_mps2)
        .float("vdv_seat", Some(4), |p: &PassRecord| p.vdv_seat_m_s175)
        .float("mtvv_seat", Some(4), |p: &PassRecord| p.mtvv_seat_mps2)
        .float("crest_seat", Some(2), |p: &PassRecord| p.crest_seat)
        .category(
            "comfort",
            names(&ComfortClass::ALL, ComfortClass::as_str),
            |p: &PassRecord| p.comfort.map(|c| c.as_str()),
        )
        .category(
            "status",
            names(PassStatus::ALL, PassStatus::as_str),
            |p: &PassRecord| Some(p.status.as_str()),
        )
        .category(
            "reason",
            names(RejectReason::ALL, RejectReason::as_str),
            |p: &PassRecord| p.reason.map(RejectReason::as_str),
        )
        // a set of flags, written as the CSV writes it (`dropout;clipped`)
        .text("flags", |p: &PassRecord| {
            crate::places::join_flags(&p.flags, ";")
        })
        .float("alignment_shift_m", Some(3), |p: &PassRecord| {
            p.alignment_shift_m
        })
        .timestamp_ms("t_start_utc", move |p: &PassRecord| {
            let t = p.t_start_s.filter(|t| t.is_finite())?;
            Some(logger_start_ms(&p.capture)? + (t * 1000.0).round() as i64)
        })
}

/// Each capture's logger start, ms since the Unix epoch, by its source,
/// for [`passes_table`]: the summaries' `logger_start_utc_ms` where known.
pub fn logger_starts<'s>(
    summaries: impl IntoIterator<Item = &'s CaptureSummary>,
) -> HashMap<String, i64> {
    summaries
        .into_iter()
        .filter_map(|s| Some((s.capture.clone(), s.logger_start_utc_ms?)))
        .collect()
}

/// The CSV header (the columns in order).
pub fn csv_header() -> String {
    passes_table(|_| None).csv_header()
}

/// One CSV row of a pass.
pub fn csv_row(p: &PassRecord) -> String {
    passes_table(|_| None).csv_row(p)
}

/// The whole CSV of `passes`: header and rows, each line ended by `\n`.
pub fn passes_csv<'r>(passes: impl IntoIterator<Item = &'r PassRecord>) -> String {
    passes_table(|_| None).csv(passes)
}

/// `passes` as a Parquet file, `summaries` giving each capture's start
/// for `t_start_utc`.
///
/// # Errors
/// [`crate::columns::TableError`] from the encoder.
pub fn passes_parquet<'s>(
    passes: &[PassRecord],
    summaries: impl IntoIterator<Item = &'s CaptureSummary>,
) -> Result<Vec<u8>, crate::columns::TableError> {
    let starts = logger_starts(summaries);
    passes_table(move |c| starts.get(c).copied()).parquet(passes)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rejected() -> PassRecord {
        PassRecord {
            capture: "x,y".into(),
            place_id: "C1".into(),
            kind: crate::places::PlaceType::Crossing,
            direction: crate::places::Direction::Forward,
            t_start_s: Some(1.0),
            t_end_s: Some(2.0),
            speed_kmh: Some(30.0),
            speed_source: crate::places::SpeedSource::Rails,
            speed_gps_kmh: None,
            speed_align_kmh: None,
            awz_seat_mps2: None,
            aw_floor_mps2: None,
            vdv_seat_m_s175: None,
            mtvv_seat_mps2: None,
            crest_seat: None,
            comfort: None,
            status: crate::places::PassStatus::Rejected,
            reason: Some(crate::places::RejectReason::DropoutInWindow),
            flags: vec![
                crate::places::PassFlag::Dropout,
                crate::places::PassFlag::Clipped,
            ],
            alignment_shift_m: None,
            alignment_rho: None,
            t_start_gps_s: None,
            speed_sd_pct: None,
            awz_sd_pct: None,
        }
    }

    #[test]
    fn csv_row_has_a_field_per_header_column() {
        let p = rejected();
        let row = csv_row(&p);
        assert!(row.starts_with("\"x,y\",C1,crossing,forward,1.0000,2.0000,30.00,rails"));
        assert!(row.contains(",rejected,dropout_in_window,dropout;clipped,"));
        // The quoted capture holds one comma: one more than the header's.
        assert_eq!(
            row.matches(',').count(),
            csv_header().matches(',').count() + 1
        );
    }

    /// The header as `passes --csv` has always written it (the golden
    /// files hold it too): a column renamed or moved in the table fails here.
    #[test]
    fn header_is_the_published_one() {
        assert_eq!(
            csv_header(),
            "capture,place_id,kind,direction,t_start_s,t_end_s,speed_kmh,speed_source,speed_gps_kmh,awz_seat,aw_floor,vdv_seat,mtvv_seat,crest_seat,comfort,status,reason,flags,alignment_shift_m"
        );
    }

    #[test]
    fn parquet_columns_are_the_csv_s_then_t_start_utc() {
        use arrow_array::cast::AsArray;
        use arrow_array::types::{Int32Type, TimestampMillisecondType};
        use arrow_array::Array;
        let p = rejected();
        // 2021-06-14T09:30:00.000Z
        let start = 1_623_663_000_000;
        let t = passes_table(|c| (c == "x,y").then_some(start));
        let b = t.record_batch(std::slice::from_ref(&p)).unwrap();
        let names: Vec<&str> = b
            .schema_ref()
            .fields()
            .iter()
            .map(|f| f.name().as_str())
            .collect();
        assert_eq!(names.join(","), format!("{},t_start_utc", csv_header()));
        // the reason is a dictionary of every reason, dropout_in_window among them
        let reason = b.column(16).as_dictionary::<Int32Type>();
        let values = reason.values().as_string::<i32>();
        assert_eq!(values.len(), RejectReason::ALL.len());
        assert_eq!(
            values.value(reason.keys().value(0) as usize),
            "dropout_in_window"
        );
        // no comfort class: the CSV's empty cell is a null
        assert!(b.column(14).is_null(0));
        assert!(b.column(9).is_null(0), "awz_seat");
        // t_start_s 1.0 s after the start
        let ts = b.column(19).as_primitive::<TimestampMillisecondType>();
        assert_eq!(ts.value(0), start + 1000);
        // an unknown start is a null, not a date in 1970
        let b = passes_table(|_| None)
            .record_batch(std::slice::from_ref(&p))
            .unwrap();
        assert!(b.column(19).is_null(0));
    }
}
