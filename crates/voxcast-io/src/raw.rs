//! Headerless raw volumes: voxels in x-fastest order, after an optional header to skip.
//!
//! The layout comes from the caller (`--dims`, `--type`, `--spacing`, `--endian`,
//! `--header-bytes`) or, for dims and type, from a file name such as
//! `tooth_103x94x161_uint8.raw` (a `_XxYxZ_` token followed by a type token). The file must
//! hold exactly `header + X·Y·Z·size` bytes: this is checked against the file's size before
//! anything is allocated.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use voxcast::volume::{validate_dims, Geometry, Volume, VoxelData, VoxelType};

use crate::IoError;

/// Byte order of multi-byte voxels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Endian {
    /// Least significant byte first.
    #[default]
    Little,
    /// Most significant byte first.
    Big,
}

impl std::fmt::Display for Endian {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Endian::Little => "little",
            Endian::Big => "big",
        })
    }
}

impl serde::Serialize for Endian {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> serde::Deserialize<'de> for Endian {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = <String as serde::Deserialize>::deserialize(d)?;
        text.parse().map_err(<D::Error as serde::de::Error>::custom)
    }
}

impl std::str::FromStr for Endian {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "little" | "le" => Ok(Endian::Little),
            "big" | "be" => Ok(Endian::Big),
            other => Err(format!("unknown endian '{other}' (expected little or big)")),
        }
    }
}

/// How a raw file is laid out; `None` fields come from the file name or defaults.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawOptions {
    /// Voxels along x, y, z.
    pub dims: Option<[usize; 3]>,
    /// Voxel type.
    pub voxel_type: Option<VoxelType>,
    /// Spacing (default 1, 1, 1).
    pub spacing: Option<[f64; 3]>,
    /// Byte order (default little).
    pub endian: Endian,
    /// Bytes to skip at the start of the file.
    pub header_bytes: u64,
    /// The 3D frame of a 4D file (NIfTI), from 0 (default 0).
    pub frame: Option<usize>,
    /// The Series Instance UID to read from a DICOM folder (needed when it holds several).
    pub series: Option<String>,
    /// The channel of a multi-channel store (OME-Zarr), from 0 (default 0).
    pub channel: Option<usize>,
    /// The level of a multiscale store (OME-Zarr), from 0, the finest (default 0).
    pub level: Option<usize>,
}

impl RawOptions {
    /// True when any layout field is set (so an unknown extension is read as raw).
    pub fn is_given(&self) -> bool {
        self.dims.is_some() || self.voxel_type.is_some()
    }
}

/// Dims and type from a name like `name_103x94x161_uint8.raw`.
pub fn layout_from_name(path: &Path) -> Option<([usize; 3], VoxelType)> {
    let stem = path.file_stem()?.to_str()?;
    let tokens: Vec<&str> = stem.split(['_', '.', '-']).collect();
    tokens.windows(2).find_map(|w| {
        let dims: Vec<usize> = w[0].split('x').map(|n| n.parse().ok()).collect::<Option<_>>()?;
        let dims: [usize; 3] = dims.try_into().ok()?;
        let ty = w[1].parse::<VoxelType>().ok()?;
        Some((dims, ty))
    })
}

/// Reads a raw volume.
pub fn read_raw(path: &Path, options: &RawOptions) -> Result<Volume, IoError> {
    let (mut file, layout) = open_raw(path, options)?;
    file.seek(SeekFrom::Start(options.header_bytes)).map_err(|e| IoError::os(path, e))?;
    let mut bytes = vec![0u8; layout.data_bytes];
    file.read_exact(&mut bytes).map_err(|e| IoError::os(path, e))?;
    let data = decode(&bytes, layout.voxel_type, options.endian);
    Ok(Volume::new(layout.geometry, data)?)
}

/// A raw file's layout, checked against its size.
pub(crate) struct RawLayout {
    pub geometry: Geometry,
    pub voxel_type: VoxelType,
    /// Bytes of voxels after the header.
    pub data_bytes: usize,
}

/// Where a raw file's voxels lie (its size checked as [`read_raw`] checks it).
pub fn placement(path: &Path, options: &RawOptions) -> Result<crate::bricks::Placement, IoError> {
    let (_, layout) = open_raw(path, options)?;
    Ok(crate::bricks::Placement {
        file: path.into(),
        offset: options.header_bytes,
        geometry: layout.geometry,
        voxel_type: layout.voxel_type,
        endian: options.endian,
        space: None,
    })
}

