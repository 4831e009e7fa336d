//! The damage ledger: every stretch of an input that did not become samples
//! or sentences, with its cause, where it is in the file, when it is on the
//! logger clock and what it cost.
//!
//! Costs are exact where the format allows counting them: a bad CSV row is
//! one sample; a stretch of an MCAP file that could not be read costs the
//! samples missing between the blocks read on either side of it (the stamps
//! of those blocks count them). Where nothing follows the damage (a cut
//! file), the cost is a bound or unknown, and says so.
use serde::{Deserialize, Serialize};

/// Why a stretch of the input was not read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DamageCause {
    /// The file ends early (a power cut): nothing after the cut exists.
    Truncated,
    /// A chunk whose records do not match the CRC it carries. What still
    /// parses is kept and counted as suspect; what does not is lost.
    ChunkCrc,
    /// A chunk whose header or compressed data cannot be decoded: skipped.
    ChunkUndecodable,
    /// Bytes between records that do not frame as a record (a bad length,
    /// an unknown opcode); reading resumed at the next record that parses.
    BadRecord,
    /// A message whose payload is not what its topic's schema says.
    BadMessage,
    /// A sample stamp that is not finite, negative, or jumps implausibly far.
    BadStamp,
    /// A stamp before the previous sample's.
    TimeBackwards,
    /// A stamp equal to the previous sample's.
    RepeatedStamp,
    /// A block whose `rate_hz` differs from the capture's sample rate.
    RateMismatch,
    /// A CSV row with a field that is not a number (or NaN, or empty).
    BadValue,
    /// A CSV row with the wrong number of fields.
    BadRow,
    /// A message on a channel id that no channel record declares.
    UndeclaredChannel,
    /// The data section's CRC does not match (the damage is outside the
    /// chunks when every chunk passed its own CRC).
    DataCrc,
    /// The summary section is damaged or missing; the data section was
    /// scanned instead, so nothing was lost by it.
    SummaryDamaged,
}

impl DamageCause {
    /// The snake_case name used in the JSON outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            DamageCause::Truncated => "truncated",
            DamageCause::ChunkCrc => "chunk_crc",
            DamageCause::ChunkUndecodable => "chunk_undecodable",
            DamageCause::BadRecord => "bad_record",
            DamageCause::BadMessage => "bad_message",
            DamageCause::BadStamp => "bad_stamp",
            DamageCause::TimeBackwards => "time_backwards",
            DamageCause::RepeatedStamp => "repeated_stamp",
            DamageCause::RateMismatch => "rate_mismatch",
            DamageCause::BadValue => "bad_value",
            DamageCause::BadRow => "bad_row",
            DamageCause::UndeclaredChannel => "undeclared_channel",
            DamageCause::DataCrc => "data_crc",
            DamageCause::SummaryDamaged => "summary_damaged",
        }
    }
}

/// How many samples (or sentences) a damaged stretch cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Loss {
    /// Exactly this many.
    Exact(u64),
    /// At most this many.
    AtMost(u64),
    /// The file does not say (nothing after a cut tells how much followed).
    Unknown,
}

impl Loss {
    /// The exact count, if known.
    pub fn exact(self) -> Option<u64> {
        match self {
            Loss::Exact(n) => Some(n),
            _ => None,
        }
    }

    /// The largest count it can be, if bounded.
    pub fn upper(self) -> Option<u64> {
        match self {
            Loss::Exact(n) | Loss::AtMost(n) => Some(n),
            Loss::Unknown => None,
        }
    }

    fn text(self, what: &str) -> String {
        match self {
            Loss::Exact(n) => format!("{n} {what}"),
            Loss::AtMost(n) => format!("at most {n} {what}"),
            Loss::Unknown => format!("unknown {what}"),
        }
    }
}

/// One entry of the ledger.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DamageEntry {
    /// Why.
    pub cause: DamageCause,
    /// File it is in.
    pub file: String,
    /// Byte range in the file, `[start, end)`, where known.
    pub bytes: Option<[u64; 2]>,
    /// Line range in the file (1-based, inclusive), for text files.
    pub lines: Option<[u64; 2]>,
    /// Logger-time range it affects, s, where known.
    pub t_s: Option<[f64; 2]>,
    /// Samples (per channel) lost.
    pub samples_lost: Loss,
    /// Samples read from the damaged stretch and kept, but not vouched for
    /// (a chunk whose CRC failed but whose records still parse).
    pub samples_suspect: u64,
    /// GPS sentences lost.
    pub sentences_lost: Loss,
    /// What the decoder said, quoting at most 80 characters of the input.
    pub detail: String,
}

impl DamageEntry {
    /// An entry with no cost yet (the reader fills in what it learns).
    pub fn new(cause: DamageCause, file: &str, detail: impl Into<String>) -> Self {
        DamageEntry {
            cause,
            file: file.to_string(),
            bytes: None,
            lines: None,
            t_s: None,
            samples_lost: Loss::Exact(0),
            samples_suspect: 0,
            sentences_lost: Loss::Exact(0),
            detail: detail.into(),
        }
    }

