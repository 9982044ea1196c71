//! Specimens of Voronoi discrete elements.
#![deny(missing_docs)]
