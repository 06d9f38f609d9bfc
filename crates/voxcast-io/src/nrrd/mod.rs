//! NRRD (`.nrrd`, attached header; `.nhdr`, detached header), after teem's format
//! definition (<http://teem.sourceforge.net/nrrd/format.html>).
//!
//! **Read:**
//! - magics `NRRD0001` to `NRRD0005`; comments (`#`) and `key:=value` pairs (ignored);
//!   field names in the new and the old spellings (`axis mins`/`axismins`, `data file`/
//!   `datafile`, `line skip`/`lineskip`, `byte skip`/`byteskip`, `centers`/`centerings`);
//!   unknown fields are ignored with a warning; a field given twice is an error.
//! - `type`: every scalar type in all its C spellings (`uchar`, `unsigned char`, `uint8`,
//!   `uint8_t`, …). u8, u16, i16 and float stay as they are; signed char, int, uint,
//!   long long, unsigned long long and double convert by [`crate::scalar`]'s rule (the
//!   smallest native type holding every value exactly, else f32).
//! - `encoding`: `raw`, `ascii`/`text`/`txt`, `hex`, `gzip`/`gz`, `bzip2`/`bz2` (pure-Rust
//!   bzip2). `endian` (little when missing, with a warning).
//! - `line skip` (lines of the data file, before decompression) and `byte skip` (bytes of the
//!   data file for raw and text data, of the decompressed stream for gzip and bzip2; `-1`:
//!   the data ends at the end of the file, or of the decompressed stream, as teem and pynrrd
//!   read it — a gzip data file that holds a NIfTI header before the voxels, say). A raw
//!   data file may be longer than the values: they are its first bytes after the skips, as
//!   teem reads them.
//! - `data file`: one file, `LIST [subdim]` with the names on the lines after it, or a
//!   pattern `fmt min max step [subdim]` with one `%d` conversion (`%03d` too; a negative step
//!   counts down). Relative names are relative to the header's folder. Each file holds an
//!   equal share of the values and gets its own line and byte skips.
//! - Geometry: `sizes`; `space` (all of teem's names; `right-anterior-superior`,
//!   `left-anterior-superior`, `left-posterior-superior` and their short and `-time` forms
//!   are anatomical spaces, reported as [`crate::Opened::space`]) or `space dimension`;
//!   `space directions` (`none` for non-spatial axes) give spacing and direction;
//!   `space origin` the origin. Without them: `spacings` (NaN or missing: 1), and the origin
//!   from `axis mins` (with `axis maxs` and `centers`: a cell-centred axis starts half a
//!   sample in, as teem's `nrrdOriginCalculate`), else 0. `space` given with `spacings` but
//!   without `space directions` (headsq's header; ITK refuses it) is read with the spacings
//!   and a warning.
//! - Dimensions 1 to 16: the spatial axes are those with a `space directions` vector, else
//!   those of kind `domain`, `space`, `time` or unknown, else the first three; at most three
//!   are used. Axes of size 1 are dropped; other axes after the spatial ones (time, a list of
//!   volumes) give the first volume, with a warning.
//!
//! **Rejected** (one-line errors naming the field): other magics and versions, `block` type,
//! `zrl` and unknown encodings, a non-spatial axis of size > 1 before a spatial one (a
//! multi-component volume such as RGB or a vector field), sizes, spacings or vectors that do
//! not match the dimension, fewer bytes than the header claims (the error says how many were
//! expected and found), a compressed stream that holds more than the byte skip and the
//! values (pynrrd refuses it too; teem would read from the skip, a data file's own header
//! as voxels: the message says to set `byte skip: -1`), and anything over the
//! [`crate::Limits`].

mod header;
mod write;

pub use header::{parse_type, read_header, DataFiles, Header};
pub use write::{
    nrrd_header, nrrd_header_for, write_nrrd, write_voxels, NrrdEncoding, NrrdWriteOptions,
};

use std::path::{Path, PathBuf};

use voxcast::volume::Volume;

