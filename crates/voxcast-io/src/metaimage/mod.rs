//! MetaImage (`.mha`, data in the same file; `.mhd`, data in other files), as ITK's MetaIO
//! reads it.
//!
//! **Read:**
//! - Header lines `Key = Value` up to and including `ElementDataFile`, which MetaIO requires
//!   to be last. Keys are matched without regard to case; unknown keys are ignored.
//! - `ObjectType` (must be `Image` when given), `NDims` (1 to 16), `DimSize`, `ElementType`
//!   (`MET_UCHAR`, `MET_USHORT`, `MET_SHORT`, `MET_FLOAT` stay native; `MET_CHAR`,
//!   `MET_INT`, `MET_UINT`, `MET_LONG`/`MET_ULONG` (4 bytes, as MetaIO), `MET_LONG_LONG`,
//!   `MET_ULONG_LONG` and `MET_DOUBLE` convert by [`crate::scalar`]'s rule; `MET_ASCII_CHAR`
//!   is read as u8), `ElementNumberOfChannels` (1 only).
//! - Geometry, with ITK's defaults when missing: `ElementSpacing` (else `ElementSize`, else
//!   1), `Offset` / `Position` / `Origin` (else 0), `TransformMatrix` / `Rotation` /
//!   `Orientation` (else identity; each run of NDims numbers is one axis's direction, as ITK's
//!   `MetaImageIO` reads it). The world space is ITK's LPS, reported as
//!   [`crate::Opened::space`]. `AnatomicalOrientation` and `CenterOfRotation` are ignored (ITK
//!   ignores them on reading too).
//! - `ElementByteOrderMSB` / `BinaryDataByteOrderMSB` (default little-endian); `BinaryData =
//!   False` (ASCII values); `HeaderSize` (bytes to skip in each data file; `-1`: the data ends
//!   at the end of the file); `CompressedData = True` (zlib, or gzip, told apart by the first
//!   bytes, as MetaIO's `inflateInit2(…, 47)`). `CompressedDataSize` is not trusted: the
//!   whole stream the file holds is inflated, and a warning says when the header's size
//!   disagrees with the file (frogtissue.mhd, where MetaIO itself drops the last 996,715
//!   voxels).
//! - `ElementDataFile`: `LOCAL` (after the header), a file name relative to the header's
//!   folder, `LIST [subdim]` (one file per line after the header), or a pattern
//!   `name%03d.raw min max step [subdim]`.
//! - NDims below 3 pads with axes of size 1; above 3 reads the first volume, with a warning.
//!
//! **Rejected** (one-line errors naming the field): other object types, multi-channel data,
//! `MET_*_ARRAY` and unknown element types, missing `NDims`, `DimSize`, `ElementType` or
//! `ElementDataFile`, value counts that do not match `NDims`, a singular `TransformMatrix`,
//! fewer bytes than the header claims (expected and found are in the message), anything over
//! the [`crate::Limits`].

use std::path::{Path, PathBuf};

use voxcast::volume::Volume;

use crate::limits::{Compression, Limits};
use crate::opened::{geometry_from_axes, Opened};
use crate::orientation::AnatomicalSpace;
use crate::payload::{
    clip, expand_pattern, read_header_lines, read_values, Encoding, Skip, Surplus, Values,
};
use crate::raw::Endian;
use crate::scalar::{decode_scalars, ScalarType};
use crate::IoError;

/// The format's name in messages.
pub const FORMAT: &str = "MetaImage";

/// A parsed MetaImage header.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Samples along each axis.
    pub dims: Vec<usize>,
    /// The stored type.
    pub ty: ScalarType,
    /// Spacing per axis.
    pub spacing: Vec<f64>,
    /// World position of the first voxel.
    pub origin: Vec<f64>,
    /// `TransformMatrix` as written (NDims² numbers, one axis direction after another).
    pub transform: Vec<f64>,
    /// Byte order.
    pub endian: Endian,
    /// False for ASCII data.
    pub binary: bool,
    /// True for zlib-compressed data.
    pub compressed: bool,
    /// `CompressedDataSize`, where given.
    pub compressed_size: Option<u64>,
    /// `HeaderSize` (−1: data at the end of the file).
    pub header_size: i64,
    /// The data files (the header's own file for `LOCAL`).
    pub files: Vec<PathBuf>,
    /// Where the data starts in the header's own file, for `LOCAL`.
    pub local_offset: Option<u64>,
}

/// Reads and parses the header of a MetaImage file.
fn read_header(path: &Path) -> Result<Header, IoError> {
    let (lines, offset) = read_header_lines(path, |_, line| {
        !key_of(line).is_some_and(|k| k.eq_ignore_ascii_case("ElementDataFile"))
    })?;
    parse_header(path, &lines, offset)
}

