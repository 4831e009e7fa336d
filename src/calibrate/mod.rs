//! calibrate: not written yet (see the issue tracker).
