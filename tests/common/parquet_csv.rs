//! A Parquet file read back with the parquet crate's Arrow reader and held
//! to a CSV cell by cell: the same columns in the same order, the same
//! number of rows, text and categories equal, numbers equal to the CSV's
//! printed precision, an empty cell a null and a null an empty cell.
//! Included by `parquet_outputs.rs` and `golden_outputs.rs` (`#[path]`).
#![allow(dead_code)]

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, Int32Type, Int64Type, TimestampMillisecondType};
use arrow_array::{Array, RecordBatch};
use arrow_schema::{DataType, Schema, TimeUnit};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::Path;

/// Every batch of the file, and its schema.
pub fn read(path: &Path) -> (Schema, Vec<RecordBatch>) {
    let f = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let b = ParquetRecordBatchReaderBuilder::try_new(f)
        .unwrap_or_else(|e| panic!("{}: not Parquet: {e}", path.display()));
    let schema = b.schema().as_ref().clone();
    let batches: Vec<RecordBatch> = b
        .build()
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (schema, batches)
}

/// A CSV as header and rows of fields (RFC 4180 quotes undone).
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let mut lines = text.lines();
    let header = fields(lines.next().expect("a header"));
    let rows = lines.map(fields).collect();
    (header, rows)
}

fn fields(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// What a column's Arrow type must be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Want {
    /// Utf8, never null.
    Text,
    /// Dictionary(Int32, Utf8).
    Category,
    /// Float64.
    Float,
    /// Int64, never null.
    Int,
}

impl Want {
    fn data_type(self) -> DataType {
        match self {
            Want::Text => DataType::Utf8,
            Want::Category => {
                DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8))
            }
            Want::Float => DataType::Float64,
            Want::Int => DataType::Int64,
        }
    }
}

/// The UTC millisecond timestamp type of `t_start_utc`.
pub fn utc_ms() -> DataType {
    DataType::Timestamp(TimeUnit::Millisecond, Some("UTC".into()))
}

/// Hold the Parquet file at `path` to `csv`: its first columns are the
/// CSV's, by name and in order, each of the type `want(name)` gives;
/// `extra` are the names of the columns after them. Returns the batches
/// for further checks.
pub fn assert_matches_csv(
    path: &Path,
    csv: &str,
    want: impl Fn(&str) -> Want,
    extra: &[&str],
) -> Vec<RecordBatch> {
    let (schema, batches) = read(path);
    let (header, rows) = parse_csv(csv);
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    let mut expected: Vec<&str> = header.iter().map(String::as_str).collect();
    expected.extend(extra);
    assert_eq!(names, expected, "{}: columns", path.display());
    let n: usize = batches.iter().map(|b| b.num_rows()).sum();
    assert_eq!(n, rows.len(), "{}: rows", path.display());
    assert!(n > 0, "{}: no rows to compare", path.display());
    for (j, name) in header.iter().enumerate() {
        let w = want(name);
        assert_eq!(
            schema.field(j).data_type(),
            &w.data_type(),
            "{}: type of {name}",
            path.display()
        );
        let mut i = 0;
        for b in &batches {
            let col = b.column(j);
            for k in 0..b.num_rows() {
                let cell = rows[i][j].as_str();
                let at = format!("{}: row {} column {name}", path.display(), i + 1);
                check_cell(col.as_ref(), k, w, cell, &at);
                i += 1;
            }
        }
    }
    batches
}

fn check_cell(col: &dyn Array, k: usize, w: Want, cell: &str, at: &str) {
    if col.is_null(k) {
        assert!(
            cell.is_empty() && matches!(w, Want::Category | Want::Float),
            "{at}: null in Parquet, {cell:?} in the CSV"
        );
        return;
    }
    match w {
        Want::Text => assert_eq!(col.as_string::<i32>().value(k), cell, "{at}"),
        Want::Category => {
            let d = col.as_dictionary::<Int32Type>();
            let v = d.values().as_string::<i32>();
            assert_eq!(v.value(d.keys().value(k) as usize), cell, "{at}");
        }
        Want::Int => assert_eq!(
            col.as_primitive::<Int64Type>().value(k).to_string(),
            cell,
            "{at}"
        ),
        Want::Float => {
            let v = col.as_primitive::<Float64Type>().value(k);
            assert!(!cell.is_empty(), "{at}: {v} in Parquet, empty in the CSV");
            let c: f64 = cell
                .parse()
                .unwrap_or_else(|e| panic!("{at}: {cell:?}: {e}"));
            // within half a unit of the CSV's last printed decimal
            let decimals = cell.split_once('.').map_or(0, |(_, d)| d.len()) as i32;
            let tol = 0.5 * 10f64.powi(-decimals) * (1.0 + 1e-9) + f64::EPSILON * c.abs();
            assert!(
                (v - c).abs() <= tol,
                "{at}: {v} in Parquet, {cell} in the CSV"
            );
        }
    }
}

/// The batches' column `j` as UTC milliseconds, nulls as None, after
/// checking that it is of that type.
pub fn timestamps(batches: &[RecordBatch], j: usize) -> Vec<Option<i64>> {
    assert_eq!(batches[0].schema().field(j).data_type(), &utc_ms());
    batches
        .iter()
        .flat_map(|b| {
            let a = b.column(j).as_primitive::<TimestampMillisecondType>();
            (0..a.len())
                .map(|k| (!a.is_null(k)).then(|| a.value(k)))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The expected types of the pass table's columns (docs/passes.md).
pub fn passes_types(name: &str) -> Want {
    match name {
        "capture" | "place_id" | "flags" => Want::Text,
        "kind" | "direction" | "speed_source" | "comfort" | "status" | "reason" => Want::Category,
        _ => Want::Float,
    }
}

/// The expected types of the crossings table's columns (docs/survey.md).
pub fn crossings_types(name: &str) -> Want {
    match name {
        "id" | "name" => Want::Text,
        "tracks" | "passes_used" | "passes_rejected" | "priority_rank" => Want::Int,
        "rated_severity" | "estimated_severity" | "k_source" => Want::Category,
        n if n.starts_with("comfort_") => Want::Category,
        _ => Want::Float,
    }
}
