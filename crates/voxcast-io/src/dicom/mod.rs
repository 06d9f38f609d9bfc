//! DICOM series (a folder of Part 10 files, or a list of them) through dicom-rs
//! (`dicom-object`, `dicom-pixeldata`).
//!
//! **Read:**
//! - Files: those with `DICM` at byte 128 (other files in the folder, such as `SHA256SUMS`,
//!   are skipped), except a DICOMDIR (named so, or of the Media Storage Directory class
//!   1.2.840.10008.1.3.10: an index, not an image); the folder is not searched
//!   recursively (a folder without DICOM files names its subfolders, 4 levels down, that
//!   hold some).
//! - Series: files are grouped by Series Instance UID (an empty UID is a series of its own).
//!   One series is read: the only one, or the one [`DicomOptions::series`] names; with several
//!   and none named, the error lists them ([`list_series`] gives them to `voxcast info`).
//! - Order: slices are sorted by Image Position (Patient) projected on the slice normal (row
//!   cosines × column cosines), ascending, as GDCM and ITK do — not by file name or Instance
//!   Number. Only when a slice has no position are they ordered by Instance Number (with a
//!   warning).
//! - Geometry, in **LPS** (DICOM's patient space; [`crate::Opened::space`] is
//!   [`AnatomicalSpace::Lps`]): spacing x = Pixel Spacing\[1\] (between columns), y = Pixel
//!   Spacing\[0\] (between rows), z = the mean step between the sorted positions; direction
//!   columns = row cosines, column cosines, normal, made orthonormal as ITK does (rounded
//!   cosines within 1e-3 of unit length silently, others with a warning; row and column
//!   not perpendicular are refused); origin = the first sorted slice's position. Steps that differ from the mean by more than 1 % (0.01 mm at least), gaps of
//!   about a whole step (missing slices), and positions that drift off the normal (gantry
//!   tilt) are reported as warnings in [`crate::Opened::warnings`].
//! - Pixels: one sample per pixel (MONOCHROME1/2; MONOCHROME1 is kept as stored, with a
//!   warning), Bits Allocated 8, 16 or 32, signed or unsigned, masked to Bits Stored (sign
//!   extended when signed). Transfer syntaxes: implicit and explicit VR little endian,
//!   deflated explicit VR little endian, JPEG baseline and lossless, JPEG extended (8 and
//!   12 bits, by our own decoder, `jpeg/`), RLE lossless and JPEG 2000 (lossless and lossy,
//!   through the pure-Rust `openjp2` port of OpenJPEG).
//! - Rescale Slope/Intercept (per frame in enhanced objects): applied when not (1, 0);
//!   integral results take the smallest native integer type that holds them (so CT in
//!   Hounsfield units is i16), others f32 (see [`crate::nifti`]'s rescale rule). Without a
//!   rescale the stored type is kept (u16, i16, u8) or converted by [`crate::scalar`]'s rule.
//! - Modality LUT Sequence (PS3.3 C.11.1): applied instead of any rescale (the two are
//!   mutually exclusive; given both, the LUT wins, with a warning). LUT Descriptor: entries
//!   (0 means 65536), first stored value mapped (signed when the pixels are), bits per entry;
//!   values below the first mapped one take the first entry, past the last the last. The
//!   output takes the smallest of u8, i16, u16 and f32 that holds its values.
//! - Multi-frame objects: enhanced ones take each frame's position, orientation, pixel
//!   spacing and rescale from the Per-frame (else Shared) Functional Groups; a plain
//!   multi-frame object stacks its frames along the normal by Spacing Between Slices (else
//!   Slice Thickness).
//!
//! **Rejected:** a series whose slices differ in rows, columns, bits, orientation or pixel
//! spacing ("mixed sizes"), two slices at the same position (a 4D or multi-echo series),
//! colour (Samples per Pixel > 1, and PALETTE COLOR: palette indices), float pixel data, JPEG-LS, JPEG XL and HTJ2K, and
//! anything over the [`crate::Limits`] (checked before pixel data is decoded).
//!
//! **Damaged files** are refused with one line, never a panic or a runaway allocation: each
//! file's element structure is walked before dicom-rs reads it (`structure.rs`: every length
//! within what holds it, so no value is larger than the file), RLE fragments are checked
//! against their frame before decoding (`rle.rs`), JPEG Extended streams are decoded with
//! every length checked (`jpeg/`), and a panic inside dicom-rs' decoders is
//! contained at the call ([`crate::contain`]) and reported as the file's error. In a folder,
//! a file that cannot be read (damaged, or not an image: RT Plan, SR, …) is skipped with a
//! warning naming it and the cause, as a DICOM browser imports what it can; but a file whose
//! attributes say it belongs to the series being read and whose pixel data is damaged fails
//! the read, naming it. A file named on its own must read.

mod jpeg;
mod meta;
mod rle;
mod series;
mod structure;

pub use meta::is_dicom_file;
pub use series::{list_series, read_dicom_series, DicomOptions, SeriesInfo};

/// The format's name in messages.
pub const FORMAT: &str = "DICOM series";

use crate::orientation::AnatomicalSpace;

/// The pixel data layout a file's fragments must decode to.
#[derive(Debug, Clone)]
pub(crate) struct FrameShape {
    pub rows: u32,
    pub columns: u32,
    pub samples: u16,
    pub bits_allocated: u16,
    pub frames: u32,
}

/// The space DICOM geometry is in.
pub const SPACE: AnatomicalSpace = AnatomicalSpace::Lps;
