//! ISO 2631-1 frequency weighting (a_w) on arbitrary samples: the first
//! byte picks the weighting, the method (IIR or FFT) and the sample rate
//! (250 or 500 Hz), the rest is read as little-endian f64s (non-finite ones
//! skipped). The band method and higher rates are left out: with the FFT's
//! padding of 30 slowest time constants, one input costs seconds under the
//! sanitizer and the run would do a few dozen executions a minute.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../checks.rs"]
mod checks;

fuzz_target!(|data: &[u8]| checks::awz(data));
