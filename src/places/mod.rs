//! places: not written yet (see the issue tracker).
