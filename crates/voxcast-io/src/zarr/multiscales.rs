//! The OME-Zarr `multiscales` metadata of a group (NGFF 0.4 in the group's attributes, 0.5
//! under their `ome` key): the axes with their kinds and units, and each level's array path
//! with its scale and translation.
//!
//! The structure is parsed and validated by `ome_zarr_metadata`; the transforms' numbers are
//! then taken from the JSON as f64 (that crate keeps them as f32, which would round a spacing
//! of 0.1).

use std::path::Path;

use ome_zarr_metadata::v0_5::AxisType;
use ome_zarr_metadata::{AnyOmeFields, Validate};
use serde_json::{Map, Value};

use crate::IoError;

/// What an axis holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AxisKind {
    /// A space axis (z, y or x).
    Space,
    /// Time: one 3D frame per index (`--frame`).
    Time,
    /// Channels, or an axis of another or no type: one 3D volume per index (`--channel`).
    Channel,
}

/// One axis of the arrays, in their order.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Its name (`z`, `y`, `x`, `c`, `t`, …).
    pub name: String,
    /// What it holds.
    pub kind: AxisKind,
    /// Its unit (`micrometer`, `second`, …), where the metadata gives one.
    pub unit: Option<String>,
}

/// One resolution level: an array of the group and where its voxels lie.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelMeta {
    /// The array's path in the group.
    pub path: String,
    /// The size of a voxel along each axis (the dataset's scale, then the multiscale's).
    pub scale: Vec<f64>,
    /// Where voxel 0's centre lies along each axis.
    pub translation: Vec<f64>,
}

/// A group's multiscale image.
#[derive(Debug, Clone, PartialEq)]
pub struct Multiscales {
    /// The NGFF version (`0.4`, `0.5`).
    pub version: String,
    /// The image's name, where the metadata gives one.
    pub name: Option<String>,
    /// The axes, in the arrays' order.
    pub axes: Vec<Axis>,
    /// The levels, finest first.
    pub levels: Vec<LevelMeta>,
    /// How many multiscale images the group describes (the first is read).
    pub images: usize,
}

impl Multiscales {
    /// The multiscales a group's attributes describe; `Ok(None)` where they name none.
    pub fn from_attributes(
        path: &Path,
        attributes: &Map<String, Value>,
    ) -> Result<Option<Multiscales>, IoError> {
        let list = match attributes.get("ome") {
            Some(ome) => ome.get("multiscales"),
            None => attributes.get("multiscales"),
        };
        let Some(list) = list else { return Ok(None) };
        let bad = |message: String| {
            let line = message.split_whitespace().collect::<Vec<_>>().join(" ");
            IoError::header(path, "multiscales", line)
        };
        let parsed: AnyOmeFields = serde_json::from_value(Value::Object(attributes.clone()))
            .map_err(|e| bad(format!("not OME-Zarr 0.4 or 0.5 metadata: {e}")))?;
        parsed.validate().map_err(|e| bad(format!("invalid: {e}")))?;
        let version = parsed.version();
        let images: Vec<ome_zarr_metadata::v0_5::MultiscaleImage> = match parsed {
            AnyOmeFields::V0_4(m) => {
                m.multiscales.unwrap_or_default().into_iter().map(Into::into).collect()
            }
            AnyOmeFields::V0_5(m) => m.multiscales.unwrap_or_default(),
        };
        let Some(image) = images.first() else {
            return Err(bad("the list is empty".into()));
        };
        let axes: Vec<Axis> = image
            .axes
            .iter()
            .map(|a| Axis {
                name: a.name.clone(),
                kind: match a.r#type {
                    Some(AxisType::Space) => AxisKind::Space,
                    Some(AxisType::Time) => AxisKind::Time,
                    _ => AxisKind::Channel,
                },
                unit: a.unit.as_ref().and_then(|u| {
                    serde_json::to_value(u).ok().and_then(|v| v.as_str().map(str::to_owned))
                }),
            })
            .collect();
        // The numbers, as f64, from the same JSON.
        let raw = &list[0];
        let n = axes.len();
        let global = transforms(path, raw.get("coordinateTransformations"), n, "the image")?;
        let datasets = raw.get("datasets").and_then(Value::as_array).cloned().unwrap_or_default();
        let mut levels = Vec::with_capacity(datasets.len());
        for (i, ds) in datasets.iter().enumerate() {
            let what = format!("dataset {i}");
            let level_path = ds
                .get("path")
                .and_then(Value::as_str)
                .ok_or_else(|| bad(format!("{what} has no path")))?
                .to_owned();
            let (s, t) = transforms(path, ds.get("coordinateTransformations"), n, &what)?;
            let (gs, gt) = &global;
            levels.push(LevelMeta {
                path: level_path,
                scale: (0..n).map(|a| s[a] * gs[a]).collect(),
                translation: (0..n).map(|a| t[a] * gs[a] + gt[a]).collect(),
            });
        }
        Ok(Some(Multiscales {
            version,
            name: image.name.clone(),
            axes,
            levels,
            images: images.len(),
        }))
    }
}

