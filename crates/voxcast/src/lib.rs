//! voxcast: direct volume rendering of uniform grids.
//!
//! The pipeline, one module per stage: [`volume`] (the grid) → [`sample`] (reconstruction)
//! → [`classify`] (transfer functions) → [`shade`] → [`composite`], driven per ray by
//! [`render`] with rays from [`camera`], into an [`image`].

mod choice;

pub mod camera;
pub mod classify;
pub mod composite;
pub mod image;
pub mod mesh;
pub mod phantom;
pub mod render;
pub mod reslice;
pub mod sample;
pub mod shade;
pub mod volume;

pub use camera::{AxisView, Camera, Orbit, ParallelGrid, Projection, Projector};
pub use classify::TransferFunction;
pub use composite::Background;
pub use image::Image;
pub use render::{render, Mode, Order, RenderSettings, RenderStats};
pub use volume::{Geometry, Volume, VoxelData, VoxelType};
