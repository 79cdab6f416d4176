//! gridtrace: a ray tracer for the MIT 6.837 scene format, built around
//! spatial acceleration.
//!
//! Data flows one way: scene text ([`scene`]) → flattened world-space
//! primitives ([`world`]) → an accelerator ([`accel`]) → the renderer
//! ([`render`]) → an image file ([`image`]). Statistics ([`stats`]) travel
//! beside the rays, per tile, and are merged once.
//!
//! ```
//! use gridtrace::accel::{self, AccelKind, BuildOptions};
//! use gridtrace::render::{Progress, ProgressMode, Scene, ShadingOptions, Tracer, render};
//! use gridtrace::scene::parse_scene;
//!
//! let text = "
//!     OrthographicCamera { center 0 0 10 direction 0 0 -1 up 0 1 0 size 4 }
//!     Materials { numMaterials 1 PhongMaterial { diffuseColor 1 0 0 } }
//!     Group { numObjects 1 MaterialIndex 0 Sphere { center 0 0 0 radius 1 } }";
//! let scene = Scene::from_desc(parse_scene(text, "inline.txt".as_ref())?)?;
//! let bvh = accel::build(&scene.world, AccelKind::Bvh, &BuildOptions::default())?;
//! let tracer = Tracer::new(&scene, bvh.accel(), ShadingOptions::default());
//! let (frame, stats) = render(&scene, &tracer, 8, 8, &Progress::new(ProgressMode::Quiet, 1));
//! // A pixel next to the centre sees the red sphere (no lights: flat colour)
//! // a little beyond its front point at distance 9.
//! let near_centre = frame.samples[4 * 8 + 4];
//! assert_eq!(near_centre.color, glam::Vec3::new(1.0, 0.0, 0.0));
//! assert!((9.0..9.1).contains(&near_centre.t.unwrap()));
//! assert_eq!(stats.non_shadow_rays, 64);
//! # Ok::<(), gridtrace::Error>(())
//! ```

pub mod accel;
pub mod budget;
pub mod cli;
pub mod error;
pub mod geometry;
pub mod huge_pages;
pub mod image;
pub mod render;
pub mod scene;
pub mod selfcheck;
pub mod stats;
pub mod stop;
pub mod world;

pub use error::{Error, Result};
