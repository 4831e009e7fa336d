//! ISO 8608 road profiles, crossing and bump geometry, IRI.