/// Opens a raw file and checks that its size is the header plus the voxels its layout
/// (from `options`, else from its name) asks for.
pub(crate) fn open_raw(path: &Path, options: &RawOptions) -> Result<(File, RawLayout), IoError> {
    let from_name = layout_from_name(path);
    let dims = options
        .dims
        .or(from_name.map(|(d, _)| d))
        .ok_or_else(|| IoError::MissingLayout { path: path.into() })?;
    let ty = options
        .voxel_type
        .or(from_name.map(|(_, t)| t))
        .ok_or_else(|| IoError::MissingLayout { path: path.into() })?;
    let count = validate_dims(dims)?;
    let geometry = Geometry::with_spacing(dims, options.spacing.unwrap_or([1.0; 3]))?;

    let file = File::open(path).map_err(|e| IoError::os(path, e))?;
    let found = file.metadata().map_err(|e| IoError::os(path, e))?.len();
    let data_bytes = count.checked_mul(ty.size_bytes() as u64);
    let expected = data_bytes.and_then(|b| b.checked_add(options.header_bytes));
    if expected != Some(found) {
        return Err(IoError::SizeMismatch {
            path: path.into(),
            expected: expected.unwrap_or(u64::MAX),
            found,
            what: format!(
                "{}x{}x{} {ty}{}",
                dims[0],
                dims[1],
                dims[2],
                if options.header_bytes > 0 {
                    format!(" after a {}-byte header", options.header_bytes)
                } else {
                    String::new()
                }
            ),
        });
    }
    let data_bytes =
        usize::try_from(data_bytes.expect("checked above")).map_err(|_| IoError::SizeMismatch {
            path: path.into(),
            expected: u64::MAX,
            found,
            what: "a volume larger than this machine addresses".into(),
        })?;
    Ok((file, RawLayout { geometry, voxel_type: ty, data_bytes }))
}

/// Writes `volume`'s voxels as a headerless little-endian raw file, whole or not at all.
/// Name it `NAME_XxYxZ_TYPE.raw` to read it back without `--dims` and `--type`.
pub fn write_raw(path: &Path, volume: &Volume) -> Result<(), IoError> {
    crate::atomic::write_atomically(path, |w| crate::nrrd::write_voxels(w, volume.data()))
}

/// Decodes voxels of `ty` from bytes in the given byte order.
pub fn decode(bytes: &[u8], ty: VoxelType, endian: Endian) -> VoxelData {
    macro_rules! typed {
        ($t:ty, $n:literal) => {
            bytes
                .chunks_exact($n)
                .map(|c| {
                    let b: [u8; $n] = c.try_into().expect("chunk size");
                    match endian {
                        Endian::Little => <$t>::from_le_bytes(b),
                        Endian::Big => <$t>::from_be_bytes(b),
                    }
                })
                .collect::<Vec<$t>>()
        };
    }
    match ty {
        VoxelType::U8 => VoxelData::U8(bytes.to_vec().into()),
        VoxelType::U16 => VoxelData::U16(typed!(u16, 2).into()),
        VoxelType::I16 => VoxelData::I16(typed!(i16, 2).into()),
        VoxelType::F32 => VoxelData::F32(typed!(f32, 4).into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn name_gives_dims_and_type() {
        let p = Path::new("/data/tooth_103x94x161_uint8.raw");
        assert_eq!(layout_from_name(p), Some(([103, 94, 161], VoxelType::U8)));
        let p = Path::new("ct_512x512x90_int16.raw");
        assert_eq!(layout_from_name(p), Some(([512, 512, 90], VoxelType::I16)));
        assert_eq!(layout_from_name(Path::new("walnut.raw")), None);
    }

    #[test]
    fn big_endian_decodes() {
        let d = decode(&[0x01, 0x02, 0xff, 0xfe], VoxelType::I16, Endian::Big);
        assert_eq!(d, VoxelData::I16(vec![0x0102, -2].into()));
        let d = decode(&[0x01, 0x02], VoxelType::U16, Endian::Little);
        assert_eq!(d, VoxelData::U16(vec![0x0201].into()));
    }
}
