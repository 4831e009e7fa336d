//! A table as typed columns, from which both its CSV and its Parquet file
//! are written: one list of columns (name, type, how a record gives the
//! cell), so that the two files cannot disagree on a column's name, order or
//! value. A leaf, like [`crate::figure`]: `places::table` defines the passes
//! table with it and `report::files` the crossings table.
//!
//! The types, and what each is in the two files:
//!
//! | [`Get`] | CSV cell | Arrow / Parquet |
//! | --- | --- | --- |
//! | `Text` | the text, quoted when it holds `,` `"` or a line break | `Utf8`, not null |
//! | `Category` | the name, or empty | `Dictionary(Int32, Utf8)`, null when empty; the dictionary is the whole closed set in its order, so a reader sees every possible value, not only those present |
//! | `Float` | `digits` decimals (or the shortest text that reads back exactly), empty for none | `Float64`, null for none |
//! | `Int` | the integer | `Int64`, not null |
//! | `TimestampMs` | (Parquet only) | `Timestamp(Millisecond, "UTC")`, null for none |

use arrow_array::types::Int32Type;
use arrow_array::{
    ArrayRef, DictionaryArray, Float64Array, Int32Array, Int64Array, RecordBatch, StringArray,
    TimestampMillisecondArray,
};
use arrow_schema::{DataType, Field, Schema, TimeUnit};
use std::sync::Arc;

/// A record's cell of type `T`.
pub type Cell<'a, R, T> = Box<dyn Fn(&R) -> T + 'a>;

/// How a record gives a column's cell, by the column's type.
pub enum Get<'a, R> {
    /// Free text.
    Text(Cell<'a, R, String>),
    /// One name of the closed set `names`, or none (an empty cell).
    Category {
        /// Every name the column can hold, in the set's order.
        names: Vec<&'static str>,
        /// The record's name.
        get: Cell<'a, R, Option<&'static str>>,
    },
    /// A number printed with `digits` decimals (`None`: Rust's shortest
    /// text that reads back to the same f64), or none (an empty cell).
    Float {
        /// Decimals of the CSV cell.
        digits: Option<usize>,
        /// The record's value.
        get: Cell<'a, R, Option<f64>>,
    },
    /// A count.
    Int(Cell<'a, R, i64>),
    /// An instant, milliseconds since 1970-01-01T00:00:00Z; only in the
    /// Parquet file (adding a column to the CSV would change a format
    /// that scripts read by position).
    TimestampMs(Cell<'a, R, Option<i64>>),
}

/// One column: its name and its cells.
pub struct Column<'a, R> {
    /// The header.
    pub name: String,
    /// The cells.
    pub get: Get<'a, R>,
}

/// The columns of a table of records `R`, in order.
pub struct Table<'a, R> {
    /// In order.
    pub columns: Vec<Column<'a, R>>,
}

/// A table that could not be encoded as Parquet.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// A category column was given a name outside its closed set (a bug:
    /// the set is the enum's every value).
    #[error("column {column}: {value:?} is not one of its names {names:?}")]
    NotInSet {
        /// The column.
        column: String,
        /// The value.
        value: String,
        /// The set.
        names: Vec<&'static str>,
    },
    /// Arrow refused the arrays.
    #[error("arrow: {0}")]
    Arrow(#[from] arrow_schema::ArrowError),
    /// The Parquet writer failed.
    #[error("parquet: {0}")]
    Parquet(#[from] parquet::errors::ParquetError),
}

/// `s` as one CSV field: quoted, inner quotes doubled, when it holds a
/// comma, a quote or a line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `x` with `digits` decimals, or the empty field when there is none.
pub fn fixed_or_empty(x: Option<f64>, digits: usize) -> String {
    x.map_or(String::new(), |v| format!("{v:.digits$}"))
}

impl<R> Default for Table<'_, R> {
    fn default() -> Self {
        Table {
            columns: Vec::new(),
        }
    }
}

impl<'a, R> Table<'a, R> {
    /// No columns yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a text column.
    pub fn text(mut self, name: impl Into<String>, get: impl Fn(&R) -> String + 'a) -> Self {
        self.push(name, Get::Text(Box::new(get)));
        self
    }

    /// Add a category column of the closed set `names`.
    pub fn category(
        mut self,
        name: impl Into<String>,
        names: Vec<&'static str>,
        get: impl Fn(&R) -> Option<&'static str> + 'a,
    ) -> Self {
        self.push(
            name,
            Get::Category {
                names,
                get: Box::new(get),
            },
        );
        self
    }

