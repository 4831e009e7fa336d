//! Quarter car with seat and its extensions.