use crate::limits::Limits;
use crate::opened::{geometry_from_axes, Opened};
use crate::payload::{read_values, Encoding, Skip, Surplus, Values};
use crate::raw::Endian;
use crate::scalar::decode_scalars;
use crate::IoError;

/// The format's name in messages.
pub const FORMAT: &str = "NRRD";

/// Reads an NRRD file (attached or detached header).
pub fn read_nrrd(path: &Path, limits: &Limits) -> Result<Opened, IoError> {
    let header = read_header(path)?;
    let mut warnings = Vec::new();
    if !header.ignored.is_empty() {
        warnings.push(format!("ignored unknown fields: {}", header.ignored.join(", ")));
    }
    let layout = Layout::of(path, &header, limits, &mut warnings)?;
    let need = layout.dims.iter().map(|d| *d as u64).product::<u64>();

    let endian = match header.endian {
        Some(e) => e,
        None => {
            if header.ty.size_bytes() > 1 && !matches!(header.encoding, Encoding::Ascii) {
                warnings.push("no endian field: reading little-endian".into());
            }
            Endian::Little
        }
    };
    let (files, offset): (Vec<PathBuf>, u64) = match &header.data {
        DataFiles::Attached { offset } => (vec![path.to_path_buf()], *offset),
        DataFiles::Detached { files, subdim } => {
            check_split(path, &header, files.len(), *subdim)?;
            (files.clone(), 0)
        }
    };
    let total: u64 = header
        .sizes
        .iter()
        .map(|s| *s as u64)
        .try_fold(1u64, |a, s| a.checked_mul(s))
        .unwrap_or(u64::MAX);
    let per_file = total / files.len() as u64;
    let skip = Skip {
        offset,
        lines: header.line_skip,
        bytes: if header.byte_skip == -1 { None } else { Some(header.byte_skip as u64) },
    };
    if skip.bytes.is_none() && matches!(header.encoding, Encoding::Ascii | Encoding::Hex) {
        return Err(IoError::header(path, "byte skip", "-1 is not allowed with text encodings"));
    }
    let mut bytes = Vec::new();
    let mut read = 0u64;
    let mut out_endian = endian;
    for file in &files {
        if read >= need {
            break;
        }
        let take = (need - read).min(per_file);
        // A compressed stream longer than its values is refused (pynrrd does; teem reads its
        // first bytes, a NIfTI data file's header among them). Raw data files may be longer:
        // the values are their first bytes after the skips, as teem and ITK read them.
        let values = Values { ty: header.ty, count: per_file, take, surplus: Surplus::Refused };
        let (b, e) = read_values(file, skip, header.encoding, values, endian, limits)?;
        out_endian = e;
        if bytes.is_empty() {
            bytes = b;
        } else {
            bytes.extend_from_slice(&b);
        }
        read += take;
    }
    let data = decode_scalars(&bytes, header.ty, out_endian);
    drop(bytes);
    let volume = Volume::new(layout.geometry, data)?;
    Ok(Opened { volume, format: FORMAT, space: header.anatomical, warnings })
}

/// Where an NRRD's voxels lie, when they can be read in place a box at a time: raw
/// encoding of a type voxcast keeps natively (uchar, ushort, short, float), in one file
/// (attached, or one detached file), without line skips. `None` otherwise (the volume is
/// then read whole).
pub fn placement(path: &Path) -> Result<Option<crate::bricks::Placement>, IoError> {
    let header = read_header(path)?;
    let Some(voxel_type) = header.ty.native() else { return Ok(None) };
    if header.encoding != Encoding::Raw || header.line_skip != 0 {
        return Ok(None);
    }
    let (file, offset) = match &header.data {
        DataFiles::Attached { offset } => (path.to_path_buf(), *offset),
        DataFiles::Detached { files, .. } if files.len() == 1 => (files[0].clone(), 0),
        DataFiles::Detached { .. } => return Ok(None),
    };
    let mut warnings = Vec::new();
    let limits = Limits { max_voxels: u64::MAX, max_bytes: u64::MAX };
    let layout = Layout::of(path, &header, &limits, &mut warnings)?;
    let bytes = layout.geometry.voxel_count() as u64 * voxel_type.size_bytes() as u64;
    let offset = match header.byte_skip {
        -1 => crate::bricks::end_aligned(&file, bytes)?,
        skip => offset + skip as u64,
    };
    Ok(Some(crate::bricks::Placement {
        file,
        offset,
        geometry: layout.geometry,
        voxel_type,
        endian: header.endian.unwrap_or(Endian::Little),
        space: header.anatomical,
    }))
}

