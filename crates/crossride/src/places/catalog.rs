//! The catalogue of places: GeoJSON as in `shared/capture-format.md`,
//! checked by the rules of `schemas/catalog.schema.json` ([`Catalog`],
//! [`Place`], [`PlaceKind`], [`CatalogError`]).

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// ASTM D6433 distress 14 rating of a crossing.
///
/// Ordered, hashed and borrowed as its name (`"H" < "L" < "M"`), so that a
/// map keyed by it (`Calibration::roughness`) is written in the order the
/// string-keyed map had and can be looked up by name (`roughness.get("M")`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Severity {
    /// Low.
    L,
    /// Medium.
    M,
    /// High.
    H,
}

impl Severity {
    /// L, M, H: the order of the rating.
    pub const ALL: [Severity; 3] = [Severity::L, Severity::M, Severity::H];

    /// `"L"`, `"M"` or `"H"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Severity::L => "L",
            Severity::M => "M",
            Severity::H => "H",
        }
    }

    /// The severity of a name, if it is one.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|v| v.as_str() == s)
    }
}

impl std::fmt::Display for Severity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialOrd for Severity {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Severity {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.as_str().cmp(other.as_str())
    }
}

impl std::hash::Hash for Severity {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.as_str().hash(state);
    }
}

impl PartialEq<&str> for Severity {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

impl std::borrow::Borrow<str> for Severity {
    fn borrow(&self) -> &str {
        self.as_str()
    }
}

/// A railroad crossing's geometry as measured on site.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Crossing {
    /// 1 or 2 tracks.
    pub tracks: u8,
    /// Visual rating, if rated.
    pub severity: Option<Severity>,
    /// Road before the first and after the last rail, m (default 3.5).
    pub approach_m: f64,
    /// Rail to rail of one track, m (default 1.5).
    pub gauge_m: f64,
    /// Inner rail to inner rail between two tracks, m (default 3.0).
    pub between_tracks_m: f64,
    /// Flangeway groove width, m (default 0.10).
    pub groove_width_m: f64,
    /// Flangeway groove depth, m (default 0.03).
    pub groove_depth_m: f64,
}

/// A calibration bump: a circular segment on smooth road.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bump {
    /// `arc`.
    pub shape: String,
    /// Length along the road, m.
    pub chord_m: f64,
    /// Height, m.
    pub height_m: f64,
    /// Smooth road measured before and after, m (default 5.0).
    pub lead_m: f64,
}

/// What a place is.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PlaceKind {
    /// A railroad crossing.
    Crossing(Crossing),
    /// A calibration bump.
    Bump(Bump),
}

/// One surveyed place.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Place {
    /// Index of the feature in the collection.
    pub index: usize,
    /// Unique id.
    pub id: String,
    /// Free text.
    pub name: String,
    /// Longitude of the window centre, degrees.
    pub lon_deg: f64,
    /// Latitude of the window centre, degrees.
    pub lat_deg: f64,
    /// Road axis, degrees clockwise from north.
    pub road_bearing_deg: f64,
    /// Crossing or bump, with geometry.
    pub kind: PlaceKind,
}

impl Place {
    /// `crossing` or `bump`.
    pub fn kind_str(&self) -> &'static str {
        self.place_type().as_str()
    }

    /// The place's type without its geometry.
    pub fn place_type(&self) -> super::PlaceType {
        match self.kind {
            PlaceKind::Crossing(_) => super::PlaceType::Crossing,
            PlaceKind::Bump(_) => super::PlaceType::Bump,
        }
    }

    /// Analysis window length, m: `2·approach + tracks·gauge +
    /// (tracks−1)·between` for a crossing, `2·lead + chord` for a bump.
    pub fn window_m(&self) -> f64 {
        match &self.kind {
            PlaceKind::Crossing(c) => {
                let t = f64::from(c.tracks);
                2.0 * c.approach_m + t * c.gauge_m + (t - 1.0) * c.between_tracks_m
            }
            PlaceKind::Bump(b) => 2.0 * b.lead_m + b.chord_m,
        }
    }

    /// Rail positions from the window start, m.
    pub fn rails_m(&self) -> Vec<f64> {
        let PlaceKind::Crossing(c) = &self.kind else {
            return Vec::new();
        };
        let mut r = vec![c.approach_m, c.approach_m + c.gauge_m];
        if c.tracks == 2 {
            let x = c.approach_m + c.gauge_m + c.between_tracks_m;
            r.extend([x, x + c.gauge_m]);
        }
        r
    }

    /// Road surface height of the place's deterministic geometry at `x_m`
    /// from the window start, m: the flangeway grooves on each rail's inner
    /// side, or the bump's circular arc.
    pub fn surface_m(&self, x_m: f64) -> f64 {
        match &self.kind {
            PlaceKind::Crossing(c) => {
                let rails = self.rails_m();
                let in_groove = rails.chunks(2).any(|pair| {
                    let (a, b) = (pair[0], pair[1]);
                    (x_m >= a && x_m < a + c.groove_width_m)
                        || (x_m > b - c.groove_width_m && x_m <= b)
                });
                if in_groove {
                    -c.groove_depth_m
                } else {
                    0.0
                }
            }
            PlaceKind::Bump(b) => {
                let u = x_m - b.lead_m - 0.5 * b.chord_m;
                let half = 0.5 * b.chord_m;
                if u.abs() >= half {
                    return 0.0;
                }
                let r = (half * half + b.height_m * b.height_m) / (2.0 * b.height_m);
                (r * r - u * u).sqrt() - (r - b.height_m)
            }
        }
    }
}

