//! Chord-frame 3D Euler-Bernoulli beam between two rigid elements.
#![deny(missing_docs)]