/// Checks that `n` data files share the values evenly (and as `subdim` says).
fn check_split(
    path: &Path,
    header: &Header,
    n: usize,
    subdim: Option<usize>,
) -> Result<(), IoError> {
    let total: u128 = header.sizes.iter().map(|s| *s as u128).product();
    if n == 0 || !total.is_multiple_of(n as u128) {
        return Err(IoError::header(
            path,
            "data file",
            format!("{n} files cannot share {total} values evenly"),
        ));
    }
    if let Some(d) = subdim {
        let slab: u128 = header.sizes[..d].iter().map(|s| *s as u128).product();
        if slab * n as u128 != total {
            return Err(IoError::header(
                path,
                "data file",
                format!(
                    "{n} files of {d}-dimensional slabs ({slab} values) do not make {total} values"
                ),
            ));
        }
    }
    Ok(())
}

/// The volume's grid, from the header's axes.
struct Layout {
    dims: [usize; 3],
    geometry: voxcast::Geometry,
}

/// Kinds of axes that are positions in space or time (teem's domain kinds), or unknown.
fn is_domain_kind(kind: &str) -> bool {
    matches!(
        kind.to_ascii_lowercase().as_str(),
        "domain" | "space" | "time" | "???" | "none" | "unknown"
    )
}

impl Layout {
    fn of(
        path: &Path,
        h: &Header,
        limits: &Limits,
        warnings: &mut Vec<String>,
    ) -> Result<Layout, IoError> {
        let n = h.dimension;
        let candidate: Vec<bool> = match (&h.space_directions, &h.kinds) {
            (Some(sd), _) => sd.iter().map(Option::is_some).collect(),
            (None, Some(kinds)) => kinds.iter().map(|k| is_domain_kind(k)).collect(),
            (None, None) => (0..n).map(|_| true).collect(),
        };
        let spatial: Vec<usize> = (0..n).filter(|a| candidate[*a]).take(3).collect();
        let Some(&last) = spatial.last() else {
            return Err(IoError::header(path, "kinds", "no spatial axis"));
        };
        for a in (0..n).filter(|a| !spatial.contains(a) && h.sizes[*a] > 1) {
            if a < last {
                let kind =
                    h.kinds.as_ref().map(|k| k[a].clone()).unwrap_or_else(|| "non-spatial".into());
                return Err(IoError::unsupported_field(
                    path,
                    "sizes",
                    format!("axis {a} of kind {kind} with {} samples", h.sizes[a]),
                    "multi-component volumes are not read; only scalar volumes are",
                ));
            }
        }
        let frames: u64 = (last + 1..n).map(|a| h.sizes[a] as u64).product();
        if frames > 1 {
            warnings.push(format!(
                "{frames} volumes along the axes after the spatial ones: reading the first"
            ));
        }

        let mut dims = [1usize; 3];
        let mut axes = [[0.0f64; 3]; 3];
        let mut origin = [0.0f64; 3];
        let mut have = [false; 3];
        for (p, &a) in spatial.iter().enumerate() {
            dims[p] = h.sizes[a];
            if let Some(sd) = &h.space_directions {
                let v = sd[a].as_ref().expect("spatial axes have vectors");
                for (c, x) in v.iter().take(3).enumerate() {
                    axes[p][c] = *x;
                }
                have[p] = true;
            } else {
                let (spacing, start) = axis_spacing_and_start(h, a);
                axes[p][p] = spacing;
                origin[p] = start;
            }
        }
        limits.check_volume(path, dims, h.ty.size_bytes())?;
        if h.space_directions.is_none() && h.space.is_some() && h.spacings.is_some() {
            warnings.push(
                "space given with spacings but no space directions: using the spacings".into(),
            );
        }
        if h.space_directions.is_some() {
            complete_axes(&mut axes, &have);
        } else {
            for (p, axis) in axes.iter_mut().enumerate().skip(spatial.len()) {
                axis[p] = 1.0;
            }
        }
        if let Some(o) = &h.space_origin {
            origin = [0.0; 3];
            for (c, x) in o.iter().take(3).enumerate() {
                origin[c] = *x;
            }
        }
        let field = if h.space_directions.is_some() { "space directions" } else { "spacings" };
        let geometry = geometry_from_axes(path, field, dims, axes, origin)?;
        Ok(Layout { dims, geometry })
    }
}