/// A validated catalogue.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Catalog {
    /// Places in file order.
    pub places: Vec<Place>,
}

/// A catalogue that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CatalogError {
    /// Not JSON at all.
    #[error("{file}: not JSON: {detail} (line {line}, column {column})")]
    Json {
        /// File.
        file: String,
        /// Parser message.
        detail: String,
        /// Line.
        line: usize,
        /// Column.
        column: usize,
    },
    /// The top level is not a FeatureCollection.
    #[error("{file}: {detail}")]
    NotCollection {
        /// File.
        file: String,
        /// What is wrong.
        detail: String,
    },
    /// One feature breaks a rule.
    #[error("{file}: feature {index} (id {id}): property `{property}`: {detail}")]
    Feature {
        /// File.
        file: String,
        /// Index in `features`.
        index: usize,
        /// Its id, or `?` when it has none.
        id: String,
        /// The property at fault (`geometry.coordinates` for the position).
        property: String,
        /// What is wrong, with the value.
        detail: String,
    },
}

/// Defaults of the documented optional properties.
const CROSSING_DEFAULTS: [(&str, f64); 5] = [
    ("approach_m", 3.5),
    ("gauge_m", 1.5),
    ("between_tracks_m", 3.0),
    ("groove_width_m", 0.10),
    ("groove_depth_m", 0.03),
];

impl Catalog {
    /// Parse and validate catalogue text; `file` names it in errors.
    ///
    /// # Errors
    /// [`CatalogError`] naming the feature (index and id) and the property.
    pub fn parse(text: &str, file: &str) -> Result<Catalog, CatalogError> {
        let v: Value = serde_json::from_str(text).map_err(|e| CatalogError::Json {
            file: file.into(),
            detail: e.to_string(),
            line: e.line(),
            column: e.column(),
        })?;
        let top = |detail: &str| CatalogError::NotCollection {
            file: file.into(),
            detail: detail.into(),
        };
        if v.get("type").and_then(Value::as_str) != Some("FeatureCollection") {
            return Err(top("top-level `type` is not \"FeatureCollection\""));
        }
        let feats = v
            .get("features")
            .and_then(Value::as_array)
            .ok_or_else(|| top("`features` is missing or not an array"))?;
        let mut places: Vec<Place> = Vec::with_capacity(feats.len());
        for (index, f) in feats.iter().enumerate() {
            let p = FeatureCtx { file, index, f }.place()?;
            if places.iter().any(|q| q.id == p.id) {
                return Err(FeatureCtx { file, index, f }.err("id", "duplicate id"));
            }
            places.push(p);
        }
        Ok(Catalog { places })
    }

    /// Read and validate a catalogue file.
    ///
    /// # Errors
    /// [`CatalogError`]; an unreadable file is reported as `NotCollection`.
    pub fn read(path: &str) -> Result<Catalog, CatalogError> {
        let text = crate::safe_io::read_text(path).map_err(|e| CatalogError::NotCollection {
            file: path.into(),
            detail: format!("cannot read: {e}"),
        })?;
        Catalog::parse(&text, path)
    }
}

struct FeatureCtx<'a> {
    file: &'a str,
    index: usize,
    f: &'a Value,
}

