//! Cubic Hermite interpolation on one interval.

/// Value and derivative at `x ∈ [0, 1]` of the cubic through `(0, y0)`,
/// `(h, y1)` with slopes `d0`, `d1` (per unit of the abscissa, interval `h`).
pub fn eval(y0: f64, d0: f64, y1: f64, d1: f64, h: f64, x: f64) -> (f64, f64) {
    let (x2, x3) = (x * x, x * x * x);
    let h00 = 2.0 * x3 - 3.0 * x2 + 1.0;
    let h10 = x3 - 2.0 * x2 + x;
    let h01 = -2.0 * x3 + 3.0 * x2;
    let h11 = x3 - x2;
    let y = h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1;
    let dh00 = 6.0 * x2 - 6.0 * x;
    let dh10 = 3.0 * x2 - 4.0 * x + 1.0;
    let dh01 = -6.0 * x2 + 6.0 * x;
    let dh11 = 3.0 * x2 - 2.0 * x;
    let dy = (dh00 * y0 + dh01 * y1) / h + dh10 * d0 + dh11 * d1;
    (y, dy)
}
