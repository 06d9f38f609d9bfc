//! The scene on the command line: [`voxcast_scene::Scene`]'s fields are the flags of
//! `render`, `bench`, `compare` and `info` (flattened by clap), and a scene file gives the
//! same fields; flags win over the file. This module only words the scene's errors as flags.

use anyhow::Result;
use std::path::Path;

use voxcast::render::{Feature, RenderError, Unsupported};
use voxcast::Volume;
use voxcast_scene::{Scene, SceneError};

/// The flags over the scene file, if any.
pub fn load(flags: &Scene, file: Option<&Path>) -> Result<Scene> {
    match file {
        Some(path) => {
            Ok(flags.over(&Scene::from_file(path).map_err(|e| {
                anyhow::anyhow!("scene file {}: {}", path.display(), flag_words(&e))
            })?))
        }
        None => Ok(flags.clone()),
    }
}

/// Opens the scene's input, printing the reader's warnings; the scene takes the file's
/// patient space where it gives none ([`Scene::with_file_space`]).
pub fn open_volume(scene: &mut Scene) -> Result<Volume> {
    let opened = scene.open_volume().map_err(cli)?;
    for warning in &opened.warnings {
        eprintln!("warning: {}: {warning}", scene.input.as_deref().unwrap_or_default());
    }
    *scene = std::mem::take(scene).with_file_space(opened.space);
    Ok(opened.volume)
}

/// Prints the scene's preset warning for data over `range`, if any
/// ([`Scene::preset_warning`]): the render goes on.
pub fn warn_preset(scene: &Scene, range: &voxcast::volume::ValueRange) {
    if let Some(warning) = scene.preset_warning(range) {
        eprintln!("warning: {warning}");
    }
}

/// A scene error as the command line words it.
pub fn cli(e: SceneError) -> anyhow::Error {
    anyhow::anyhow!(flag_words(&e))
}

/// The message of `e` with the scene's keys written as flags.
fn flag_words(e: &SceneError) -> String {
    match e {
        SceneError::ModeOnly { key, mode, given } => {
            format!("--{key} applies to --mode {mode}, not {given}")
        }
        SceneError::NeedsShading => {
            "--ambient, --diffuse, --specular and --shininess need --shading on".into()
        }
        SceneError::Needs { key, value, needs, needs_value } => {
            let value = value.map(|v| format!(" {v}")).unwrap_or_default();
            format!("--{key}{value} needs --{needs} {needs_value}")
        }
        SceneError::RayCastOnly { key, strategy } => {
            format!("--{key} applies to --strategy raycast, not {strategy}")
        }
        SceneError::AxisView { key } => {
            format!("--view is an orthographic axis view; it cannot be combined with --{key}")
        }
        SceneError::PreIntegratedWith2d => {
            "--preintegrated applies to the 1D transfer function, not with --tf2d".into()
        }
        SceneError::AutoNeedsValues => "--preset auto is derived from the volume's histogram, \
            which a volume read brick by brick does not have; give another --preset or a --tf"
            .into(),
        SceneError::Render(RenderError::Unsupported(u)) => unsupported(u),
        other => other.to_string(),
    }
}

/// A refusal of the capability table, in flags.
pub fn unsupported(u: &Unsupported) -> String {
    let refused = format!("--strategy {} does not support {}", u.strategy, flag(u.option));
    match u.with {
        None => refused,
        Some(with) => format!("{refused} with {}", flag(with)),
    }
}

/// The flag that asks for a feature.
fn flag(feature: Feature) -> String {
    match feature {
        Feature::Mode(m) => format!("--mode {m}"),
        Feature::PreIntegration => "--preintegrated".into(),
        Feature::TransferFunction2d => "--tf2d".into(),
        Feature::Shading => "--shading on".into(),
        Feature::NearestFilter => "--filter nearest".into(),
        Feature::BackToFront => "--order back-to-front".into(),
        Feature::Jitter => "--jitter".into(),
        Feature::Clipping => "--crop and --clip-plane".into(),
        Feature::Perspective => "--projection perspective".into(),
        Feature::Traversal(t) => format!("--traversal {t}"),
        Feature::AdaptiveStep => "--adaptive-step".into(),
        Feature::Bricks => "--bricks on".into(),
        Feature::PrecomputedGradients => "--gradients precomputed".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use voxcast::render::{ModeKind, StrategyKind};

    #[test]
    fn errors_name_flags() {
        let e = SceneError::ModeOnly { key: "iso", mode: ModeKind::Iso, given: ModeKind::Dvr };
        assert_eq!(flag_words(&e), "--iso applies to --mode iso, not dvr");
        let u = Unsupported {
            strategy: StrategyKind::RayCast,
            option: Feature::AdaptiveStep,
            with: Some(Feature::Mode(ModeKind::Mip)),
        };
        assert_eq!(
            unsupported(&u),
            "--strategy raycast does not support --adaptive-step with --mode mip"
        );
        for f in Feature::all() {
            assert!(flag(f).starts_with("--"), "{f}");
        }
    }
}
