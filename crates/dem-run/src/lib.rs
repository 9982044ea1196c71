//! `dem-run`: the command-line driver of the Damaging Beam Model.
//!
//! JSON case in ([`case`]), specimen prepared or loaded (`dem-geometry`), scene
//! stepped (`dem-solver`), outputs out ([`output`], [`plot`], [`vtk`]). The
//! binary is a thin layer over [`app`].
#![deny(missing_docs)]

pub mod app;
pub mod case;
pub mod checkpoint;
pub mod cpu;
pub mod output;
pub mod plot;
pub mod vtk;
