//! ISO 8608 roughness: the paper's coefficient `k`, the displacement PSD level
//! `Gd(n0)` and the road classes A–H, each convertible into the others.
//!
//! The paper's Eq. 6 amplitude `2^k · 10⁻³ · √Δn · n0/n` equals `√(2·Gd(n)·Δn)`
//! with `Gd(n0) = 2^(2k−1) · 10⁻⁶ m³`, so an integer `k = 3…9` lands exactly on a
//! class *boundary* (k = 3 is the top of class A, the A/B boundary), and the class
//! geometric means are at `k = 2.5, 3.5, …, 9.5`. [`IsoClass::of_k`] therefore
//! puts k = 5 (the paper's "Low") on the C/D boundary and reports it as D, the
//! class whose lower bound it is; [`IsoClass::mean_k`] gives the class centre.

use serde::Serialize;

/// Reference spatial frequency n0 of ISO 8608, cycles/m.
pub const N0_CPM: f64 = 0.1;

/// `Gd(n0)` in m³ for the paper's roughness coefficient `k`.
pub fn gd_n0_from_k(k: f64) -> f64 {
    2f64.powf(2.0 * k - 1.0) * 1e-6
}

/// The roughness coefficient `k` whose Eq. 6 profile has displacement PSD level
/// `gd_n0_m3` at n0 (inverse of [`gd_n0_from_k`]). Non-positive input gives −∞.
pub fn k_from_gd_n0(gd_n0_m3: f64) -> f64 {
    ((gd_n0_m3 / 1e-6).log2() + 1.0) / 2.0
}

/// An ISO 8608 road class (w = 2), A best to H worst.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub enum IsoClass {
    /// Gd(n0) 8–32 ·10⁻⁶ m³ (up to 32; below 8 counted as A too).
    A,
    /// 32–128 ·10⁻⁶ m³.
    B,
    /// 128–512 ·10⁻⁶ m³.
    C,
    /// 512–2048 ·10⁻⁶ m³.
    D,
    /// 2048–8192 ·10⁻⁶ m³.
    E,
    /// 8192–32768 ·10⁻⁶ m³.
    F,
    /// 32768–131072 ·10⁻⁶ m³.
    G,
    /// Above 131072 ·10⁻⁶ m³.
    H,
}

const ALL: [IsoClass; 8] = [
    IsoClass::A,
    IsoClass::B,
    IsoClass::C,
    IsoClass::D,
    IsoClass::E,
    IsoClass::F,
    IsoClass::G,
    IsoClass::H,
];

impl IsoClass {
    /// The class letter.
    pub fn letter(self) -> char {
        (b'A' + self as u8) as char
    }

    /// Lower and upper class bounds of Gd(n0), m³ (A's lower bound is 8·10⁻⁶
    /// as printed; H's upper bound is infinite).
    pub fn gd_n0_bounds_m3(self) -> (f64, f64) {
        let i = self as i32;
        let lo = 8e-6 * 4f64.powi(i);
        let hi = if self == IsoClass::H {
            f64::INFINITY
        } else {
            lo * 4.0
        };
        (lo, hi)
    }

    /// Geometric-mean Gd(n0) of the class, m³ (A 16·10⁻⁶, B 64·10⁻⁶, ...).
    pub fn gd_n0_mean_m3(self) -> f64 {
        16e-6 * 4f64.powi(self as i32)
    }

    /// The `k` of the class geometric mean: 2.5 for A, 3.5 for B, ... 9.5 for H.
    pub fn mean_k(self) -> f64 {
        2.5 + self as i32 as f64
    }

    /// The class a PSD level falls in; a value exactly on a boundary belongs to
    /// the class above it (the boundary is that class's lower bound).
    pub fn of_gd_n0(gd_n0_m3: f64) -> IsoClass {
        let mut class = IsoClass::A;
        for c in ALL {
            if gd_n0_m3 >= c.gd_n0_bounds_m3().0 * (1.0 - 1e-12) {
                class = c;
            }
        }
        class
    }

    /// The class of the paper's coefficient `k` (k = 3 → B, since 3 is the A/B
    /// boundary; k = 5 → D; k = 2.5 → A; see the module note).
    pub fn of_k(k: f64) -> IsoClass {
        IsoClass::of_gd_n0(gd_n0_from_k(k))
    }

    /// Parse a class letter (case-insensitive).
    pub fn from_letter(c: char) -> Option<IsoClass> {
        let i = (c.to_ascii_uppercase() as u8).checked_sub(b'A')? as usize;
        ALL.get(i).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k3_is_the_a_b_boundary_as_domain_md_says() {
        // domain.md §4: k = 3 → 32·10⁻⁶ m³, the top of class A.
        assert!((gd_n0_from_k(3.0) - 32e-6).abs() < 1e-18);
        assert_eq!(IsoClass::of_k(3.0), IsoClass::B);
        assert_eq!(IsoClass::of_k(2.999), IsoClass::A);
        assert_eq!(IsoClass::of_k(5.5), IsoClass::D);
    }

    #[test]
    fn class_means_match_the_printed_table() {
        let printed = [16e-6, 64e-6, 256e-6, 1024e-6, 4096e-6];
        for (c, g) in ALL.iter().zip(printed) {
            assert!((c.gd_n0_mean_m3() - g).abs() < 1e-15);
            assert!((gd_n0_from_k(c.mean_k()) - g).abs() / g < 1e-12);
            assert_eq!(IsoClass::of_k(c.mean_k()), *c);
        }
        assert_eq!(IsoClass::D.gd_n0_bounds_m3(), (512e-6, 2048e-6));
    }

    #[test]
    fn k_and_gd_round_trip() {
        for k in [2.0, 3.0, 5.0, 6.3, 9.5] {
            assert!((k_from_gd_n0(gd_n0_from_k(k)) - k).abs() < 1e-12);
        }
        assert_eq!(IsoClass::from_letter('e'), Some(IsoClass::E));
        assert_eq!(IsoClass::from_letter('Z'), None);
        assert_eq!(IsoClass::C.letter(), 'C');
    }
}