impl FeatureCtx<'_> {
    fn id(&self) -> String {
        self.f
            .pointer("/properties/id")
            .and_then(Value::as_str)
            .map_or_else(
                || "?".to_string(),
                |id| crate::capture::damage::quote(id, 80),
            )
    }

    fn err(&self, property: &str, detail: impl Into<String>) -> CatalogError {
        CatalogError::Feature {
            file: self.file.into(),
            index: self.index,
            id: self.id(),
            property: property.into(),
            // a value can be kilobytes of text: quote what names it
            detail: crate::capture::damage::quote(&detail.into(), 120),
        }
    }

    fn props(&self) -> Result<&Map<String, Value>, CatalogError> {
        if self.f.get("type").and_then(Value::as_str) != Some("Feature") {
            return Err(self.err("type", "not \"Feature\""));
        }
        self.f
            .get("properties")
            .and_then(Value::as_object)
            .ok_or_else(|| self.err("properties", "missing or not an object"))
    }

    fn point(&self) -> Result<(f64, f64), CatalogError> {
        let g = self.f.get("geometry");
        if g.and_then(|g| g.get("type")).and_then(Value::as_str) != Some("Point") {
            return Err(self.err("geometry.type", "not \"Point\""));
        }
        let c = g
            .and_then(|g| g.get("coordinates"))
            .and_then(Value::as_array)
            .filter(|c| (2..=3).contains(&c.len()))
            .ok_or_else(|| self.err("geometry.coordinates", "not an array [lon, lat]"))?;
        let (lon, lat) = (c[0].as_f64(), c[1].as_f64());
        match (lon, lat) {
            (Some(lon), Some(lat)) if lon.abs() <= 180.0 && lat.abs() <= 90.0 => Ok((lon, lat)),
            _ => Err(self.err(
                "geometry.coordinates",
                format!("[{}, {}] is not a WGS84 [lon, lat]", c[0], c[1]),
            )),
        }
    }

    fn number(
        &self,
        p: &Map<String, Value>,
        key: &str,
        default: Option<f64>,
    ) -> Result<f64, CatalogError> {
        match p.get(key) {
            None if default.is_some() => Ok(default.unwrap_or_default()),
            None => Err(self.err(key, "required, missing")),
            Some(v) => v
                .as_f64()
                .ok_or_else(|| self.err(key, format!("{v} is not a number"))),
        }
    }

    fn positive(
        &self,
        p: &Map<String, Value>,
        key: &str,
        default: Option<f64>,
    ) -> Result<f64, CatalogError> {
        let x = self.number(p, key, default)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(key, format!("{x} must be > 0")))
        }
    }

    fn place(&self) -> Result<Place, CatalogError> {
        let p = self.props()?;
        let (lon_deg, lat_deg) = self.point()?;
        let id = match p.get("id") {
            Some(Value::String(s)) if !s.is_empty() => s.clone(),
            Some(v) => return Err(self.err("id", format!("{v} is not a non-empty string"))),
            None => return Err(self.err("id", "required, missing")),
        };
        let name = match p.get("name") {
            Some(Value::String(s)) => s.clone(),
            None | Some(Value::Null) => String::new(),
            Some(v) => return Err(self.err("name", format!("{v} is not a string"))),
        };
        let b = self.number(p, "road_bearing_deg", None)?;
        if !(0.0..360.0).contains(&b) {
            return Err(self.err("road_bearing_deg", format!("{b} is not in [0, 360)")));
        }
        let kind = match p.get("kind").and_then(Value::as_str) {
            Some("crossing") => PlaceKind::Crossing(self.crossing(p)?),
            Some("bump") => PlaceKind::Bump(self.bump(p)?),
            _ => {
                let v = p.get("kind").cloned().unwrap_or(Value::Null);
                return Err(self.err("kind", format!("{v} is not \"crossing\" or \"bump\"")));
            }
        };
        Ok(Place {
            index: self.index,
            id,
            name,
            lon_deg,
            lat_deg,
            road_bearing_deg: b,
            kind,
        })
    }

    fn crossing(&self, p: &Map<String, Value>) -> Result<Crossing, CatalogError> {
        let tracks = match p.get("tracks").and_then(Value::as_u64) {
            Some(t @ 1..=2) => t as u8,
            _ => {
                let v = p.get("tracks").cloned().unwrap_or(Value::Null);
                return Err(self.err("tracks", format!("{v} is not 1 or 2")));
            }
        };
        let severity = match p.get("severity") {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) if Severity::from_name(s).is_some() => Severity::from_name(s),
            Some(v) => return Err(self.err("severity", format!("{v} is not L, M, H or null"))),
        };
        let mut g = [0.0; 5];
        for (slot, (key, default)) in g.iter_mut().zip(CROSSING_DEFAULTS) {
            *slot = if key == "groove_depth_m" {
                let d = self.number(p, key, Some(default))?;
                if d < 0.0 {
                    return Err(self.err(key, format!("{d} must be >= 0")));
                }
                d
            } else {
                self.positive(p, key, Some(default))?
            };
        }
        if 2.0 * g[3] > g[1] {
            return Err(self.err(
                "groove_width_m",
                format!("two grooves of {} m do not fit in gauge {} m", g[3], g[1]),
            ));
        }
        Ok(Crossing {
            tracks,
            severity,
            approach_m: g[0],
            gauge_m: g[1],
            between_tracks_m: g[2],
            groove_width_m: g[3],
            groove_depth_m: g[4],
        })
    }

    fn bump(&self, p: &Map<String, Value>) -> Result<Bump, CatalogError> {
        let shape = match p.get("shape") {
            None | Some(Value::Null) => "arc".to_string(),
            Some(Value::String(s)) if s == "arc" => s.clone(),
            Some(v) => return Err(self.err("shape", format!("{v} is not \"arc\""))),
        };
        let chord_m = self.positive(p, "chord_m", None)?;
        let height_m = self.positive(p, "height_m", None)?;
        if height_m > 0.5 * chord_m {
            return Err(self.err(
                "height_m",
                format!("{height_m} m exceeds half the chord ({chord_m} m): not an arc"),
            ));
        }
        Ok(Bump {
            shape,
            chord_m,
            height_m,
            lead_m: self.positive(p, "lead_m", Some(5.0))?,
        })
    }
}
