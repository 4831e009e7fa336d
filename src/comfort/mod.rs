//! ISO 2631-1 comfort metrics.
