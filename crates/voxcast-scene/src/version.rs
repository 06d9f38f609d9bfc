//! Scene-file versions and the migration of older files.
//!
//! - **1**: the files of voxcast before the scene model (no `version` key): `voxcast render
//!   --save-scene` and the viewer's export. Every key of version 1 keeps its name, form and
//!   meaning in version 2, so a version-1 file is read as it is.
//! - **2**: adds the `version` key, which [`crate::Scene::explicit`] writes.
//! - **3**: adds ray casting's `gradients` and `gradient-budget`; every key of version 2
//!   keeps its meaning (a file without `gradients` shades on the fly, as before).
//!
//! A file newer than [`SCENE_VERSION`] is refused rather than half read.

use serde_json::Value;

use crate::{Scene, SceneError};

/// The scene-file version this build writes and the newest it reads.
pub const SCENE_VERSION: u32 = 3;

/// Brings a scene file's JSON to [`SCENE_VERSION`].
fn migrate(mut value: Value) -> Result<Value, SceneError> {
    let found = match value.get("version") {
        None => 1,
        Some(v) => v.as_u64().ok_or_else(|| {
            SceneError::Malformed(serde::de::Error::custom("version must be a whole number"))
        })?,
    };
    if found > u64::from(SCENE_VERSION) {
        return Err(SceneError::Version { found, supported: SCENE_VERSION });
    }
    // 1 → 2 → 3: the keys are unchanged; the version is stamped.
    if let Some(object) = value.as_object_mut() {
        object.insert("version".into(), Value::from(SCENE_VERSION));
    }
    Ok(value)
}

impl Scene {
    /// Reads a scene file's text, of any version up to [`SCENE_VERSION`].
    pub fn from_json_str(text: &str) -> Result<Scene, SceneError> {
        let value: Value = serde_json::from_str(text)?;
        Ok(serde_json::from_value(migrate(value)?)?)
    }

    /// Reads a scene file.
    pub fn from_file(path: &std::path::Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
            what: "scene file",
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_json_str(&text)
    }

    /// The scene as a file's text (pretty JSON).
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).expect("a scene serializes")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_one_files_read_and_newer_ones_are_refused() {
        // A file as `voxcast render --save-scene` wrote it before the scene model.
        let v1 = r#"{"input": "phantom:sphere:16", "mode": "iso", "iso": ["3:#ff8040:0.5"],
                     "step": 0.5, "background": "black", "size": "32x32", "shading": true}"#;
        let scene = Scene::from_json_str(v1).unwrap();
        assert_eq!(scene.version, Some(SCENE_VERSION));
        assert_eq!(scene.iso[0].value, 3.0);
        let v2 = r#"{"version": 2, "shading": true}"#;
        assert_eq!(Scene::from_json_str(v2).unwrap().gradients, None);
        let newer = r#"{"version": 4, "step": 1}"#;
        assert!(matches!(Scene::from_json_str(newer), Err(SceneError::Version { found: 4, .. })));
        assert!(Scene::from_json_str(r#"{"version": "two"}"#).is_err());
    }
}