    /// Add a number column printed with `digits` decimals (`None`: shortest
    /// exact text).
    pub fn float(
        mut self,
        name: impl Into<String>,
        digits: Option<usize>,
        get: impl Fn(&R) -> Option<f64> + 'a,
    ) -> Self {
        self.push(
            name,
            Get::Float {
                digits,
                get: Box::new(get),
            },
        );
        self
    }

    /// Add a count column.
    pub fn int(mut self, name: impl Into<String>, get: impl Fn(&R) -> i64 + 'a) -> Self {
        self.push(name, Get::Int(Box::new(get)));
        self
    }

    /// Add a timestamp column (Parquet only).
    pub fn timestamp_ms(
        mut self,
        name: impl Into<String>,
        get: impl Fn(&R) -> Option<i64> + 'a,
    ) -> Self {
        self.push(name, Get::TimestampMs(Box::new(get)));
        self
    }

    fn push(&mut self, name: impl Into<String>, get: Get<'a, R>) {
        self.columns.push(Column {
            name: name.into(),
            get,
        });
    }

    fn csv_columns(&self) -> impl Iterator<Item = &Column<'a, R>> {
        self.columns
            .iter()
            .filter(|c| !matches!(c.get, Get::TimestampMs(_)))
    }

    /// The CSV header line (no line end).
    pub fn csv_header(&self) -> String {
        self.csv_columns()
            .map(|c| c.name.as_str())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// One CSV row (no line end).
    pub fn csv_row(&self, r: &R) -> String {
        self.csv_columns()
            .map(|c| match &c.get {
                Get::Text(g) => csv_field(&g(r)),
                Get::Category { get, .. } => get(r).unwrap_or("").to_string(),
                Get::Float {
                    digits: Some(d),
                    get,
                } => fixed_or_empty(get(r), *d),
                Get::Float { digits: None, get } => get(r).map_or(String::new(), |v| v.to_string()),
                Get::Int(g) => g(r).to_string(),
                Get::TimestampMs(_) => unreachable!("not a CSV column"),
            })
            .collect::<Vec<_>>()
            .join(",")
    }

    /// The whole CSV: the header and one row per record, each line ended
    /// by `\n`.
    pub fn csv<'r>(&self, rows: impl IntoIterator<Item = &'r R>) -> String
    where
        R: 'r,
    {
        let mut s = self.csv_header();
        s.push('\n');
        for r in rows {
            s += &self.csv_row(r);
            s.push('\n');
        }
        s
    }

    /// The Arrow schema: every column, the Parquet-only ones included.
    pub fn schema(&self) -> Schema {
        let fields: Vec<Field> = self
            .columns
            .iter()
            .map(|c| {
                let (t, nullable) = match &c.get {
                    Get::Text(_) => (DataType::Utf8, false),
                    Get::Category { .. } => (
                        DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8)),
                        true,
                    ),
                    Get::Float { .. } => (DataType::Float64, true),
                    Get::Int(_) => (DataType::Int64, false),
                    Get::TimestampMs(_) => (
                        DataType::Timestamp(TimeUnit::Millisecond, Some("UTC".into())),
                        true,
                    ),
                };
                Field::new(&c.name, t, nullable)
            })
            .collect();
        Schema::new(fields)
    }

    /// The records as one Arrow record batch.
    ///
    /// # Errors
    /// [`TableError::NotInSet`] for a category name outside its set;
    /// [`TableError::Arrow`] if Arrow refuses the arrays.
    pub fn record_batch(&self, rows: &[R]) -> Result<RecordBatch, TableError> {
        let mut arrays: Vec<ArrayRef> = Vec::with_capacity(self.columns.len());
        for c in &self.columns {
            let a: ArrayRef = match &c.get {
                Get::Text(g) => Arc::new(StringArray::from_iter_values(rows.iter().map(g))),
                Get::Category { names, get } => {
                    let keys = rows
                        .iter()
                        .map(|r| {
                            get(r)
                                .map(|v| {
                                    names
                                        .iter()
                                        .position(|n| *n == v)
                                        .map(|i| i as i32)
                                        .ok_or_else(|| TableError::NotInSet {
                                            column: c.name.clone(),
                                            value: v.to_string(),
                                            names: names.clone(),
                                        })
                                })
                                .transpose()
                        })
                        .collect::<Result<Int32Array, _>>()?;
                    let values: ArrayRef = Arc::new(StringArray::from_iter_values(names));
                    Arc::new(DictionaryArray::<Int32Type>::try_new(keys, values)?)
                }
                Get::Float { get, .. } => Arc::new(rows.iter().map(get).collect::<Float64Array>()),
                Get::Int(g) => Arc::new(Int64Array::from_iter_values(rows.iter().map(g))),
                Get::TimestampMs(g) => Arc::new(
                    rows.iter()
                        .map(g)
                        .collect::<TimestampMillisecondArray>()
                        .with_timezone("UTC"),
                ),
            };
            arrays.push(a);
        }
        Ok(RecordBatch::try_new(Arc::new(self.schema()), arrays)?)
    }

    /// The records as a Parquet file (one row group, zstd), with the Arrow
    /// schema in its metadata so that an Arrow reader gets the
    /// dictionaries and the time zone back as written.
    ///
    /// # Errors
    /// [`TableError`] as [`Table::record_batch`], or from the writer.
    pub fn parquet(&self, rows: &[R]) -> Result<Vec<u8>, TableError> {
        use parquet::arrow::ArrowWriter;
        use parquet::basic::{Compression, ZstdLevel};
        use parquet::file::properties::WriterProperties;
        let batch = self.record_batch(rows)?;
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .build();
        let mut out = Vec::new();
        let mut w = ArrowWriter::try_new(&mut out, batch.schema(), Some(props))?;
        w.write(&batch)?;
        w.close()?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow_array::Array;

    struct Row {
        name: &'static str,
        cat: Option<&'static str>,
        x: Option<f64>,
        n: i64,
        t: Option<i64>,
    }

    fn table() -> Table<'static, Row> {
        Table::new()
            .text("name", |r: &Row| r.name.to_string())
            .category("cat", vec!["a", "b", "c"], |r: &Row| r.cat)
            .float("x", Some(2), |r: &Row| r.x)
            .float("y", None, |r: &Row| r.x)
            .int("n", |r: &Row| r.n)
            .timestamp_ms("t", |r: &Row| r.t)
    }

    fn rows() -> Vec<Row> {
        vec![
            Row {
                name: "p,q",
                cat: Some("c"),
                x: Some(1.0 / 3.0),
                n: 7,
                t: Some(1_623_663_000_123),
            },
            Row {
                name: "r",
                cat: None,
                x: None,
                n: -1,
                t: None,
            },
        ]
    }

    #[test]
    fn csv_leaves_the_timestamp_out_and_quotes_text() {
        let t = table();
        assert_eq!(
            t.csv(&rows()),
            "name,cat,x,y,n\n\"p,q\",c,0.33,0.3333333333333333,7\nr,,,,-1\n"
        );
    }

    #[test]
    fn record_batch_has_the_types_and_nulls() {
        let b = table().record_batch(&rows()).unwrap();
        assert_eq!(b.num_rows(), 2);
        let s = b.schema();
        assert_eq!(
            s.field(1).data_type(),
            &DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8))
        );
        assert_eq!(
            s.field(5).data_type(),
            &DataType::Timestamp(TimeUnit::Millisecond, Some("UTC".into()))
        );
        let cat = b
            .column(1)
            .as_any()
            .downcast_ref::<DictionaryArray<Int32Type>>()
            .unwrap();
        // the whole set is the dictionary, "c" is its third name
        assert_eq!(cat.values().len(), 3);
        assert_eq!(cat.keys().value(0), 2);
        assert!(cat.is_null(1));
        let x = b.column(2).as_any().downcast_ref::<Float64Array>().unwrap();
        assert_eq!(x.value(0), 1.0 / 3.0);
        assert!(x.is_null(1));
        assert!(b.column(5).is_null(1) && !b.column(0).is_null(1));
    }

    #[test]
    fn a_name_outside_the_set_is_an_error() {
        let t = Table::new().category("cat", vec!["a"], |_: &Row| Some("z"));
        let e = t.record_batch(&rows()).unwrap_err();
        assert!(e.to_string().contains("\"z\" is not one of"), "{e}");
    }

    #[test]
    fn parquet_starts_and_ends_with_the_magic() {
        let bytes = table().parquet(&rows()).unwrap();
        assert_eq!(&bytes[..4], b"PAR1");
        assert_eq!(&bytes[bytes.len() - 4..], b"PAR1");
    }
}
