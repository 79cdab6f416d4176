//! gridtrace: a ray tracer for the MIT 6.837 scene format, built around
//! spatial acceleration.
//!
//! Data flows one way: scene text ([`scene`]) → flattened world-space
//! primitives ([`world`]) → an accelerator ([`accel`]) → the renderer
//! ([`render`]) → an image file ([`image`]). Statistics ([`stats`]) travel
//! beside the rays, per tile, and are merged once.

pub mod accel;
pub mod cli;
pub mod error;
pub mod geometry;
pub mod image;
pub mod render;
pub mod scene;
pub mod stats;
pub mod world;

pub use error::{Error, Result};