/// Spacing and first-sample position of axis `a` from the per-axis fields (teem's
/// `nrrdSpacingCalculate` and `nrrdOriginCalculate`, cell centring by default).
fn axis_spacing_and_start(h: &Header, a: usize) -> (f64, f64) {
    let pick = |v: &Option<Vec<f64>>| v.as_ref().map(|v| v[a]).filter(|x| x.is_finite());
    let (min, max) = (pick(&h.axis_mins), pick(&h.axis_maxs));
    let node = h.centers.as_ref().is_some_and(|c| c[a].eq_ignore_ascii_case("node"));
    let size = h.sizes[a] as f64;
    let spacing = pick(&h.spacings).filter(|s| *s != 0.0).or_else(|| match (min, max) {
        (Some(lo), Some(hi)) if hi != lo => {
            Some(if node { (hi - lo) / (size - 1.0).max(1.0) } else { (hi - lo) / size })
        }
        _ => None,
    });
    let start = match (min, max) {
        (Some(lo), Some(hi)) if !node => lo + (hi - lo) / (2.0 * size),
        (Some(lo), _) => lo,
        _ => 0.0,
    };
    (spacing.unwrap_or(1.0), start)
}

/// Fills the axes a header did not give (a 2D image in 3D space) with unit vectors normal to
/// the given ones.
fn complete_axes(axes: &mut [[f64; 3]; 3], have: &[bool; 3]) {
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    };
    let unit = |a: [f64; 3]| {
        let n = a.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > 0.0 {
            a.map(|v| v / n)
        } else {
            a
        }
    };
    match have.iter().filter(|h| **h).count() {
        1 => {
            let a = unit(axes[0]);
            let helper = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
            let b = unit(cross(a, helper));
            axes[1] = b;
            axes[2] = unit(cross(a, b));
        }
        2 => axes[2] = unit(cross(axes[0], axes[1])),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use voxcast::volume::VoxelData;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("voxcast-nrrd-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn attached_raw_with_space() {
        let dir = scratch("attached");
        let p = dir.join("a.nrrd");
        let mut f = std::fs::File::create(&p).unwrap();
        write!(f, "NRRD0004\ntype: ushort\ndimension: 3\nspace: RAS\nsizes: 2 1 2\nspace directions: (0,2,0) (-1,0,0) (0,0,3)\nspace origin: (1,2,3)\nendian: big\nencoding: raw\n\n").unwrap();
        f.write_all(&[0, 1, 0, 2, 1, 0, 0xff, 0xff]).unwrap();
        drop(f);
        let o = read_nrrd(&p, &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::U16(vec![1, 2, 256, 65535].into()));
        let g = o.volume.geometry();
        assert_eq!(g.spacing(), [2.0, 1.0, 3.0]);
        assert_eq!(g.direction(), [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        assert_eq!(g.origin(), [1.0, 2.0, 3.0]);
        assert_eq!(o.orientation().as_deref(), Some("ALS"));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn detached_gzip_int32_with_skips_and_frames() {
        let dir = scratch("detached");
        let values: Vec<i32> = vec![-5, 0, 7, 1000, 1, 2, 3, 4];
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(b"SKIP").unwrap();
        gz.write_all(&bytes).unwrap();
        let mut data = b"junk line\n".to_vec();
        data.extend(gz.finish().unwrap());
        std::fs::write(dir.join("d.raw.gz"), data).unwrap();
        std::fs::write(
            dir.join("d.nhdr"),
            "NRRD0005\ntype: int\ndimension: 4\nsizes: 2 2 1 2\nkinds: domain domain domain time\nspacings: 0.5 nan 2 1\naxis mins: 10 20 30 0\ncenters: node cell node ???\nendian: little\nencoding: gz\nline skip: 1\nbyte skip: 4\ndata file: d.raw.gz\n",
        )
        .unwrap();
        let o = read_nrrd(&dir.join("d.nhdr"), &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::I16(vec![-5, 0, 7, 1000].into()));
        assert_eq!(o.volume.geometry().spacing(), [0.5, 1.0, 2.0]);
        assert_eq!(o.volume.geometry().origin(), [10.0, 20.0, 30.0]);
        assert!(o.warnings.iter().any(|w| w.contains("first")), "{:?}", o.warnings);
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn ascii_list_and_end_aligned_raw() {
        let dir = scratch("list");
        std::fs::write(dir.join("s0.txt"), "1 2\n3 4\n").unwrap();
        std::fs::write(dir.join("s1.txt"), "5 6 7 8").unwrap();
        std::fs::write(
            dir.join("l.nhdr"),
            "NRRD0004\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\ndata file: LIST\ns0.txt\ns1.txt\n",
        )
        .unwrap();
        let o = read_nrrd(&dir.join("l.nhdr"), &Limits::default()).unwrap();
        assert_eq!(
            o.volume.data(),
            &VoxelData::F32(vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0].into())
        );
        std::fs::write(dir.join("e.raw"), [9u8, 9, 9, 1, 2, 3, 4]).unwrap();
        std::fs::write(
            dir.join("e.nhdr"),
            "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 2 2\nencoding: raw\nbyte skip: -1\ndata file: e.raw\n",
        )
        .unwrap();
        let o = read_nrrd(&dir.join("e.nhdr"), &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::U8(vec![1, 2, 3, 4].into()));
        assert_eq!(o.volume.dims(), [2, 2, 1]);
        // Byte skip −1 with gzip: the voxels are the decompressed stream's last bytes (a
        // data file with a header of its own before them, as pynrrd's test data has).
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        std::io::Write::write_all(&mut gz, &[7u8, 7, 7, 7, 7, 5, 6, 7, 8]).unwrap();
        std::fs::write(dir.join("g.raw.gz"), gz.finish().unwrap()).unwrap();
        std::fs::write(
            dir.join("g.nhdr"),
            "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 2 2\nencoding: gzip\nbyte skip: -1\ndata file: g.raw.gz\n",
        )
        .unwrap();
        let o = read_nrrd(&dir.join("g.nhdr"), &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::U8(vec![5, 6, 7, 8].into()));
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// A detached header with `byte skip: 0` whose gzip data file holds a header of its own
    /// before the voxels (pynrrd's `BallBinary30x30x30_nifti.nhdr`: a NIfTI as data file).
    #[test]
    fn compressed_data_longer_than_the_voxels_is_refused() {
        let dir = scratch("surplus");
        for (encoding, name) in [("gzip", "n.nii.gz"), ("bzip2", "n.raw.bz2")] {
            // A 4-byte "header", then the four int16 voxels 1, 2, 3, 4.
            let stream: Vec<u8> =
                [0xaa, 0xbb, 0xcc, 0xdd, 1, 0, 2, 0, 3, 0, 4, 0].into_iter().collect();
            let compressed = if encoding == "gzip" {
                let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
                gz.write_all(&stream).unwrap();
                gz.finish().unwrap()
            } else {
                let mut bz = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
                bz.write_all(&stream).unwrap();
                bz.finish().unwrap()
            };
            std::fs::write(dir.join(name), compressed).unwrap();
            let header = |skip: &str| {
                format!("NRRD0004\ntype: short\ndimension: 3\nsizes: 2 2 1\nendian: little\nencoding: {encoding}\n{skip}data file: {name}\n")
            };
            std::fs::write(dir.join("h.nhdr"), header("")).unwrap();
            let err = read_nrrd(&dir.join("h.nhdr"), &Limits::default()).unwrap_err().to_string();
            assert!(err.contains("holds 12 bytes, 4 more than"), "{err}");
            assert!(err.contains("byte skip: -1"), "{err}");
            assert_eq!(err.lines().count(), 1, "{err}");
            // What the message proposes reads the voxels; so does the byte skip that fits.
            for skip in ["byte skip: -1\n", "byte skip: 4\n"] {
                std::fs::write(dir.join("h.nhdr"), header(skip)).unwrap();
                let o = read_nrrd(&dir.join("h.nhdr"), &Limits::default()).unwrap();
                assert_eq!(o.volume.data(), &VoxelData::I16(vec![1, 2, 3, 4].into()), "{skip}");
            }
        }
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// A raw data file longer than the voxels is read from the skip, as teem reads it (and
    /// the in-place placement agrees).
    #[test]
    fn raw_data_longer_than_the_voxels_is_read_from_the_start() {
        let dir = scratch("raw-longer");
        std::fs::write(dir.join("r.raw"), [1u8, 2, 3, 4, 99, 99]).unwrap();
        let h = dir.join("r.nhdr");
        std::fs::write(
            &h,
            "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 2 2\nencoding: raw\ndata file: r.raw\n",
        )
        .unwrap();
        let o = read_nrrd(&h, &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::U8(vec![1, 2, 3, 4].into()));
        assert_eq!(placement(&h).unwrap().unwrap().offset, 0);
        std::fs::remove_dir_all(dir).unwrap();
    }

    /// pynrrd's cases in the shared data folder (peer-cases/README.md says what pynrrd does
    /// with each): the NIfTI-as-data-file header without a byte skip is refused, the one
    /// with `byte skip: -1` reads the reference voxels.
    #[test]
    fn pynrrd_nifti_data_file_cases() {
        let Some(data) = voxcast_testkit::data_dir() else { return };
        let cases = data.join("peer-cases");
        let err = read_nrrd(&cases.join("BallBinary30x30x30_nifti.nhdr"), &Limits::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("holds 54352 bytes, 352 more than"), "{err}");
        let reference =
            read_nrrd(&cases.join("BallBinary30x30x30.nrrd"), &Limits::default()).unwrap();
        let end = cases.join("BallBinary30x30x30_byteskip_minus_one_nifti.nhdr");
        let o = read_nrrd(&end, &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), reference.volume.data());
    }

    #[test]
    fn short_data_says_expected_and_found() {
        let dir = scratch("short");
        let p = dir.join("s.nrrd");
        std::fs::write(&p, b"NRRD0004\ntype: short\ndimension: 3\nsizes: 4 4 4\nendian: little\nencoding: raw\n\n0123").unwrap();
        let header_len = 77;
        let err = read_nrrd(&p, &Limits::default()).unwrap_err();
        assert!(
            matches!(err, IoError::Truncated { expected, found, .. } if expected == header_len + 128 && found == header_len + 4),
            "{err}"
        );
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn multi_component_is_refused() {
        let dir = scratch("rgb");
        let p = dir.join("c.nrrd");
        std::fs::write(&p, b"NRRD0004\ntype: uchar\ndimension: 4\nsizes: 3 2 2 2\nkinds: RGB-color domain domain domain\nencoding: raw\n\n").unwrap();
        let err = read_nrrd(&p, &Limits::default()).unwrap_err();
        assert!(matches!(err, IoError::UnsupportedField { .. }), "{err}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