/// The scale and translation a `coordinateTransformations` list gives over `n` axes
/// (identity where absent); transforms stored in a file beside the metadata are refused.
fn transforms(
    path: &Path,
    list: Option<&Value>,
    n: usize,
    what: &str,
) -> Result<(Vec<f64>, Vec<f64>), IoError> {
    let mut scale = vec![1.0; n];
    let mut translation = vec![0.0; n];
    let bad = |message: String| IoError::header(path, "coordinateTransformations", message);
    for t in list.and_then(Value::as_array).into_iter().flatten() {
        let kind = t.get("type").and_then(Value::as_str).unwrap_or("");
        let numbers = |key: &str| -> Result<Vec<f64>, IoError> {
            if t.get("path").is_some() {
                return Err(bad(format!(
                    "{what}: a {kind} stored in a file is not supported (give it in the metadata)"
                )));
            }
            let values: Option<Vec<f64>> = t
                .get(key)
                .and_then(Value::as_array)
                .map(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
                .unwrap_or(None);
            let values =
                values.ok_or_else(|| bad(format!("{what}: {kind} needs a list of numbers")))?;
            if values.len() != n {
                return Err(bad(format!(
                    "{what}: {kind} has {} values for {n} axes",
                    values.len()
                )));
            }
            if values.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!("{what}: {kind} {values:?} is not finite")));
            }
            Ok(values)
        };
        match kind {
            "scale" => {
                let s = numbers("scale")?;
                if s.iter().any(|v| *v <= 0.0) {
                    return Err(bad(format!("{what}: scale {s:?} must be positive")));
                }
                // A scale after a translation scales it too.
                translation.iter_mut().zip(&s).for_each(|(t, s)| *t *= s);
                scale.iter_mut().zip(&s).for_each(|(a, s)| *a *= s);
            }
            "translation" => {
                let d = numbers("translation")?;
                translation.iter_mut().zip(&d).for_each(|(t, d)| *t += d);
            }
            "identity" => {}
            other => return Err(bad(format!("{what}: transform type '{other}' is not supported"))),
        }
    }
    Ok((scale, translation))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attributes(text: &str) -> Map<String, Value> {
        serde_json::from_str(text).unwrap()
    }

    #[test]
    fn version_0_5_levels_combine_dataset_and_image_transforms() {
        let a = attributes(
            r#"{"ome": {"version": "0.5", "multiscales": [{
                "axes": [{"name": "c", "type": "channel"},
                         {"name": "z", "type": "space", "unit": "micrometer"},
                         {"name": "y", "type": "space", "unit": "micrometer"},
                         {"name": "x", "type": "space", "unit": "micrometer"}],
                "datasets": [
                  {"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [1, 0.1, 0.2, 0.2]}]},
                  {"path": "1", "coordinateTransformations": [{"type": "scale", "scale": [1, 0.2, 0.4, 0.4]},
                                                              {"type": "translation", "translation": [0, 0.05, 0.1, 0.1]}]}],
                "coordinateTransformations": [{"type": "scale", "scale": [1, 2, 1, 1]}]}]}}"#,
        );
        let m = Multiscales::from_attributes(Path::new("s.zarr"), &a).unwrap().unwrap();
        assert_eq!(m.version, "0.5");
        assert_eq!(m.axes[0].kind, AxisKind::Channel);
        assert_eq!(m.axes[1].unit.as_deref(), Some("micrometer"));
        assert_eq!(m.levels[0].scale, vec![1.0, 0.2, 0.2, 0.2]);
        assert_eq!(m.levels[1].path, "1");
        assert_eq!(m.levels[1].scale, vec![1.0, 0.4, 0.4, 0.4]);
        assert_eq!(m.levels[1].translation, vec![0.0, 0.1, 0.1, 0.1]);
    }

    #[test]
    fn version_0_4_and_bad_metadata() {
        let good = r#"{"multiscales": [{"version": "0.4",
            "axes": [{"name": "z", "type": "space"}, {"name": "y", "type": "space"}, {"name": "x", "type": "space"}],
            "datasets": [{"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [2, 1, 1]}]}]}]}"#;
        let m = Multiscales::from_attributes(Path::new("s"), &attributes(good)).unwrap().unwrap();
        assert_eq!(m.version, "0.4");
        assert_eq!(m.levels[0].scale, vec![2.0, 1.0, 1.0]);
        // A scale with the wrong number of values, and one that is not positive.
        for bad in [good.replace("[2, 1, 1]", "[2, 1]"), good.replace("[2, 1, 1]", "[0, 1, 1]")] {
            let e = Multiscales::from_attributes(Path::new("s"), &attributes(&bad)).unwrap_err();
            assert!(
                e.to_string().contains("multiscales") || e.to_string().contains("scale"),
                "{e}"
            );
        }
        assert!(Multiscales::from_attributes(Path::new("s"), &Map::new()).unwrap().is_none());
    }
}
