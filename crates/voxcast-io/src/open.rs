//! Opening whatever the user names: `phantom:NAME[:N[:TYPE]]`, or a file by extension (and,
//! for an unknown extension, by its first bytes).

use std::path::{Path, PathBuf};

use voxcast::phantom::PhantomSpec;
use voxcast::Volume;

use crate::bricks::Placement;
use crate::limits::Limits;
use crate::opened::Opened;
use crate::raw::{read_raw, RawOptions};
use crate::IoError;

/// The prefix that names a built-in phantom instead of a file.
pub const PHANTOM_PREFIX: &str = "phantom:";

/// Opens `input`: a phantom (`phantom:shepp-logan:128`), or a file. Raw files are read with
/// `raw` (dims and type may also come from the name); other formats are refused clearly
/// until their readers land. Files are read within the default [`Limits`].
pub fn open_volume(input: &str, raw: &RawOptions) -> Result<Volume, IoError> {
    open_volume_with_limits(input, raw, &Limits::default())
}

/// [`open_volume`] within the given limits.
pub fn open_volume_with_limits(
    input: &str,
    raw: &RawOptions,
    limits: &Limits,
) -> Result<Volume, IoError> {
    open(input, raw, limits).map(|o| o.volume)
}

/// Opens `input` as [`open_volume`] does, and also returns the format, the patient space
/// and any warnings about the file.
pub fn open(input: &str, raw: &RawOptions, limits: &Limits) -> Result<Opened, IoError> {
    if let Some(spec) = input.strip_prefix(PHANTOM_PREFIX) {
        let mut volume = PhantomSpec::parse(spec)?.generate()?;
        if let Some(spacing) = raw.spacing {
            let g = voxcast::Geometry::with_spacing(volume.dims(), spacing)?;
            volume = Volume::new(g, volume.data().clone())?;
        }
        return Ok(Opened::plain(volume, "phantom"));
    }
    let path = Path::new(input);
    if !path.exists() {
        return Err(IoError::os(path, std::io::Error::from(std::io::ErrorKind::NotFound)));
    }
    #[cfg(feature = "zarr")]
    if crate::zarr::is_zarr(path) {
        let selection =
            crate::zarr::Selection { level: raw.level, channel: raw.channel, frame: raw.frame };
        return crate::zarr::read_zarr(path, &selection, limits);
    }
    if path.is_dir() {
        return open_folder(path, raw, limits);
    }
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("").to_ascii_lowercase();
    let ext = name.rsplit('.').next().unwrap_or("");
    let raw_file = || read_raw(path, raw).map(|v| Opened::plain(v, "raw"));
    match ext {
        "raw" | "dat" | "bin" | "img8" | "img16" => raw_file(),
        "nrrd" | "nhdr" => crate::nrrd::read_nrrd(path, limits),
        "mha" | "mhd" => crate::metaimage::read_metaimage(path, limits),
        "nii" | "hdr" => crate::nifti::read_nifti(path, &nifti_options(raw), limits),
        "gz" if name.ends_with(".nii.gz") || name.ends_with(".hdr.gz") => {
            crate::nifti::read_nifti(path, &nifti_options(raw), limits)
        }
        "img" if crate::nifti::has_header_beside(path) => {
            crate::nifti::read_nifti(path, &nifti_options(raw), limits)
        }
        "vtk" => crate::vtk::read_legacy(path, limits),
        "vti" => crate::vtk::read_vti(path, limits),
        "dcm" => open_dicom(path, raw, limits),
        "tif" | "tiff" => crate::tiff::read_tiff_stack(path, raw.spacing, limits),
        "png" => Err(IoError::InvalidRequest {
            path: path.into(),
            option: "input",
            message: "a PNG is one slice: name the folder of numbered slices".into(),
        }),
        _ if raw.is_given() || crate::raw::layout_from_name(path).is_some() => raw_file(),
        _ => match sniff(path) {
            Some(Sniffed::Nrrd) => crate::nrrd::read_nrrd(path, limits),
            Some(Sniffed::MetaImage) => crate::metaimage::read_metaimage(path, limits),
            Some(Sniffed::VtkLegacy) => crate::vtk::read_legacy(path, limits),
            Some(Sniffed::VtkXml) => crate::vtk::read_vti(path, limits),
            None if has_dicm_magic(path) => open_dicom(path, raw, limits),
            None => Err(IoError::UnknownFormat { path: path.into() }),
        },
    }
}