/// The first three dims (missing ones 1).
fn spatial_dims(header: &Header) -> [usize; 3] {
    let mut dims = [1usize; 3];
    for (d, s) in dims.iter_mut().zip(&header.dims) {
        *d = *s;
    }
    dims
}

/// Where the voxels of `path`'s (first) volume lie, when they can be read in place: binary,
/// uncompressed, one data file (`LOCAL` or named), a type kept native (u8, u16, i16, f32).
/// `None` for the rest (compressed, ASCII, lists and patterns of files, converted types),
/// which only [`read_metaimage`] reads.
pub fn placement(path: &Path) -> Result<Option<crate::bricks::Placement>, IoError> {
    let header = read_header(path)?;
    let Some(voxel_type) = header.ty.native() else { return Ok(None) };
    if !header.binary || header.compressed || header.files.len() != 1 {
        return Ok(None);
    }
    let file = header.files[0].clone();
    let dims = spatial_dims(&header);
    let geometry = geometry_of(path, &header, dims)?;
    let base = header.local_offset.unwrap_or(0);
    let offset = match header.header_size {
        -1 => {
            // The data ends at the end of the file: all of it, every volume after the first.
            let total = header
                .dims
                .iter()
                .try_fold(header.ty.size_bytes() as u64, |a, d| a.checked_mul(*d as u64))
                .ok_or_else(|| IoError::header(path, "DimSize", "the voxel count overflows"))?;
            crate::bricks::end_aligned(&file, total)?
        }
        h => base + h as u64,
    };
    Ok(Some(crate::bricks::Placement {
        file,
        offset,
        geometry,
        voxel_type,
        endian: header.endian,
        space: Some(AnatomicalSpace::Lps),
    }))
}

/// Reads a MetaImage file.
pub fn read_metaimage(path: &Path, limits: &Limits) -> Result<Opened, IoError> {
    let header = read_header(path)?;
    let mut warnings = Vec::new();
    let n = header.dims.len();
    let dims = spatial_dims(&header);
    if n > 3 {
        let frames: u64 = header.dims[3..].iter().map(|d| *d as u64).product();
        if frames > 1 {
            warnings.push(format!(
                "{frames} volumes along the axes after the third: reading the first"
            ));
        }
    }
    limits.check_volume(path, dims, header.ty.size_bytes())?;
    let need: u64 = dims.iter().map(|d| *d as u64).product();
    let total = header
        .dims
        .iter()
        .map(|d| *d as u64)
        .try_fold(1u64, |a, d| a.checked_mul(d))
        .unwrap_or(u64::MAX);
    let nfiles = header.files.len() as u64;
    if total % nfiles != 0 {
        return Err(IoError::header(
            path,
            "ElementDataFile",
            format!("{nfiles} files cannot share {total} values evenly"),
        ));
    }
    let per_file = total / nfiles;

    let encoding = match (header.binary, header.compressed) {
        (_, true) => Encoding::Compressed(Compression::ZlibOrGzip),
        (true, false) => Encoding::Raw,
        (false, false) => Encoding::Ascii,
    };
    let mut bytes = Vec::new();
    let mut read = 0u64;
    let mut out_endian = header.endian;
    for (index, file) in header.files.iter().enumerate() {
        if read >= need {
            break;
        }
        let base = header.local_offset.filter(|_| index == 0).unwrap_or(0);
        let skip = match (header.header_size, header.compressed) {
            (-1, false) => Skip { offset: base, lines: 0, bytes: None },
            (-1, true) => {
                // Compressed data at the end of the file: only its stated size says where.
                let size = header.compressed_size.ok_or_else(|| {
                    IoError::header(
                        path,
                        "HeaderSize",
                        "-1 with CompressedData needs CompressedDataSize",
                    )
                })?;
                let len = file_len(file)?;
                crate::limits::check_file_holds(file, "the file", len, base, size)?;
                Skip::at(len - size)
            }
            // MetaIO skips HeaderSize bytes of the data file (before inflating).
            (h, _) => Skip::at(base + h as u64),
        };
        if let (Some(size), true, 1) =
            (header.compressed_size, header.compressed, header.files.len())
        {
            let holds = file_len(file)?.saturating_sub(skip.offset);
            if holds != size {
                warnings.push(format!(
                    "CompressedDataSize = {size} but the data file holds {holds} compressed bytes: reading the whole stream"
                ));
            }
        }
        let take = (need - read).min(per_file);
        let values = Values { ty: header.ty, count: per_file, take, surplus: Surplus::Ignored };
        let (b, e) = read_values(file, skip, encoding, values, header.endian, limits)?;
        out_endian = e;
        if bytes.is_empty() {
            bytes = b;
        } else {
            bytes.extend_from_slice(&b);
        }
        read += take;
    }
    finish(path, &header, dims, &bytes, out_endian, warnings)
}

