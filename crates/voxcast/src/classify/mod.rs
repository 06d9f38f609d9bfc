//! Classification: the transfer function (tf) maps a data value to a colour and an opacity.
//!
//! - [`TransferFunction`]: colour and opacity control points over data values (in the data's
//!   own units, e.g. Hounsfield units), piecewise linear in RGB between them and clamped
//!   outside (docs/conventions.md, "Transfer functions"). An opacity α is that of a slab of
//!   thickness [`TransferFunction::unit_distance`] (default: one voxel of the smallest
//!   spacing); the renderer corrects it to its step Δs as
//!   α' = 1 − (1 − α)^(Δs / unit_distance).
//! - [`GradientOpacity`]: Levoy's surface emphasis, an opacity factor over gradient
//!   magnitude.
//! - Files: [`TransferFunction::from_json_str`] reads voxcast's JSON ([`json`]) or a
//!   ParaView colour-map preset ([`paraview`]); [`TransferFunction::to_json_string`] writes
//!   ours. docs/transfer-function.md describes both with examples.
//! - [`preset`]: named transfer functions ([`PRESET_NAMES`]); [`TransferFunction::grey_ramp`]
//!   is the projections' default.
//! - [`auto_transfer`]: the default of direct volume rendering, derived from the volume's
//!   histogram and its faces' values ([`auto`]).
//! - [`lut`]: the transfer function baked into a table for the inner loop.
//!
//! Our format in brief (every key but `color` and `opacity` optional):
//!
//! ```json
//! {
//!   "space": "data",
//!   "color":   [[0, 0, 0, 0], [255, 1, 1, 1]],
//!   "opacity": [[0, 0], [40, 0], [255, 0.2]],
//!   "unit_distance": 1.0,
//!   "gradient_opacity": [[0, 0.2], [30, 1]]
//! }
//! ```
//!
//! `space` is `"data"` (values in data units) or `"normalized"` (0…1 over the volume's value
//! range `[min, max]`); `color` points are `[value, r, g, b]`, `opacity` points
//! `[value, alpha]`, `gradient_opacity` points `[gradient magnitude, factor]` with the
//! magnitude in data units per world unit. Unknown keys are errors.

pub mod auto;
pub mod lut;
pub mod preintegrated;
pub mod tf2d;

mod color_space;
mod error;
mod gradient_opacity;
pub mod json;
pub mod paraview;
mod presets;
mod transfer;

pub use auto::{auto_transfer, AUTO, AUTO_OPACITY};
pub use error::{PointList, TfError};
pub use gradient_opacity::GradientOpacity;
pub use presets::{preset, unit_mismatch, PRESET_NAMES, RELATIVE_SUFFIX};
pub use tf2d::{TransferFunction2d, Widget};
pub use transfer::{ColorPoint, OpacityPoint, TransferFunction};
