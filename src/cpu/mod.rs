//! The f64 CPU reference of docs/model.md. One module per stage; `shaders/<name>.wgsl` mirrors
//! `cpu/<name>.rs` stage by stage and name by name.

pub mod camera;
pub mod laws;
pub mod metrics;
pub mod mirror;
pub mod rig;
pub mod rng;
pub mod stereo;
pub mod surface;
pub mod target;
pub mod trial;
