//! Rendering: settings, the capability table, the frame context, and the strategies that
//! turn a volume into an image.
//!
//! [`render`] checks the settings, then the CPU [`Renderer`] dispatches on [`Strategy`]: ray
//! casting ([`raycast`], image order, with a choice of [`Traversal`]), splatting
//! ([`splat`]), texture slicing ([`texture_slicing`]), shear-warp ([`shear_warp`]) and Fourier
//! projection ([`fourier`]). Every strategy starts from one [`FrameContext`]. User choices
//! (voxel type, filter, mode, order) are enums matched once per frame into generic loops,
//! so the per-sample code is monomorphised.

mod base_plane;
pub mod bricks;
pub mod capability;
pub mod clip;
mod context;
mod dda;
pub mod distributed;
pub mod fourier;
mod integrate;
pub mod iso;
pub mod lod;
mod mode;
mod normals;
mod packet;
pub mod progressive;
pub mod raycast;
mod renderer;
mod settings;
pub mod shear_warp;
mod skip;
pub mod splat;
mod strategy;
mod template;
pub mod texture_slicing;
pub mod work;

pub use bricks::Bricking;
pub use capability::{Feature, Unsupported};
pub use clip::{Clip, ClipError, CropBox, Plane};
pub use context::{FrameContext, FrameTables};
pub use iso::IsoSurface;
pub use mode::{Classification, Mode, ModeKind, MAX_ISOSURFACES};
pub use normals::precompute_gradients;
pub use packet::available as ray_packets_available;
pub use renderer::{render, render_cancellable, render_with, Cpu, Renderer};
pub use settings::{Limitation, Order, RenderError, RenderSettings, RenderStats, MIN_STEP};
pub use strategy::{
    Connectivity, Gradients, RayCasting, Strategy, StrategyKind, Traversal, DEFAULT_GRADIENT_BUDGET,
};
pub use work::{WorkEstimate, LONG_FRAME_SAMPLES};
