//! A rank's share of the input: the grid from the header alone, and only its own box (with
//! its ghosts) read — by positioned reads from a file whose voxels lie uncompressed in one
//! place, or evaluated for a phantom.

use std::ops::Range;

use anyhow::{bail, Result};

use voxcast::phantom::PhantomSpec;
use voxcast::volume::{Brick, Geometry, VoxelType};
use voxcast::Volume;
use voxcast_io::bricks::RawBricks;
use voxcast_io::open::PHANTOM_PREFIX;
use voxcast_scene::Scene;

/// Where the voxels come from.
pub enum Input {
    /// A built-in phantom, with the spacing asked for.
    Phantom(PhantomSpec, Geometry),
    /// A file read in place.
    File(RawBricks),
}

impl Input {
    /// The scene's input, opened for reading boxes (its header only).
    pub fn open(scene: &Scene) -> Result<Input> {
        let Some(input) = scene.input.as_deref() else {
            bail!("no input given: name a volume file or phantom:NAME");
        };
        if let Some(spec) = input.strip_prefix(PHANTOM_PREFIX) {
            let spec = PhantomSpec::parse(spec)?;
            let spacing = scene.spacing.unwrap_or([1.0; 3]);
            return Ok(Input::Phantom(spec, Geometry::with_spacing([spec.n; 3], spacing)?));
        }
        match voxcast_io::open::placement(input, &scene.raw_options())? {
            Some(p) => Ok(Input::File(RawBricks::at(p)?)),
            None => bail!(
                "{input}: under mpirun each process reads only its own box, which needs the voxels uncompressed in one file (raw, NRRD, MetaImage, NIfTI) or a phantom: convert it first (voxcast convert {input} out.nrrd)"
            ),
        }
    }

    /// The whole grid.
    pub fn geometry(&self) -> &Geometry {
        match self {
            Input::Phantom(_, g) => g,
            Input::File(f) => f.geometry(),
        }
    }

    /// The voxels' type.
    pub fn voxel_type(&self) -> VoxelType {
        match self {
            Input::Phantom(spec, _) => spec.voxel_type,
            Input::File(f) => f.voxel_type(),
        }
    }

    /// The voxels `held` as a volume placed where they lie, and the bytes read from the file
    /// for them (0 for a phantom).
    pub fn load(&self, held: &[Range<usize>; 3]) -> Result<(Volume, u64)> {
        match self {
            Input::Phantom(spec, g) => {
                let v = spec.phantom.generate_region(spec.n, spec.voxel_type, held)?;
                let corner = held.clone().map(|r| r.start as f64);
                let placed = Geometry::with_spacing(v.dims(), g.spacing())?
                    .with_origin(g.world_from_voxel(glam::DVec3::from(corner)).to_array())?;
                Ok((Volume::new(placed, v.data().clone())?, 0))
            }
            Input::File(f) => Ok((f.read_region(held)?, f.region_bytes(held))),
        }
    }
}

/// The voxels of `part` it alone counts (per axis its cells' low corners, and the grid's
/// last voxel for the last part), as ranges inside `held`'s volume.
pub fn counted(part: &Brick, held: &[Range<usize>; 3]) -> [Range<usize>; 3] {
    std::array::from_fn(|a| {
        let r = &part.owned[a];
        let end = if part.is_last(a) { r.end + 1 } else { r.end };
        r.start - held[a].start..end - held[a].start
    })
}
