//! What can be wrong with a scene, by fault, naming the scene's keys (front ends word the
//! keys their own way: the CLI as flags).

use std::path::PathBuf;

use thiserror::Error;
use voxcast::camera::CameraError;
use voxcast::classify::TfError;
use voxcast::render::{ModeKind, RenderError, StrategyKind};
use voxcast_io::IoError;

/// A scene that cannot be rendered as written.
#[derive(Debug, Error)]
pub enum SceneError {
    /// A key of one mode given with another.
    #[error("{key} applies to mode {mode}, not {given}")]
    ModeOnly {
        /// The key.
        key: &'static str,
        /// The mode it belongs to.
        mode: ModeKind,
        /// The mode asked for.
        given: ModeKind,
    },
    /// The `auto` preset for a volume whose histogram is not known (one read brick by brick).
    #[error("preset auto is derived from the volume's histogram, which a volume read brick by brick does not have; give another preset or a tf")]
    AutoNeedsValues,
    /// A side of the patient as the view of a volume whose patient space is not known.
    #[error("view {} needs the volume's patient space, which its file does not give: set space (ras, las or lps)", side.name())]
    SideNeedsSpace {
        /// The side asked for.
        side: voxcast_io::PatientSide,
    },
    /// Shading coefficients without shading on.
    #[error("ambient, diffuse, specular and shininess need shading on")]
    NeedsShading,
    /// A key (with a value, where it names one) that has an effect only when another key
    /// has a value.
    #[error("{key}{} needs {needs} {needs_value}", value.map(|v| format!(" {v}")).unwrap_or_default())]
    Needs {
        /// The key given.
        key: &'static str,
        /// Its value, where only that value needs the other key.
        value: Option<&'static str>,
        /// The key it needs.
        needs: &'static str,
        /// The value that key needs.
        needs_value: &'static str,
    },
    /// A ray-casting option with another strategy.
    #[error("{key} applies to the raycast strategy, not {strategy}")]
    RayCastOnly {
        /// The key.
        key: &'static str,
        /// The strategy asked for.
        strategy: StrategyKind,
    },
    /// An orbit key with an axis view.
    #[error("view is an orthographic axis view; it cannot be combined with {key}")]
    AxisView {
        /// The orbit key.
        key: &'static str,
    },
    /// Pre-integration asked for with a 2D transfer function.
    #[error("preintegrated applies to the 1D transfer function, not with tf2d")]
    PreIntegratedWith2d,
    /// No input named.
    #[error("no input given: name a volume file or phantom:NAME")]
    NoInput,
    /// A file the scene names cannot be read.
    #[error("cannot read {what} {}: {source}", .path.display())]
    Read {
        /// What the file is (a transfer function, a scene file, …).
        what: &'static str,
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A transfer function that does not parse (`path` `None`: given inline).
    #[error("transfer function{}: {source}", .path.as_ref().map(|p| format!(" {}", p.display())).unwrap_or_default())]
    TransferFunction {
        /// Where it came from.
        path: Option<PathBuf>,
        /// Why.
        source: TfError,
    },
    /// A scene file that is not a scene.
    #[error("scene file is malformed: {0}")]
    Malformed(#[from] serde_json::Error),
    /// A scene file newer than this build reads.
    #[error("scene file version {found} is newer than this voxcast reads (up to {supported})")]
    Version {
        /// The file's version.
        found: u64,
        /// The newest this build reads.
        supported: u32,
    },
    /// The input cannot be opened.
    #[error(transparent)]
    Input(#[from] IoError),
    /// The camera cannot be made.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The renderer refuses the settings.
    #[error(transparent)]
    Render(#[from] RenderError),
}