fn file_len(path: &Path) -> Result<u64, IoError> {
    Ok(std::fs::metadata(path).map_err(|e| IoError::os(path, e))?.len())
}

fn finish(
    path: &Path,
    header: &Header,
    dims: [usize; 3],
    bytes: &[u8],
    endian: Endian,
    warnings: Vec<String>,
) -> Result<Opened, IoError> {
    let geometry = geometry_of(path, header, dims)?;
    let data = decode_scalars(bytes, header.ty, endian);
    let volume = Volume::new(geometry, data)?;
    Ok(Opened { volume, format: FORMAT, space: Some(AnatomicalSpace::Lps), warnings })
}

/// The grid the header describes (LPS world).
fn geometry_of(
    path: &Path,
    header: &Header,
    dims: [usize; 3],
) -> Result<voxcast::volume::Geometry, IoError> {
    let n = header.dims.len();
    let mut axes = [[0.0f64; 3]; 3];
    let mut origin = [0.0f64; 3];
    for (j, axis) in axes.iter_mut().enumerate() {
        if j >= n {
            axis[j] = 1.0;
            continue;
        }
        for (r, a) in axis.iter_mut().enumerate().take(n.min(3)) {
            *a = header.transform[j * n + r] * header.spacing[j];
        }
        if n < 3 {
            // Lower-dimensional images: the missing world axes are unit axes.
            if j < n && axis.iter().all(|v| *v == 0.0) {
                axis[j] = header.spacing[j];
            }
        }
    }
    for (o, h) in origin.iter_mut().zip(&header.origin) {
        *o = *h;
    }
    geometry_from_axes(path, "TransformMatrix", dims, axes, origin)
}

/// The key of a `Key = Value` line.
fn key_of(line: &str) -> Option<&str> {
    let (k, _) = line.split_once('=')?;
    Some(k.trim())
}