/// Where `input`'s voxels lie, when they can be read in place a box at a time (what
/// out-of-core rendering and streaming need), told apart as [`open`] tells formats apart:
/// a raw file, raw-encoded NRRD in one file, binary uncompressed MetaImage in one file and
/// uncompressed NIfTI, each of a type kept native (u8, u16, i16, f32). `Ok(None)` for a
/// phantom, a folder and any other file or encoding, which only [`open`] reads; header
/// errors are errors.
pub fn placement(input: &str, raw: &RawOptions) -> Result<Option<Placement>, IoError> {
    let path = Path::new(input);
    if input.starts_with(PHANTOM_PREFIX) || !path.is_file() {
        return Ok(None);
    }
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("").to_ascii_lowercase();
    let ext = name.rsplit('.').next().unwrap_or("");
    let raw_file = || crate::raw::placement(path, raw).map(Some);
    match ext {
        "raw" | "dat" | "bin" | "img8" | "img16" => raw_file(),
        "nrrd" | "nhdr" => crate::nrrd::placement(path),
        "mha" | "mhd" => crate::metaimage::placement(path),
        "nii" | "hdr" => crate::nifti::placement(path, &nifti_options(raw)),
        "img" if crate::nifti::has_header_beside(path) => {
            crate::nifti::placement(path, &nifti_options(raw))
        }
        "gz" | "vtk" | "vti" | "dcm" | "tif" | "tiff" | "png" => Ok(None),
        _ if raw.is_given() || crate::raw::layout_from_name(path).is_some() => raw_file(),
        _ => match sniff(path) {
            Some(Sniffed::Nrrd) => crate::nrrd::placement(path),
            Some(Sniffed::MetaImage) => crate::metaimage::placement(path),
            _ => Ok(None),
        },
    }
}

/// The NIfTI options from the caller's.
fn nifti_options(raw: &RawOptions) -> crate::nifti::NiftiOptions {
    crate::nifti::NiftiOptions { frame: raw.frame.unwrap_or(0) }
}

/// True when the file has DICOM's `DICM` at byte 128.
fn has_dicm_magic(path: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 132];
    std::fs::File::open(path).and_then(|mut f| f.read_exact(&mut head)).is_ok()
        && &head[128..] == b"DICM"
}

/// The Media Storage SOP Class UID of a DICOMDIR (PS3.10 §8.6: Media Storage Directory).
const MEDIA_STORAGE_DIRECTORY: &str = "1.2.840.10008.1.3.10";

/// True when `path` is a DICOMDIR: named `DICOMDIR`, or a Part 10 file whose file meta group
/// gives the Media Storage Directory SOP class. It indexes a file set and holds no image, so
/// a folder read skips it (pydicom's `dicomdirtests/` hold several, named `DICOMDIR-…`).
pub(crate) fn is_dicomdir(path: &Path) -> bool {
    path.file_name().is_some_and(|n| n.eq_ignore_ascii_case("DICOMDIR"))
        || media_storage_class(path).is_some_and(|c| c == MEDIA_STORAGE_DIRECTORY)
}

/// The Media Storage SOP Class UID (0002,0002) from the file meta group of a Part 10 file
/// (explicit VR little endian, PS3.10 §7.1), read from its first 4 KiB.
fn media_storage_class(path: &Path) -> Option<String> {
    use std::io::Read;
    let mut head = Vec::with_capacity(4096);
    std::fs::File::open(path).ok()?.take(4096).read_to_end(&mut head).ok()?;
    if head.get(128..132)? != b"DICM" {
        return None;
    }
    let mut at = 132;
    while let Some(h) = head.get(at..at + 8) {
        let (group, element) = (u16::from_le_bytes([h[0], h[1]]), u16::from_le_bytes([h[2], h[3]]));
        if group != 0x0002 {
            return None;
        }
        let long = matches!(
            &h[4..6],
            b"OB"
                | b"OW"
                | b"SQ"
                | b"UN"
                | b"UT"
                | b"UC"
                | b"UR"
                | b"OD"
                | b"OF"
                | b"OL"
                | b"OV"
                | b"SV"
                | b"UV"
        );
        let (len, value_at) = if long {
            let l = head.get(at + 8..at + 12)?;
            (u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize, at + 12)
        } else {
            (u16::from_le_bytes([h[6], h[7]]) as usize, at + 8)
        };
        if element == 0x0002 {
            let value = head.get(value_at..value_at.checked_add(len)?)?;
            return Some(String::from_utf8_lossy(value).trim_matches(['\0', ' ']).to_string());
        }
        at = value_at.checked_add(len)?;
    }
    None
}

/// True when `path` is a file a DICOM folder read takes: `DICM` at byte 128 and not a
/// DICOMDIR.
fn is_dicom_image_file(path: &Path) -> bool {
    path.is_file() && has_dicm_magic(path) && !is_dicomdir(path)
}

