//! ISO 8608 road profiles, crossing and bump geometry, IRI.
//!
//! | item | what |
//! | --- | --- |
//! | [`iso8608`] | k ↔ Gd(n0) ↔ class A–H ([`IsoClass`]), with the boundary caveat |
//! | [`profile`] | [`ProfileSpec`], the paper's Eq. 6 cosine sum and its FFT twin, [`RoadProfile`] |
//! | [`psd`] | Welch PSD and the ISO 8608 class fit ([`ClassFit`]) |
//! | [`geometry`] | [`Crossing`], [`Bump`], [`Section`]: catalogue geometry sampled at any spacing |
//! | [`iri`] | ASTM E1926 IRI |
//!
//! ```
//! use crossride::road::{Crossing, Section, fit_profile, ProfileSpec, random_profile};
//! use crossride::rng::Stream;
//! let spec = ProfileSpec::new(6.0, 2000.0, 0.1).unwrap();
//! let p = random_profile(&spec, &mut Stream::new(2, 0));
//! let fit = fit_profile(&p).unwrap();
//! assert!((fit.k - 6.0).abs() < 0.15);
//! ```

pub mod geometry;
pub mod iri;
pub mod iso8608;
pub mod profile;
pub mod psd;

pub use geometry::{Bump, Crossing, Relief, SampledRoad, Section};
pub use iri::iri_m_per_km;
pub use iso8608::{gd_n0_from_k, k_from_gd_n0, IsoClass};
pub use profile::{
    eq6_profile, fft_profile, random_phases, random_profile, ProfileSpec, RoadProfile,
};
pub use psd::{fit_class, fit_profile, welch, ClassFit, Psd};

/// What can go wrong building or reading a road.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RoadError {
    /// A profile specification that cannot be sampled.
    #[error("bad profile (k {k}, length {length_m} m, spacing {dx_m} m): {why}")]
    BadProfile {
        /// Roughness asked for.
        k: f64,
        /// Length asked for, m.
        length_m: f64,
        /// Spacing asked for, m.
        dx_m: f64,
        /// Why it cannot be used.
        why: String,
    },
    /// Too few samples for the computation.
    #[error("profile too short: {samples} samples, need at least {needed}")]
    TooShort {
        /// Samples (or bins) available.
        samples: usize,
        /// Samples (or bins) needed.
        needed: usize,
    },
    /// A geometry field out of range.
    #[error("bad geometry: {field} = {value}")]
    BadGeometry {
        /// Catalogue field name.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A profile CSV that cannot be read.
    #[error("{file}:{line}: {why}")]
    Csv {
        /// File name.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong there.
        why: String,
    },
}

/// Write a profile as CSV `x_m,h_m`.
pub fn profile_to_csv(p: &RoadProfile) -> String {
    let mut s = String::with_capacity(p.heights_m.len() * 24 + 8);
    s.push_str("x_m,h_m\n");
    for (i, h) in p.heights_m.iter().enumerate() {
        s.push_str(&format!("{:.6},{:.9e}\n", i as f64 * p.dx_m, h));
    }
    s
}

/// Read a `x_m,h_m` CSV (header optional) with uniform spacing.
///
/// # Errors
/// [`RoadError::Csv`] naming the file and line: unparsable numbers, fewer than
/// two rows, or a spacing that departs by more than 1 % from the first.
pub fn profile_from_csv(text: &str, file: &str) -> Result<RoadProfile, RoadError> {
    let err = |line: usize, why: String| RoadError::Csv {
        file: file.to_string(),
        line,
        why,
    };
    let mut xs = Vec::new();
    let mut hs = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || (i == 0 && line.starts_with(|c: char| c.is_alphabetic())) {
            continue;
        }
        let mut it = line.split(',');
        let mut num = |what: &str| -> Result<f64, RoadError> {
            let f = it.next().unwrap_or("").trim();
            f.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(i + 1, format!("{what} {f:?} is not a finite number")))
        };
        xs.push(num("x_m")?);
        hs.push(num("h_m")?);
    }
    if xs.len() < 2 {
        return Err(err(text.lines().count(), "need at least two rows".into()));
    }
    let dx = xs[1] - xs[0];
    if dx <= 0.0 {
        return Err(err(2, format!("spacing {dx} m is not positive")));
    }
    for (j, w) in xs.windows(2).enumerate() {
        if ((w[1] - w[0]) - dx).abs() > 0.01 * dx + 1e-9 {
            return Err(err(
                j + 2,
                format!("spacing {} m, first was {dx} m", w[1] - w[0]),
            ));
        }
    }
    Ok(RoadProfile {
        dx_m: dx,
        heights_m: hs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_and_errors_name_the_line() {
        let p = RoadProfile {
            dx_m: 0.05,
            heights_m: vec![0.001, -0.002, 0.0005],
        };
        let back = profile_from_csv(&profile_to_csv(&p), "a.csv").unwrap();
        assert!((back.dx_m - 0.05).abs() < 1e-9);
        assert!((back.heights_m[1] + 0.002).abs() < 1e-12);
        let e = profile_from_csv("x_m,h_m\n0,0\n0.1,zz\n", "b.csv").unwrap_err();
        assert!(e.to_string().starts_with("b.csv:3:"), "{e}");
        let e = profile_from_csv("0,0\n0.1,0\n0.5,0\n", "c.csv").unwrap_err();
        assert!(e.to_string().contains("c.csv:3"), "{e}");
    }
}