/// Parses the header lines (the last being `ElementDataFile`); `offset` is the byte after
/// them.
pub fn parse_header(path: &Path, lines: &[String], offset: u64) -> Result<Header, IoError> {
    let mut fields: Vec<(String, String, String)> = Vec::new();
    for line in lines {
        if line.trim().is_empty() || line.trim_start().starts_with('#') {
            continue;
        }
        let Some((k, v)) = line.split_once('=') else {
            return Err(IoError::header(
                path,
                "header",
                format!("line '{}' is not 'Key = Value'", clip(line)),
            ));
        };
        let key = k.trim().to_ascii_lowercase();
        fields.push((key, k.trim().to_string(), v.trim().to_string()));
    }
    let get = |keys: &[&str]| {
        keys.iter().find_map(|key| {
            fields.iter().find(|(k, _, _)| k == key).map(|(_, n, v)| (n.as_str(), v.as_str()))
        })
    };
    let missing = |f: &str| IoError::header(path, f, "missing");
    let bool_of = |keys: &[&str], default: bool| -> Result<bool, IoError> {
        match get(keys) {
            None => Ok(default),
            Some((n, v)) => match v.to_ascii_lowercase().as_str() {
                "true" | "1" | "yes" => Ok(true),
                "false" | "0" | "no" => Ok(false),
                _ => Err(IoError::header(
                    path,
                    n,
                    format!("'{}' is neither True nor False", clip(v)),
                )),
            },
        }
    };
    if let Some((n, v)) = get(&["objecttype"]) {
        if !v.eq_ignore_ascii_case("image") {
            return Err(IoError::unsupported_field(path, n, v, "only Image objects are read"));
        }
    }
    let (name, v) = get(&["ndims"]).ok_or_else(|| missing("NDims"))?;
    let ndims: usize = v.parse().ok().filter(|d| (1..=16).contains(d)).ok_or_else(|| {
        IoError::header(path, name, format!("'{}' is not a number from 1 to 16", clip(v)))
    })?;
    let numbers = |keys: &[&str], count: usize| -> Result<Option<Vec<f64>>, IoError> {
        let Some((n, v)) = get(keys) else { return Ok(None) };
        let values: Option<Vec<f64>> =
            v.split_whitespace().map(|w| w.parse::<f64>().ok()).collect();
        match values {
            Some(vals) if vals.len() == count && vals.iter().all(|x| x.is_finite()) => {
                Ok(Some(vals))
            }
            _ => Err(IoError::header(path, n, format!("'{}' is not {count} numbers", clip(v)))),
        }
    };
    let (name, v) = get(&["dimsize"]).ok_or_else(|| missing("DimSize"))?;
    let dims: Vec<usize> = v
        .split_whitespace()
        .map(|w| w.parse::<usize>().ok().filter(|d| *d > 0))
        .collect::<Option<_>>()
        .filter(|d: &Vec<usize>| d.len() == ndims)
        .ok_or_else(|| {
            IoError::header(path, name, format!("'{}' is not {ndims} sizes of at least 1", clip(v)))
        })?;
    let (name, v) = get(&["elementtype"]).ok_or_else(|| missing("ElementType"))?;
    let ty = element_type(v).ok_or_else(|| {
        IoError::unsupported_field(path, name, v, "MET_CHAR, MET_UCHAR, MET_SHORT, MET_USHORT, MET_INT, MET_UINT, MET_LONG, MET_ULONG, MET_LONG_LONG, MET_ULONG_LONG, MET_FLOAT and MET_DOUBLE are")
    })?;
    if let Some((n, v)) = get(&["elementnumberofchannels"]) {
        if v.trim() != "1" {
            return Err(IoError::unsupported_field(path, n, v, "only one channel is read"));
        }
    }
    let spacing = match numbers(&["elementspacing"], ndims)? {
        Some(s) => s,
        None => numbers(&["elementsize"], ndims)?.unwrap_or_else(|| vec![1.0; ndims]),
    };
    if let Some(j) = spacing.iter().position(|s| *s <= 0.0) {
        return Err(IoError::header(
            path,
            "ElementSpacing",
            format!("spacing {} of axis {j} is not positive", spacing[j]),
        ));
    }
    let origin =
        numbers(&["offset", "position", "origin"], ndims)?.unwrap_or_else(|| vec![0.0; ndims]);
    let transform = numbers(&["transformmatrix", "rotation", "orientation"], ndims * ndims)?
        .unwrap_or_else(|| {
            (0..ndims * ndims).map(|i| if i % (ndims + 1) == 0 { 1.0 } else { 0.0 }).collect()
        });
    let msb = match get(&["binarydatabyteordermsb"]) {
        Some(_) => bool_of(&["binarydatabyteordermsb"], false)?,
        None => bool_of(&["elementbyteordermsb"], false)?,
    };
    let binary = bool_of(&["binarydata"], true)?;
    let compressed = bool_of(&["compresseddata"], false)?;
    let compressed_size = match get(&["compresseddatasize"]) {
        None => None,
        Some((n, v)) => Some(
            v.parse::<u64>()
                .map_err(|_| IoError::header(path, n, format!("'{}' is not a size", clip(v))))?,
        ),
    };
    let header_size = match get(&["headersize"]) {
        None => 0,
        Some((n, v)) => v.parse::<i64>().ok().filter(|h| *h >= -1).ok_or_else(|| {
            IoError::header(path, n, format!("'{}' is not -1 or a size", clip(v)))
        })?,
    };
    let (name, v) = get(&["elementdatafile"]).ok_or_else(|| missing("ElementDataFile"))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let words: Vec<&str> = v.split_whitespace().collect();
    let (files, local_offset) = if v.eq_ignore_ascii_case("local") {
        (vec![path.to_path_buf()], Some(offset))
    } else if words.first().is_some_and(|w| w.eq_ignore_ascii_case("list")) {
        // MetaIO reads the rest of the header file as the list, one name per line.
        let (rest, _) = read_header_lines(path, |_, _| true)?;
        let names: Vec<PathBuf> = rest[lines.len()..]
            .iter()
            .map(|l| l.trim())
            .filter(|l| !l.is_empty())
            .map(|l| dir.join(l))
            .collect();
        if names.is_empty() {
            return Err(IoError::header(path, name, "LIST is followed by no file names"));
        }
        (names, None)
    } else if words.len() >= 4 && words[0].contains('%') {
        let num = |i: usize| {
            words[i].parse::<i64>().map_err(|_| {
                IoError::header(path, name, format!("'{}' is not an integer", clip(words[i])))
            })
        };
        let names = expand_pattern(path, name, words[0], num(1)?, num(2)?, num(3)?)?;
        (names.iter().map(|f| dir.join(f)).collect(), None)
    } else if v.is_empty() {
        return Err(IoError::header(path, name, "empty"));
    } else {
        (vec![dir.join(v)], None)
    };
    Ok(Header {
        dims,
        ty,
        spacing,
        origin,
        transform,
        endian: if msb { Endian::Big } else { Endian::Little },
        binary,
        compressed,
        compressed_size,
        header_size,
        files,
        local_offset,
    })
}

