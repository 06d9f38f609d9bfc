//! Writing NRRD: one attached-header `.nrrd` file, raw or gzip, written atomically.
//!
//! The header is `NRRD0004` with `type`, `dimension: 3`, `sizes`, `endian: little`,
//! `encoding`, `kinds: domain domain domain`, the space (`space: <name>` for an anatomical
//! space, else `space dimension: 3`), `space directions` (direction times spacing, one
//! vector per axis) and `space origin`. Numbers are written in Rust's shortest round-trip
//! form, so reading the file back gives the same voxels and, to the last bit or within an
//! ulp, the same geometry.

use std::io::Write;
use std::path::Path;

use voxcast::volume::{Volume, VoxelData};

use crate::atomic::write_atomically;
use crate::orientation::AnatomicalSpace;
use crate::IoError;

/// How the voxels are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NrrdEncoding {
    /// Uncompressed.
    #[default]
    Raw,
    /// gzip-compressed.
    Gzip,
}

impl std::str::FromStr for NrrdEncoding {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "raw" => Ok(NrrdEncoding::Raw),
            "gzip" | "gz" => Ok(NrrdEncoding::Gzip),
            other => Err(format!("unknown NRRD encoding '{other}' (expected raw or gzip)")),
        }
    }
}

/// Options of [`write_nrrd`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NrrdWriteOptions {
    /// Raw or gzip.
    pub encoding: NrrdEncoding,
    /// The patient space the volume's geometry is in, if any (written as `space:`).
    pub space: Option<AnatomicalSpace>,
}

/// The NRRD type name of a native voxel type.
fn type_name(data: &VoxelData) -> &'static str {
    match data {
        VoxelData::U8(_) => "uchar",
        VoxelData::U16(_) => "ushort",
        VoxelData::I16(_) => "short",
        VoxelData::F32(_) => "float",
    }
}

/// The header text, through the blank line that ends it.
pub fn nrrd_header(volume: &Volume, options: &NrrdWriteOptions) -> String {
    nrrd_header_for(volume.geometry(), volume.voxel_type(), options)
}

/// [`nrrd_header`] of voxels of `voxel_type` on `g` (a volume not held in memory).
pub fn nrrd_header_for(
    g: &voxcast::Geometry,
    voxel_type: voxcast::VoxelType,
    options: &NrrdWriteOptions,
) -> String {
    let [nx, ny, nz] = g.dims();
    let d = g.direction();
    let s = g.spacing();
    let o = g.origin();
    let vector = |j: usize| format!("({},{},{})", d[0][j] * s[j], d[1][j] * s[j], d[2][j] * s[j]);
    let space = match options.space {
        Some(space) => format!("space: {}", space.nrrd_name()),
        None => "space dimension: 3".to_string(),
    };
    let encoding = match options.encoding {
        NrrdEncoding::Raw => "raw",
        NrrdEncoding::Gzip => "gzip",
    };
    format!(
        "NRRD0004\n# Written by voxcast {}\ntype: {}\ndimension: 3\n{space}\nsizes: {nx} {ny} {nz}\n\
         space directions: {} {} {}\nkinds: domain domain domain\nendian: little\nencoding: {encoding}\n\
         space origin: ({},{},{})\n\n",
        env!("CARGO_PKG_VERSION"),
        type_name(&VoxelData::from_f32(voxel_type, std::iter::empty())),
        vector(0),
        vector(1),
        vector(2),
        o[0],
        o[1],
        o[2],
    )
}

/// Writes the voxels little-endian, x fastest (the body of a raw file).
pub fn write_voxels(out: &mut impl Write, data: &VoxelData) -> std::io::Result<()> {
    // In chunks, so that no second copy of the volume is made.
    const CHUNK: usize = 1 << 16;
    let mut buf = Vec::with_capacity(CHUNK * 4);
    macro_rules! chunks {
        ($v:expr) => {
            for chunk in $v.chunks(CHUNK) {
                buf.clear();
                for x in chunk {
                    buf.extend_from_slice(&x.to_le_bytes());
                }
                out.write_all(&buf)?;
            }
        };
    }
    match data {
        VoxelData::U8(v) => out.write_all(v)?,
        VoxelData::U16(v) => chunks!(v),
        VoxelData::I16(v) => chunks!(v),
        VoxelData::F32(v) => chunks!(v),
    }
    Ok(())
}

/// Writes `volume` to `path` as an attached-header NRRD, whole or not at all.
pub fn write_nrrd(path: &Path, volume: &Volume, options: &NrrdWriteOptions) -> Result<(), IoError> {
    let header = nrrd_header(volume, options);
    write_atomically(path, |w| {
        w.write_all(header.as_bytes())?;
        match options.encoding {
            NrrdEncoding::Raw => write_voxels(w, volume.data()),
            NrrdEncoding::Gzip => {
                let mut gz = flate2::write::GzEncoder::new(w, flate2::Compression::default());
                write_voxels(&mut gz, volume.data())?;
                gz.finish()?;
                Ok(())
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::Limits;
    use voxcast::Geometry;

    #[test]
    fn round_trips_voxels_and_geometry() {
        let dir = std::env::temp_dir().join(format!("voxcast-nrrd-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let g = Geometry::with_spacing([3, 4, 5], [0.7, 1.1, 2.5])
            .unwrap()
            .with_origin([-10.25, 3.0, 1e-3])
            .unwrap()
            .with_direction([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, -1.0]])
            .unwrap();
        let volume = Volume::from_fn(g, voxcast::volume::VoxelType::I16, |i, j, k| {
            (i * 100 + j * 10 + k) as f32 - 200.0
        });
        for encoding in [NrrdEncoding::Raw, NrrdEncoding::Gzip] {
            let p = dir.join("r.nrrd");
            let options = NrrdWriteOptions { encoding, space: Some(AnatomicalSpace::Lps) };
            write_nrrd(&p, &volume, &options).unwrap();
            let back = super::super::read_nrrd(&p, &Limits::default()).unwrap();
            assert_eq!(back.volume.data(), volume.data());
            assert_eq!(back.space, Some(AnatomicalSpace::Lps));
            let (a, b) = (back.volume.geometry(), volume.geometry());
            assert_eq!(a.dims(), b.dims());
            assert_eq!(a.origin(), b.origin());
            for j in 0..3 {
                assert!((a.spacing()[j] - b.spacing()[j]).abs() < 1e-12);
                for r in 0..3 {
                    assert!((a.direction()[r][j] - b.direction()[r][j]).abs() < 1e-12);
                }
            }
        }
        std::fs::remove_dir_all(dir).unwrap();
    }
}