    /// Where it is, as a person reads it: `bytes 100-200`, `line 12`.
    pub fn position(&self) -> String {
        match (self.lines, self.bytes) {
            (Some([a, b]), _) if a == b => format!("line {a}"),
            (Some([a, b]), _) => format!("lines {a}-{b}"),
            (None, Some([a, b])) if b <= a + 1 => format!("byte {a}"),
            (None, Some([a, b])) => format!("bytes {a}-{b}"),
            (None, None) => "whole file".into(),
        }
    }

    /// Whether the entry touches logger time `[t_a_s, t_b_s]`.
    pub fn overlaps(&self, t_a_s: f64, t_b_s: f64) -> bool {
        self.t_s.is_some_and(|[a, b]| a <= t_b_s && b >= t_a_s)
    }

    /// Whether the entry cost or taints anything (a summary that was
    /// replaced by a scan, with nothing lost, does not).
    pub fn costs(&self) -> bool {
        self.samples_lost != Loss::Exact(0)
            || self.sentences_lost != Loss::Exact(0)
            || self.samples_suspect > 0
            || matches!(
                self.cause,
                DamageCause::Truncated | DamageCause::DataCrc | DamageCause::ChunkCrc
            )
    }

    /// One line for people.
    pub fn human(&self) -> String {
        let mut s = format!(
            "{}: {}: {}: {}",
            self.file,
            self.position(),
            self.cause.as_str(),
            quote(&self.detail, 200)
        );
        if let Some([a, b]) = self.t_s {
            s.push_str(&format!(" (t_s {a:.3} to {b:.3})"));
        }
        s.push_str(&format!("; lost {}", self.samples_lost.text("samples")));
        if self.sentences_lost != Loss::Exact(0) {
            s.push_str(&format!(", {}", self.sentences_lost.text("sentences")));
        }
        if self.samples_suspect > 0 {
            s.push_str(&format!(
                "; {} samples kept as suspect",
                self.samples_suspect
            ));
        }
        s
    }
}

/// Totals of a ledger.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Default, serde::Deserialize)]
pub struct DamageTotals {
    /// Samples lost, counted exactly.
    pub samples_lost_exact: u64,
    /// Further samples lost, at most (entries with a bound).
    pub samples_lost_at_most: u64,
    /// Entries whose cost the file does not tell.
    pub unknown: usize,
    /// Samples kept but not vouched for.
    pub samples_suspect: u64,
}

/// Add up a ledger.
pub fn totals(entries: &[DamageEntry]) -> DamageTotals {
    let mut t = DamageTotals::default();
    for e in entries {
        match e.samples_lost {
            Loss::Exact(n) => t.samples_lost_exact += n,
            Loss::AtMost(n) => t.samples_lost_at_most += n,
            Loss::Unknown => t.unknown += 1,
        }
        t.samples_suspect += e.samples_suspect;
    }
    t
}

/// `text` cut to at most `max` characters, control characters escaped, so
/// that a message cannot quote kilobytes of NUL bytes.
pub fn quote(text: &str, max: usize) -> String {
    let mut out = String::new();
    let mut n = 0;
    for c in text.chars() {
        let piece: String = if c.is_control() {
            c.escape_default().collect()
        } else {
            c.to_string()
        };
        n += piece.chars().count();
        if n > max {
            out.push('…');
            break;
        }
        out.push_str(&piece);
    }
    out
}

/// Bytes of input quoted for a message: at most 80 characters.
pub fn quote_bytes(b: &[u8]) -> String {
    let cut = &b[..b.len().min(160)];
    quote(&String::from_utf8_lossy(cut), 80)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_is_bounded_and_escapes_controls() {
        let nul = vec![0u8; 4096];
        let q = quote_bytes(&nul);
        assert!(q.chars().count() <= 81, "{}", q.len());
        assert!(!q.contains('\0'));
        assert_eq!(quote("abc", 80), "abc");
        assert_eq!(quote(&"9".repeat(309), 80).chars().count(), 81);
    }

    #[test]
    fn totals_keep_exact_bounded_and_unknown_apart() {
        let mut a = DamageEntry::new(DamageCause::BadValue, "f", "x");
        a.samples_lost = Loss::Exact(3);
        let mut b = a.clone();
        b.samples_lost = Loss::AtMost(100);
        let mut c = a.clone();
        c.samples_lost = Loss::Unknown;
        c.samples_suspect = 7;
        let t = totals(&[a, b, c]);
        assert_eq!(
            (
                t.samples_lost_exact,
                t.samples_lost_at_most,
                t.unknown,
                t.samples_suspect
            ),
            (3, 100, 1, 7)
        );
    }

    #[test]
    fn loss_serialises_as_documented() {
        assert_eq!(
            serde_json::to_string(&Loss::Exact(5)).unwrap(),
            r#"{"exact":5}"#
        );
        assert_eq!(
            serde_json::to_string(&Loss::Unknown).unwrap(),
            r#""unknown""#
        );
        let e = DamageEntry::new(DamageCause::ChunkCrc, "f.mcap", "crc");
        let v = serde_json::to_value(&e).unwrap();
        assert_eq!(v["cause"], "chunk_crc");
        assert_eq!(DamageCause::ChunkCrc.as_str(), "chunk_crc");
    }
}