/// MetaIO's element types (sizes as MetaIO defines them: `MET_LONG` is 4 bytes).
fn element_type(v: &str) -> Option<ScalarType> {
    Some(match v.trim().to_ascii_uppercase().as_str() {
        "MET_CHAR" => ScalarType::I8,
        "MET_UCHAR" | "MET_ASCII_CHAR" => ScalarType::U8,
        "MET_SHORT" => ScalarType::I16,
        "MET_USHORT" => ScalarType::U16,
        "MET_INT" | "MET_LONG" => ScalarType::I32,
        "MET_UINT" | "MET_ULONG" => ScalarType::U32,
        "MET_LONG_LONG" => ScalarType::I64,
        "MET_ULONG_LONG" => ScalarType::U64,
        "MET_FLOAT" => ScalarType::F32,
        "MET_DOUBLE" => ScalarType::F64,
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;
    use voxcast::volume::VoxelData;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("voxcast-mha-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn local_big_endian_with_transform() {
        let dir = scratch("local");
        let p = dir.join("a.mha");
        let mut f = std::fs::File::create(&p).unwrap();
        write!(f, "ObjectType = Image\nNDims = 3\nDimSize = 2 1 1\nElementSpacing = 0.5 2 3\nPosition = 1 2 3\nTransformMatrix = 0 1 0 -1 0 0 0 0 1\nElementByteOrderMSB = True\nElementType = MET_SHORT\nElementDataFile = LOCAL\n").unwrap();
        f.write_all(&[0xff, 0xfe, 0x01, 0x00]).unwrap();
        drop(f);
        let o = read_metaimage(&p, &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::I16(vec![-2, 256].into()));
        let g = o.volume.geometry();
        assert_eq!(g.spacing(), [0.5, 2.0, 3.0]);
        assert_eq!(g.origin(), [1.0, 2.0, 3.0]);
        // Axis 0 points along world +y, axis 1 along world −x.
        assert_eq!(g.direction(), [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        assert_eq!(o.orientation().as_deref(), Some("PRS"));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn compressed_pattern_and_end_aligned() {
        let dir = scratch("pattern");
        for k in 0..2u8 {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            z.write_all(&[k, k + 10]).unwrap();
            std::fs::write(dir.join(format!("s{k:02}.z")), z.finish().unwrap()).unwrap();
        }
        std::fs::write(dir.join("p.mhd"), "NDims = 3\nDimSize = 2 1 2\nElementType = MET_UCHAR\nCompressedData = True\nElementDataFile = s%02d.z 0 1 1\n").unwrap();
        let o = read_metaimage(&dir.join("p.mhd"), &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::U8(vec![0, 10, 1, 11].into()));
        std::fs::write(dir.join("e.raw"), [7u8, 7, 1, 2]).unwrap();
        std::fs::write(dir.join("e.mhd"), "NDims = 2\nDimSize = 2 1\nElementType = MET_UCHAR\nHeaderSize = -1\nElementDataFile = e.raw\n").unwrap();
        let o = read_metaimage(&dir.join("e.mhd"), &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::U8(vec![1, 2].into()));
        std::fs::write(dir.join("t.mhd"), "NDims = 3\nDimSize = 1 1 2\nBinaryData = False\nElementType = MET_DOUBLE\nElementDataFile = LIST\nt0.txt\nt1.txt\n").unwrap();
        std::fs::write(dir.join("t0.txt"), "1.5").unwrap();
        std::fs::write(dir.join("t1.txt"), "-2.25\n").unwrap();
        let o = read_metaimage(&dir.join("t.mhd"), &Limits::default()).unwrap();
        assert_eq!(o.volume.data(), &VoxelData::F32(vec![1.5, -2.25].into()));
        std::fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn bad_headers_name_the_field() {
        let dir = scratch("bad");
        let p = dir.join("b.mhd");
        std::fs::write(
            &p,
            "NDims = 3\nDimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = x.raw\n",
        )
        .unwrap();
        let e = read_metaimage(&p, &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("DimSize"), "{e}");
        std::fs::write(
            &p,
            "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR_ARRAY\nElementDataFile = x.raw\n",
        )
        .unwrap();
        let e = read_metaimage(&p, &Limits::default()).unwrap_err();
        assert!(matches!(e, IoError::UnsupportedField { .. }), "{e}");
        std::fs::write(&p, "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n").unwrap();
        let e = read_metaimage(&p, &Limits::default()).unwrap_err();
        assert!(e.to_string().contains("ElementDataFile"), "{e}");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
