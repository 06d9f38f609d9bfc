//! Raw voxels read in place: a memory map of a headerless raw file becomes the volume's
//! storage ([`voxcast::volume::VoxelBuffer`]), so that the operating system pages the voxels
//! in as they are read and a volume larger than the free memory can still be opened (the
//! bricks that render it read only their part).
//!
//! The bytes are used as they are only where they already are the voxels: little-endian
//! data on a little-endian machine, at an offset aligned for the voxel type. Anything else
//! (big-endian data, a header of an odd length for u16/i16/f32) is read and decoded as
//! [`crate::raw::read_raw`] does; [`map_raw`]'s result says which it did.
//!
//! This module holds the crate's one `unsafe` block, the map itself: a mapped file that
//! another process truncates or rewrites while it is mapped changes the voxels under the
//! volume (or ends the process with SIGBUS). Map only files nobody writes while they are
//! rendered; voxcast itself never writes an input.
#![allow(unsafe_code)]

use std::fs::File;
use std::path::Path;

use memmap2::Mmap;
use voxcast::volume::{Voxel, VoxelBuffer, VoxelData, VoxelType, Voxels};
use voxcast::Volume;

use crate::raw::{open_raw, read_raw, Endian, RawOptions};
use crate::IoError;

/// How [`map_raw`] read the voxels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// In place, from a memory map of the file.
    Mapped,
    /// Read into memory and decoded (the bytes could not be used as they are).
    Read,
}

/// The voxels of `T` in a memory map, from `offset` for `len` voxels.
struct MappedVoxels<T> {
    map: Mmap,
    offset: usize,
    len: usize,
    voxel: std::marker::PhantomData<T>,
}

impl<T: Voxel + bytemuck::Pod> MappedVoxels<T> {
    /// The map's voxels, where the bytes at `offset` can be `len` voxels of `T` as they are.
    fn new(map: Mmap, offset: usize, len: usize) -> Option<Self> {
        let bytes = map.get(offset..offset.checked_add(len * std::mem::size_of::<T>())?)?;
        bytemuck::try_cast_slice::<u8, T>(bytes).ok()?;
        Some(MappedVoxels { map, offset, len, voxel: std::marker::PhantomData })
    }
}

impl<T: Voxel + bytemuck::Pod> VoxelBuffer<T> for MappedVoxels<T> {
    fn voxels(&self) -> &[T] {
        let end = self.offset + self.len * std::mem::size_of::<T>();
        // Checked in `new`: in bounds and aligned.
        bytemuck::cast_slice(&self.map[self.offset..end])
    }
}

/// Opens a raw volume (layout as [`read_raw`] takes it) with its voxels in a memory map of
/// the file where they can be used as they are, else read.
pub fn map_raw(path: &Path, options: &RawOptions) -> Result<(Volume, Access), IoError> {
    let (file, layout) = open_raw(path, options)?;
    let native = options.endian == Endian::Little && cfg!(target_endian = "little");
    let offset = usize::try_from(options.header_bytes).ok();
    let count = layout.data_bytes / layout.voxel_type.size_bytes();
    let data = match (native, offset) {
        (true, Some(offset)) if count > 0 => {
            map(&file, layout.voxel_type, offset, count).map_err(|e| IoError::os(path, e))?
        }
        _ => None,
    };
    match data {
        Some(data) => Ok((Volume::new(layout.geometry, data)?, Access::Mapped)),
        None => Ok((read_raw(path, options)?, Access::Read)),
    }
}

/// The voxels of `ty` in a map of `file`, or `None` where they are not aligned.
fn map(
    file: &File,
    ty: VoxelType,
    offset: usize,
    count: usize,
) -> std::io::Result<Option<VoxelData>> {
    // SAFETY: the map is read only and kept alive by the volume's storage; the module docs
    // state the one condition the caller must keep (nobody changes the file while it is
    // mapped), which no safe code here can check.
    let map = unsafe { Mmap::map(file)? };
    Ok(match ty {
        VoxelType::U8 => {
            MappedVoxels::<u8>::new(map, offset, count).map(|m| VoxelData::U8(Voxels::new(m)))
        }
        VoxelType::U16 => {
            MappedVoxels::<u16>::new(map, offset, count).map(|m| VoxelData::U16(Voxels::new(m)))
        }
        VoxelType::I16 => {
            MappedVoxels::<i16>::new(map, offset, count).map(|m| VoxelData::I16(Voxels::new(m)))
        }
        VoxelType::F32 => {
            MappedVoxels::<f32>::new(map, offset, count).map(|m| VoxelData::F32(Voxels::new(m)))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        std::env::temp_dir().join(format!("voxcast-mapped-{}-{name}", std::process::id()))
    }

    #[test]
    fn mapped_voxels_are_the_read_ones() {
        let values: Vec<u16> = (0..4 * 3 * 2).map(|i| (i * 2731 % 65536) as u16).collect();
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let options = RawOptions {
            dims: Some([4, 3, 2]),
            voxel_type: Some(VoxelType::U16),
            ..Default::default()
        };
        // No header: mapped. A 4-byte header: still aligned, mapped. A 3-byte header, or
        // big-endian data: read.
        for (header, endian, want) in [
            (0usize, Endian::Little, Access::Mapped),
            (4, Endian::Little, Access::Mapped),
            (3, Endian::Little, Access::Read),
            (0, Endian::Big, Access::Read),
        ] {
            let path = scratch(&format!("h{header}-{endian}.raw"));
            let mut file = vec![0xaa; header];
            match endian {
                Endian::Little => file.extend(&bytes),
                Endian::Big => file.extend(values.iter().flat_map(|v| v.to_be_bytes())),
            }
            std::fs::write(&path, &file).unwrap();
            let options = RawOptions { header_bytes: header as u64, endian, ..options.clone() };
            let (mapped, access) = map_raw(&path, &options).unwrap();
            let read = read_raw(&path, &options).unwrap();
            assert_eq!(access, want, "header {header}, {endian}");
            assert_eq!(mapped.data(), read.data(), "header {header}, {endian}");
            assert_eq!(mapped.value_range(), read.value_range());
            let _ = std::fs::remove_file(&path);
        }
    }

    #[test]
    fn a_file_of_the_wrong_size_is_refused_before_mapping() {
        let path = scratch("short.raw");
        std::fs::write(&path, [1u8; 10]).unwrap();
        let options = RawOptions {
            dims: Some([4, 4, 4]),
            voxel_type: Some(VoxelType::U8),
            ..Default::default()
        };
        assert!(matches!(map_raw(&path, &options), Err(IoError::SizeMismatch { .. })));
        let _ = std::fs::remove_file(&path);
    }
}
