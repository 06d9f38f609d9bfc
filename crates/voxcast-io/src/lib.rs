//! voxcast-io: readers and writers of volume and image files.
//!
//! Every reader checks the header against the [`Limits`] before allocating and the data's
//! size against the file before reading ([`limits`]); decompression is bounded; untrusted
//! files give an [`IoError`] (one line, naming the file and the field), never a panic. Every
//! writer writes whole or not at all ([`atomic`]).
//!
//! [`open()`] picks the reader by extension, or by the first bytes ([`open::sniff`]), and
//! returns an [`Opened`]: the volume, the format, the patient space
//! ([`AnatomicalSpace`], from which [`Opened::orientation`] gives the code `LPS`, `RAS`, …)
//! and warnings. Each format module's doc says exactly which part of its specification it
//! reads and what it rejects:
//!
//! | format | read | write |
//! |---|---|---|
//! | raw (`.raw`, dims and type from flags or the name) | [`raw`] | [`raw::write_raw`] |
//! | NRRD (`.nrrd`, `.nhdr`; NRRD0001–0005; raw, ascii, hex, gzip, bzip2) | [`nrrd`] | [`nrrd::write_nrrd`] (raw, gzip) |
//! | MetaImage (`.mha`, `.mhd`; raw, ascii, zlib) | [`metaimage`] | — |
//! | VTK legacy `.vtk` STRUCTURED_POINTS, XML `.vti` ImageData (zlib, LZ4) | [`vtk`] | — |
//! | OME-Zarr 0.4/0.5 and plain Zarr v2/v3 arrays (gzip, zstd, blosc, sharding; any level, any box) | [`zarr`] | [`zarr::write_pyramid`] (0.5, v3) |
//!
//! Types a format stores that voxcast does not keep natively (int8, int32, uint32, int64,
//! uint64, double) convert by one rule, in [`scalar`]: the smallest native type that holds
//! every value exactly, else f32. Also: the built-in phantoms by name ([`open()`]) and PNG
//! output of images ([`png`]).

pub mod animation;
pub mod atomic;
pub mod bricks;
pub mod contain;
#[cfg(feature = "dicom")]
pub mod dicom;
mod error;
pub mod limits;
pub mod mapped;
pub mod mesh;
pub mod metaimage;
pub mod nifti;
pub mod nrrd;
pub mod open;
pub mod opened;
pub mod orientation;
pub mod payload;
pub mod png;
pub mod raw;
pub mod scalar;
pub mod tiff;
pub mod vtk;
#[cfg(feature = "zarr")]
pub mod zarr;

pub use error::IoError;
pub use limits::Limits;
pub use nifti::{write_nifti, write_nifti_in_space};
pub use open::{open, open_volume, open_volume_with_limits};
pub use opened::Opened;
pub use orientation::{orientation_code, AnatomicalSpace, PatientSide};
pub use raw::{Endian, RawOptions};
