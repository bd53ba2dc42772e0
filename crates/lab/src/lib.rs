//! PLACEHOLDER crate header (the lab owner writes the overview).

pub mod geometry;
pub mod render;
pub mod textures;
