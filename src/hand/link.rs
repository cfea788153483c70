//! Serial links (placeholder, filled below).
