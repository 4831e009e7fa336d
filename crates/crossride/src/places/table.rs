//! The pass table as CSV: one row per pass, the columns of
//! `crossride passes --csv` and the survey's `passes.csv`.
use crate::places::{PassRecord, RejectReason};

/// `x` with `digits` decimals, or the empty field when there is none.
pub fn fixed_or_empty(x: Option<f64>, digits: usize) -> String {
    x.map_or(String::new(), |v| format!("{v:.digits$}"))
}

/// CSV columns, in order.
pub const CSV_HEADER: &str = "capture,place_id,kind,direction,t_start_s,t_end_s,speed_kmh,speed_source,speed_gps_kmh,awz_seat,aw_floor,vdv_seat,mtvv_seat,crest_seat,comfort,status,reason,flags,alignment_shift_m";

/// `s` as one CSV field: quoted, inner quotes doubled, when it holds a
/// comma, a quote or a line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// One CSV row of a pass.
pub fn csv_row(p: &PassRecord) -> String {
    let dir = match p.direction {
        crate::places::Direction::Forward => "forward",
        crate::places::Direction::Backward => "backward",
    };
    [
        csv_field(&p.capture),
        csv_field(&p.place_id),
        p.kind.as_str().into(),
        dir.into(),
        fixed_or_empty(p.t_start_s, 4),
        fixed_or_empty(p.t_end_s, 4),
        fixed_or_empty(p.speed_kmh, 2),
        p.speed_source.as_str().into(),
        fixed_or_empty(p.speed_gps_kmh, 2),
        fixed_or_empty(p.awz_seat_mps2, 4),
        fixed_or_empty(p.aw_floor_mps2, 4),
        fixed_or_empty(p.vdv_seat_m_s175, 4),
        fixed_or_empty(p.mtvv_seat_mps2, 4),
        fixed_or_empty(p.crest_seat, 2),
        p.comfort.map_or("", |c| c.as_str()).into(),
        p.status.as_str().into(),
        p.reason.map_or("", RejectReason::as_str).into(),
        crate::places::join_flags(&p.flags, ";"),
        fixed_or_empty(p.alignment_shift_m, 3),
    ]
    .join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_row_has_a_field_per_header_column() {
        let p = PassRecord {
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
        };
        let row = csv_row(&p);
        assert!(row.starts_with("\"x,y\",C1,crossing,forward,1.0000,2.0000,30.00,rails"));
        assert!(row.contains(",rejected,dropout_in_window,dropout;clipped,"));
        // The quoted capture holds one comma: one more than the header's.
        assert_eq!(
            row.matches(',').count(),
            CSV_HEADER.matches(',').count() + 1
        );
    }
}