/// A folder: a DICOM series when it holds DICOM files (`DICM` at byte 128; a DICOMDIR does
/// not count), else a stack of numbered PNG or TIFF slices.
fn open_folder(path: &Path, raw: &RawOptions, limits: &Limits) -> Result<Opened, IoError> {
    let entries = std::fs::read_dir(path).map_err(|e| IoError::os(path, e))?;
    let dicom = entries.flatten().any(|e| is_dicom_image_file(&e.path()));
    if dicom {
        return open_dicom(path, raw, limits);
    }
    crate::tiff::read_slice_folder(path, raw.spacing, limits).map_err(|e| {
        // A folder of series folders (a study): say so rather than "no slices".
        let series = dicom_subfolders(path);
        if series.is_empty() {
            return e;
        }
        let shown: Vec<&str> = series.iter().take(5).map(String::as_str).collect();
        IoError::InvalidRequest {
            path: path.into(),
            option: "input",
            message: format!(
                "the folder holds no volume, but {} of its subfolders hold DICOM files ({}{}): name one of them",
                series.len(),
                shown.join(", "),
                if series.len() > 5 { ", …" } else { "" }
            ),
        }
    })
}

/// The folders under `path` (to 4 levels down, as patient/study/series/… folders of a
/// DICOMDIR file set nest) that hold a DICOM file, as paths relative to `path`, sorted (the
/// first 64 entries of each folder looked at, 256 folders at most).
fn dicom_subfolders(path: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut pending = vec![(path.to_path_buf(), 0)];
    let mut visited = 0;
    while let Some((folder, depth)) = pending.pop() {
        visited += 1;
        if visited > 256 {
            break;
        }
        let Ok(entries) = std::fs::read_dir(&folder) else { continue };
        let entries: Vec<PathBuf> = entries.flatten().take(64).map(|e| e.path()).collect();
        if depth > 0 && entries.iter().any(|f| is_dicom_image_file(f)) {
            if let Ok(relative) = folder.strip_prefix(path) {
                found.push(relative.to_string_lossy().into_owned());
            }
            continue;
        }
        if depth < 4 {
            pending.extend(entries.into_iter().filter(|p| p.is_dir()).map(|p| (p, depth + 1)));
        }
    }
    found.sort();
    found
}

/// A DICOM series from a folder, or a single DICOM file (one slice or a multi-frame object).
#[cfg(feature = "dicom")]
fn open_dicom(path: &Path, raw: &RawOptions, limits: &Limits) -> Result<Opened, IoError> {
    let options = crate::dicom::DicomOptions { series: raw.series.clone() };
    crate::dicom::read_dicom_series(&[path.to_path_buf()], &options, limits)
}

/// DICOM needs the `dicom` feature.
#[cfg(not(feature = "dicom"))]
fn open_dicom(path: &Path, _raw: &RawOptions, _limits: &Limits) -> Result<Opened, IoError> {
    Err(IoError::Unsupported {
        path: path.into(),
        format: "DICOM (voxcast-io built without its dicom feature)",
    })
}

/// A format recognised by its first bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sniffed {
    /// `NRRD000N`.
    Nrrd,
    /// A first line `ObjectType = …` or `NDims = …`.
    MetaImage,
    /// `# vtk DataFile Version`.
    VtkLegacy,
    /// XML whose root is `<VTKFile`.
    VtkXml,
}

/// Recognises a file by its first bytes (for names with no known extension).
pub fn sniff(path: &Path) -> Option<Sniffed> {
    use std::io::Read;
    let mut head = [0u8; 256];
    let mut file = std::fs::File::open(path).ok()?;
    let n = file.read(&mut head).ok()?;
    sniff_bytes(&head[..n])
}

/// Recognises a format from the first bytes of a file.
pub fn sniff_bytes(head: &[u8]) -> Option<Sniffed> {
    let text = String::from_utf8_lossy(head);
    let first = text.lines().next().unwrap_or("").trim();
    let key = first.split('=').next().unwrap_or("").trim().to_ascii_lowercase();
    if head.starts_with(b"NRRD000") {
        Some(Sniffed::Nrrd)
    } else if head.starts_with(b"# vtk DataFile") {
        Some(Sniffed::VtkLegacy)
    } else if text.contains("<VTKFile") {
        Some(Sniffed::VtkXml)
    } else if first.contains('=') && (key == "objecttype" || key == "ndims") {
        Some(Sniffed::MetaImage)
    } else {
        None
    }
}
